"""A small numpy multilayer perceptron for Q(s, a) (DESIGN 6, "NFQ").

Architecture: fully connected, ``tanh`` hidden units, linear output; default
layer sizes 15-20-20-1 (15 network inputs of paper III-B, one Q-value out).
Weights *and biases* start uniform in ``[-0.5, 0.5]`` (Riedmiller 2005), drawn
from an explicit :class:`numpy.random.Generator`, so a network is a pure
function of its sizes and seed.

All parameters live in one flat float64 vector :attr:`MLP.params`;
:attr:`MLP.weights` and :attr:`MLP.biases` are views into it (layer ``l`` has
weight ``(n_l, n_{l+1})`` and bias ``(n_{l+1},)``, stored in that order), so an
optimiser (:mod:`hasim.pilots.training.rprop`) updates one vector in place. The backward
pass of :meth:`MLP.loss_and_grad` is written by hand and checked against central
finite differences in ``tests/test_mlp.py``.

Files (DESIGN 6, "Shipped policies"): :meth:`MLP.save` writes ``<name>.npz``
(plain arrays only, ``np.savez``) plus a JSON sidecar ``<name>.json`` with the
layer sizes, a SHA-256 of the parameters and the caller's metadata;
:func:`load` reads them with ``allow_pickle=False`` and refuses a spec-version
mismatch or a corrupt file with a :class:`ValueError` that names the file.

:class:`QFunction` wraps a network with fixed input and target :class:`Scaling`
(used by :mod:`hasim.pilots.training.nfq`): ``Q = q_scale * mlp((x - x_offset) / x_scale)``;
:func:`save_q` / :func:`load_q` keep the scaling in the sidecar.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import itertools
import json
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hasim.io.atomic import atomic_write_bytes, atomic_write_text
from hasim.types import FloatArray

__all__ = [
    "DEFAULT_SIZES",
    "FORMAT",
    "INIT_RANGE",
    "MLP",
    "QFunction",
    "Scaling",
    "load",
    "load_q",
    "q_scale_for",
    "read_sidecar",
    "save_q",
    "sidecar_path",
]

DEFAULT_SIZES: tuple[int, ...] = (15, 20, 20, 1)
"""Default layer sizes: 15 inputs (paper III-B), two hidden layers of 20, one output."""
INIT_RANGE: float = 0.5
"""Weights and biases start in U[-INIT_RANGE, INIT_RANGE] (Riedmiller 2005)."""
FORMAT: str = "hasim-mlp/1"
"""Format tag written to (and required in) the JSON sidecar."""


def _n_params(sizes: Sequence[int]) -> int:
    return sum((a + 1) * b for a, b in itertools.pairwise(sizes))


def _check_sizes(sizes: Sequence[int]) -> tuple[int, ...]:
    s = tuple(int(k) for k in sizes)
    if len(s) < 2 or any(k < 1 for k in s):
        raise ValueError(f"mlp: layer sizes must be >= 2 positive integers, got {list(sizes)}")
    return s


class MLP:
    """Fully connected tanh network with a linear output, float64, flat parameters.

    Args:
        sizes: layer sizes ``(n_in, hidden..., n_out)``.
        rng: generator for the U[-0.5, 0.5] initialisation of weights and biases.
            Required unless ``params`` is given.
        params: an existing flat parameter vector (copied), e.g. from a file.
    """

    def __init__(
        self,
        sizes: Sequence[int] = DEFAULT_SIZES,
        rng: np.random.Generator | None = None,
        params: FloatArray | None = None,
    ) -> None:
        self.sizes: tuple[int, ...] = _check_sizes(sizes)
        n = _n_params(self.sizes)
        if params is None:
            if rng is None:
                raise ValueError("mlp: give either rng (fresh initialisation) or params")
            self.params: FloatArray = rng.uniform(-INIT_RANGE, INIT_RANGE, size=n)
        else:
            p = np.asarray(params)
            if p.dtype != np.float64 or p.shape != (n,):
                raise ValueError(
                    f"mlp: params must be float64 of shape ({n},) for sizes {list(self.sizes)}, "
                    f"got {p.dtype} {p.shape}"
                )
            self.params = p.copy()
        self.weights: list[FloatArray] = []
        self.biases: list[FloatArray] = []
        self._offsets: list[tuple[int, int, int]] = []  # (weight start, bias start, bias end)
        k = 0
        for a, b in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            self.weights.append(self.params[k : k + a * b].reshape(a, b))
            self.biases.append(self.params[k + a * b : k + a * b + b])
            self._offsets.append((k, k + a * b, k + a * b + b))
            k += a * b + b

    @property
    def n_inputs(self) -> int:
        """Input width n_in."""
        return self.sizes[0]

    @property
    def n_outputs(self) -> int:
        """Output width n_out."""
        return self.sizes[-1]

    def copy(self) -> MLP:
        """An independent copy (same sizes, copied parameters)."""
        return MLP(self.sizes, params=self.params)

    def _as_batch(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1] != self.n_inputs:
            raise ValueError(f"mlp: input width {x.shape[-1]}, expected {self.n_inputs}")
        return x.reshape(-1, self.n_inputs)

    def _forward_all(self, x: FloatArray) -> list[FloatArray]:
        """Activations of every layer for a (B, n_in) batch (input first, output last)."""
        acts = [x]
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            z = acts[-1] @ w + b
            acts.append(z if i == last else np.tanh(z))
        return acts

    def forward(self, x: FloatArray) -> FloatArray:
        """Network output for a batch: ``(..., n_in) -> (..., n_out)``."""
        lead = np.shape(x)[:-1]
        return self._forward_all(self._as_batch(x))[-1].reshape(*lead, self.n_outputs)

    def value(self, x: FloatArray) -> FloatArray:
        """Scalar output for a batch: ``(..., n_in) -> (...)`` (requires ``n_out == 1``)."""
        if self.n_outputs != 1:
            raise ValueError(f"mlp: value() needs one output, network has {self.n_outputs}")
        return self.forward(x)[..., 0]

    def loss_and_grad(
        self,
        x: FloatArray,
        target: FloatArray,
        sample_weight: FloatArray | None = None,
    ) -> tuple[float, FloatArray]:
        """Mean squared error and its gradient with respect to :attr:`params`.

        ``mse = sum_p w_p sum_k (y_pk - t_pk)^2 / (n_out sum_p w_p)`` (plain mean when
        ``sample_weight`` is None). The gradient is back-propagated by hand:
        ``delta_L = 2 w (y - t) / (n_out sum w)``, ``dW_l = a_l^T delta_{l+1}``,
        ``db_l = sum_p delta_{l+1}``, ``delta_l = (delta_{l+1} W_l^T) (1 - a_l^2)``.

        Args:
            x: (B, n_in) inputs.
            target: (B,) (one output) or (B, n_out) targets.
            sample_weight: optional (B,) non-negative pattern weights.

        Returns:
            ``(mse, grad)`` with ``grad`` a new (n_params,) float64 vector laid out
            like :attr:`params`.
        """
        xb = self._as_batch(x)
        t = np.asarray(target, dtype=np.float64).reshape(xb.shape[0], self.n_outputs)
        acts = self._forward_all(xb)
        err = acts[-1] - t
        if sample_weight is None:
            wsum = float(xb.shape[0])
            werr = err
        else:
            sw = np.asarray(sample_weight, dtype=np.float64).reshape(-1, 1)
            wsum = float(sw.sum())
            werr = err * sw
        norm = wsum * self.n_outputs
        mse = float(np.sum(werr * err) / norm)
        grad = np.empty_like(self.params)
        delta = (2.0 / norm) * werr
        for i in range(len(self.weights) - 1, -1, -1):
            w0, b0, b1 = self._offsets[i]
            grad[w0:b0] = (acts[i].T @ delta).ravel()
            grad[b0:b1] = delta.sum(axis=0)
            if i > 0:
                delta = (delta @ self.weights[i].T) * (1.0 - acts[i] * acts[i])
        return mse, grad

    def save(self, path: str | Path, meta: dict[str, Any]) -> None:
        """Write ``path`` (``.npz``: ``sizes``, ``params``) and its JSON sidecar atomically.

        Args:
            path: the ``.npz`` file; the sidecar is :func:`sidecar_path` of it.
            meta: JSON-serialisable metadata (spec version, config, seed, code
                version, validation figures ...), stored under ``"meta"``.
        """
        path = Path(path)
        buf = io.BytesIO()
        np.savez(buf, sizes=np.asarray(self.sizes, dtype=np.int64), params=self.params)
        side = {
            "format": FORMAT,
            "sizes": list(self.sizes),
            "activation": "tanh",
            "output": "linear",
            "params_sha256": hashlib.sha256(self.params.tobytes()).hexdigest(),
            "meta": meta,
        }
        text = json.dumps(side, indent=2, sort_keys=True, allow_nan=False) + "\n"
        atomic_write_bytes(path, buf.getvalue())
        atomic_write_text(sidecar_path(path), text)


def sidecar_path(path: str | Path) -> Path:
    """The JSON sidecar of an ``.npz`` file: same name, suffix ``.json``."""
    return Path(path).with_suffix(".json")


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """The checked JSON sidecar of the ``.npz`` file ``path`` (ValueError naming the file)."""
    path = Path(path)
    side = sidecar_path(path)
    if not side.is_file():
        raise ValueError(f"{side}: missing JSON sidecar of {path.name}")
    try:
        data = json.loads(side.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:  # JSONDecodeError too
        raise ValueError(f"{side}: corrupt JSON sidecar ({str(exc)[:80]})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{side}: not a {FORMAT} sidecar")
    if not isinstance(data.get("meta"), dict):
        raise ValueError(f"{side}: sidecar has no 'meta' object")
    return data


def _read_arrays(path: Path) -> dict[str, np.ndarray[Any, Any]]:
    """All arrays of an ``.npz`` file, read with ``allow_pickle=False``."""
    try:
        obj = np.load(path, allow_pickle=False)
        if not isinstance(obj, np.lib.npyio.NpzFile):
            raise ValueError("not an .npz archive")
        with obj as npz:
            return {name: npz[name] for name in npz.files}
    except ValueError as exc:
        # np.load's own ValueError, e.g. "Object arrays cannot be loaded when allow_pickle=False"
        raise ValueError(f"{path}: unreadable MLP file ({exc})") from None
    except (OSError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: corrupt or truncated MLP file ({type(exc).__name__})") from None


def load(path: str | Path, spec_version: str | int) -> tuple[MLP, dict[str, Any]]:
    """Read a network written by :meth:`MLP.save`.

    Args:
        path: the ``.npz`` file (the sidecar sits beside it).
        spec_version: the observation-spec version the caller expects; it must equal
            ``meta["spec_version"]``.

    Returns:
        ``(mlp, meta)``.

    Raises:
        FileNotFoundError: ``path`` does not exist.
        ValueError: corrupt or truncated file, object arrays (refused, pickle is never
            used), shape or checksum mismatch, or a spec-version mismatch; the message
            names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such MLP file")
    side = read_sidecar(path)
    meta: dict[str, Any] = side["meta"]
    found = meta.get("spec_version")
    if found != spec_version:
        raise ValueError(
            f"{path}: observation spec version {found!r} does not match the expected "
            f"{spec_version!r}; the policy was trained for another observation encoding "
            "(retrain it with `hasim train`)"
        )
    arrays = _read_arrays(path)
    if set(arrays) != {"sizes", "params"}:
        raise ValueError(f"{path}: expected arrays 'sizes' and 'params', got {sorted(arrays)}")
    sizes, params = arrays["sizes"], arrays["params"]
    if sizes.dtype.kind not in "iu" or sizes.ndim != 1:
        raise ValueError(f"{path}: 'sizes' must be a 1-d integer array, got {sizes.dtype}")
    if [int(k) for k in sizes] != list(side.get("sizes", [])):
        raise ValueError(f"{path}: layer sizes {sizes.tolist()} differ from the sidecar's")
    if params.dtype.kind != "f" or not np.all(np.isfinite(params)):
        raise ValueError(f"{path}: 'params' must be finite floats (NaN or infinity found)")
    try:
        mlp = MLP(sizes.tolist(), params=params)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if hashlib.sha256(mlp.params.tobytes()).hexdigest() != side.get("params_sha256"):
        raise ValueError(f"{path}: parameter checksum does not match the sidecar")
    return mlp, meta


def q_scale_for(max_abs_reward: float, gamma: float) -> float:
    """Target scale ``max |r| / (1 - gamma)``: the largest |Q| of a discounted return."""
    if not (0.0 <= gamma < 1.0) or max_abs_reward <= 0.0:
        raise ValueError("q_scale_for: need 0 <= gamma < 1 and max_abs_reward > 0")
    return float(max_abs_reward) / (1.0 - gamma)


@dataclass(frozen=True)
class Scaling:
    """Fixed input and target scaling: net input ``(x - x_offset) / x_scale``, Q = q_scale y."""

    x_offset: FloatArray
    x_scale: FloatArray
    q_scale: float = 1.0

    @classmethod
    def identity(cls, dim: int, q_scale: float = 1.0) -> Scaling:
        """No input scaling (e.g. the 15-value sign encoding, already in [-1, 1])."""
        return cls(np.zeros(dim), np.ones(dim), q_scale)

    @classmethod
    def from_ranges(cls, lo: FloatArray, hi: FloatArray, q_scale: float = 1.0) -> Scaling:
        """Map the known feature ranges ``[lo, hi]`` onto [-1, 1] (constant features: 1)."""
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        half = (hi - lo) / 2.0
        return cls((hi + lo) / 2.0, np.where(half > 0, half, 1.0), q_scale)

    @classmethod
    def standardise(cls, x: FloatArray, q_scale: float = 1.0) -> Scaling:
        """Zero mean, unit variance on the sample ``x`` (B, D) (constant features: 1)."""
        sd = x.std(axis=0)
        return cls(x.mean(axis=0), np.where(sd > 1e-12, sd, 1.0), q_scale)

    def scale_x(self, x: FloatArray) -> FloatArray:
        """Scaled network inputs (same shape as ``x``)."""
        return (x - self.x_offset) / self.x_scale


@dataclass
class QFunction:
    """Q(s, a) in reward units: ``q_scale * mlp((x - x_offset) / x_scale)``."""

    mlp: MLP
    scaling: Scaling

    def raw(self, x: FloatArray) -> FloatArray:
        """Network output (Q / q_scale) for unscaled inputs (..., D) -> (...)."""
        return self.mlp.value(self.scaling.scale_x(x))

    def value(self, x: FloatArray) -> FloatArray:
        """Q-values in reward units, (..., D) -> (...)."""
        return self.scaling.q_scale * self.raw(x)

    def set_q_scale(self, q_scale: float) -> None:
        """Change the target scale keeping Q: the output layer is multiplied by old / new."""
        if not q_scale > 0.0:
            raise ValueError(f"q_scale must be > 0, got {q_scale}")
        f = self.scaling.q_scale / q_scale
        self.mlp.weights[-1][...] *= f
        self.mlp.biases[-1][...] *= f
        self.scaling = dataclasses.replace(self.scaling, q_scale=float(q_scale))


def save_q(q: QFunction, path: str | Path, meta: dict[str, Any]) -> None:
    """Save the network and its scaling (under ``meta["q_scaling"]``) via :meth:`MLP.save`."""
    sc = q.scaling
    scaling = {
        "x_offset": sc.x_offset.tolist(),
        "x_scale": sc.x_scale.tolist(),
        "q_scale": sc.q_scale,
    }
    q.mlp.save(path, {**meta, "q_scaling": scaling})


def load_q(path: str | Path, spec_version: str | int) -> tuple[QFunction, dict[str, Any]]:
    """Inverse of :func:`save_q` (checks the spec version; see :func:`load`)."""
    mlp, meta = load(path, spec_version)
    try:
        d = meta["q_scaling"]
        sc = Scaling(
            np.asarray(d["x_offset"], np.float64),
            np.asarray(d["x_scale"], np.float64),
            float(d["q_scale"]),
        )
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{path}: sidecar has no valid 'q_scaling' ({exc!r})") from None
    if sc.x_offset.shape != (mlp.n_inputs,) or sc.x_scale.shape != (mlp.n_inputs,):
        raise ValueError(f"{path}: q_scaling width does not match the network input")
    finite = np.all(np.isfinite(sc.x_offset)) and np.all(np.isfinite(sc.x_scale))
    if not finite or np.any(sc.x_scale == 0.0):
        raise ValueError(f"{path}: q_scaling x_offset/x_scale must be finite, x_scale non-zero")
    if not (math.isfinite(sc.q_scale) and sc.q_scale > 0.0):
        raise ValueError(f"{path}: q_scaling q_scale {sc.q_scale!r} must be finite and > 0")
    return QFunction(mlp, sc), meta
