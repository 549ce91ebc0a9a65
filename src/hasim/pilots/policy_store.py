"""Shipped level-k policies: files, loading, checks (DESIGN 6 "Shipped policies").

Every (level, distance horizon) policy is one ``.npz`` (plain arrays: layer sizes and
parameters, read with ``allow_pickle=False``) plus its JSON sidecar, written by
:func:`save_policy` (through :func:`hasim.pilots.mlp.save_q`, atomically). The
sidecar's ``meta`` holds the observation-spec version, the observation parameters,
the encoding and value transform, the full training config and seed, the code
version, the validation LoS rates and the training time.

The six shipped files live in the package directory ``hasim/pilots/policies/``
(found with :mod:`importlib.resources`) and are named by :func:`policy_filename`,
e.g. ``level1_h7p5nm.npz``. Loading refuses, with a one-line :class:`ValueError`
naming the file, a spec-version mismatch, observation parameters that differ from
this version of hasim's defaults, a corrupt or truncated file, or a policy of
another level or horizon than asked for.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import tempfile
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

from hasim.pilots.encoding import OBSERVATION_SPEC_VERSION
from hasim.pilots.levelk import LEARNED_LEVELS, Level0Policy, LevelKPolicy, obs_params_for
from hasim.pilots.mlp import load_q, save_q, sidecar_path
from hasim.units import m_to_nm

__all__ = [
    "POLICY_FORMAT",
    "SHIPPED_HORIZONS_NM",
    "SHIPPED_LEVELS",
    "TRAINABLE_LEVELS",
    "available_policies",
    "level_policy",
    "load_policy",
    "load_policy_file",
    "policies_dir",
    "policy_filename",
    "save_policy",
]

POLICY_FORMAT: str = "hasim-levelk/1"
"""Tag of a level-k policy sidecar (``meta["policy_format"]``)."""
SHIPPED_LEVELS: tuple[int, ...] = (1, 2)
"""Levels with a shipped policy."""
TRAINABLE_LEVELS: tuple[int, ...] = LEARNED_LEVELS
"""Levels ``hasim train`` makes: level 3 (the best response to level 2) is not shipped
(docs/pilots.md, "Level 3: tried, not shipped")."""
SHIPPED_HORIZONS_NM: tuple[float, ...] = (5.0, 7.5, 10.0)
"""Distance horizons with a shipped policy, nm (paper IV-A)."""
_NAME = re.compile(r"^level(?P<level>\d)_h(?P<h>\d+(?:p\d+)?)nm\.npz$")


def policy_filename(level: int, horizon_nm: float) -> str:
    """File name of a policy: ``level{k}_h{horizon}nm.npz`` with "p" for the decimal point."""
    h = f"{float(horizon_nm):g}".replace(".", "p")
    return f"level{int(level)}_h{h}nm.npz"


def policies_dir() -> Traversable:
    """The package directory of the shipped policies (``hasim/pilots/policies``)."""
    return resources.files("hasim.pilots").joinpath("policies")


def available_policies() -> list[tuple[int, float]]:
    """(level, horizon_nm) of every policy file shipped in the package, sorted."""
    found: list[tuple[int, float]] = []
    d = policies_dir()
    if not d.is_dir():
        return found
    for entry in d.iterdir():
        m = _NAME.match(entry.name)
        if m and d.joinpath(entry.name[:-4] + ".json").is_file():
            found.append((int(m["level"]), float(m["h"].replace("p", "."))))
    return sorted(found)


_LATER_OBS_FIELDS: tuple[str, ...] = ("return_probe_s", "return_margin")
"""Observation parameters added after the first policies were written; they gate the
navigation rules, never the network's inputs, so an older sidecar takes the default."""


def _obs_params_json(horizon_nm: float) -> dict[str, float]:
    return {k: float(v) for k, v in dataclasses.asdict(obs_params_for(horizon_nm)).items()}


def save_policy(policy: LevelKPolicy, path: str | Path, meta: dict[str, Any]) -> None:
    """Write ``policy`` to ``path`` (``.npz``) and its sidecar, atomically.

    ``meta`` (training config, validation, ...) is stored with the identification
    fields this module checks on load (format, spec version, level, horizon, encoding,
    value transform, goal rule and angle, observation parameters).
    """
    horizon_nm = float(m_to_nm(policy.horizon_m))
    ident = {
        "policy_format": POLICY_FORMAT,
        "spec_version": OBSERVATION_SPEC_VERSION,
        "level": policy.level,
        "horizon_nm": horizon_nm,
        "encoding": policy.encoding,
        "transform": policy.transform,
        "goal_rule": policy.goal_rule,
        "goal_angle_rad": policy.goal_angle_rad,
        "nav_rule": policy.nav_rule,
        "obs_params": {k: float(v) for k, v in dataclasses.asdict(policy.obs_params).items()},
    }
    save_q(policy.q, path, {**meta, **ident})


def load_policy_file(
    path: str | Path, level: int | None = None, horizon_nm: float | None = None
) -> LevelKPolicy:
    """Load a policy written by :func:`save_policy` and check it (module doc).

    Args:
        path: the ``.npz`` file (its sidecar beside it).
        level: the level it must have (None: any).
        horizon_nm: the horizon it must have, nm (None: any).

    Raises:
        FileNotFoundError: no such file.
        ValueError: spec or observation-parameter mismatch, corrupt file, wrong level
            or horizon; one line that names the file.
    """
    path = Path(path)
    q, meta = load_q(path, OBSERVATION_SPEC_VERSION)
    if meta.get("policy_format") != POLICY_FORMAT:
        raise ValueError(f"{path}: not a {POLICY_FORMAT} policy sidecar")
    try:
        lev, hor = int(meta["level"]), float(meta["horizon_nm"])
        enc, tra, goal = str(meta["encoding"]), str(meta["transform"]), bool(meta["goal_rule"])
        stored = {str(k): float(v) for k, v in dict(meta["obs_params"]).items()}
        # files written before the goal angle was stored used the sign deadband (1 deg)
        goal_angle = float(meta.get("goal_angle_rad", stored["beta_deadband_rad"]))
        # files written before the navigation rule existed flew without it
        nav_raw = meta.get("nav_rule", False)
        nav = nav_raw if isinstance(nav_raw, str) else ("destination" if nav_raw else "off")
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: policy sidecar lacks a valid field ({exc!r})") from None
    if level is not None and lev != level:
        raise ValueError(f"{path}: policy of level {lev}, expected level {level}")
    if horizon_nm is not None and not math.isclose(hor, horizon_nm, rel_tol=1e-12):
        raise ValueError(f"{path}: policy for a {hor:g} nm horizon, expected {horizon_nm:g} nm")
    expected = _obs_params_json(hor)
    for key in _LATER_OBS_FIELDS:  # added after the file was written: not network inputs
        stored.setdefault(key, expected[key])
    if stored != expected:
        diff = sorted(
            k for k in expected.keys() | stored.keys() if stored.get(k) != expected.get(k)
        )
        raise ValueError(
            f"{path}: observation parameters {', '.join(diff)} differ from this hasim's "
            "(the policy was trained for another observation; retrain it with `hasim train`)"
        )
    if enc not in ("sign", "continuous") or tra not in ("none", "sqrt"):
        raise ValueError(f"{path}: unknown encoding {enc!r} or value transform {tra!r}")
    return LevelKPolicy(
        q,
        lev,
        obs_params_for(hor),
        enc,  # type: ignore[arg-type]
        meta=meta,
        goal_rule=goal,
        transform=tra,  # type: ignore[arg-type]
        goal_angle_rad=goal_angle,
        nav_rule=nav,  # type: ignore[arg-type]  # checked by LevelKPolicy
    )


@functools.lru_cache(maxsize=16)
def _load_shipped(level: int, horizon_nm: float) -> tuple[Path | None, LevelKPolicy]:
    name = policy_filename(level, horizon_nm)
    entry = policies_dir().joinpath(name)
    if not entry.is_file():
        have = ", ".join(f"level {k} at {h:g} nm" for k, h in available_policies()) or "none"
        raise ValueError(
            f"no shipped policy for level {level} at {horizon_nm:g} nm (available: {have}); "
            "train one with `hasim train`"
        )
    if isinstance(entry, Path):
        return entry, load_policy_file(entry, level, horizon_nm)
    side = policies_dir().joinpath(sidecar_path(Path(name)).name)
    with tempfile.TemporaryDirectory() as tmp:  # a zipped install: copy both files out
        p = Path(tmp) / name
        p.write_bytes(entry.read_bytes())
        sidecar_path(p).write_bytes(side.read_bytes())
        return None, load_policy_file(p, level, horizon_nm)


def load_policy(level: int, horizon_nm: float) -> LevelKPolicy:
    """The shipped policy of ``level`` (1 or 2) at ``horizon_nm`` (5, 7.5 or 10 nm).

    Files are read and checked once per process; every call returns a new policy
    object sharing the (read-only) network.

    Raises:
        ValueError: no such shipped policy, or a file that fails the checks.
    """
    if level not in SHIPPED_LEVELS:
        raise ValueError(f"policy level must be one of {SHIPPED_LEVELS}, got {level}")
    _, pol = _load_shipped(int(level), float(horizon_nm))
    return LevelKPolicy(
        pol.q,
        pol.level,
        pol.obs_params,
        pol.encoding,
        pol.temperature,
        meta=pol.meta,
        goal_rule=pol.goal_rule,
        transform=pol.transform,
        goal_angle_rad=pol.goal_angle_rad,
        nav_rule=pol.nav_rule,
    )


def level_policy(level: int, horizon_nm: float) -> LevelKPolicy | Level0Policy:
    """The pilot of ``level`` at distance horizon ``horizon_nm``.

    Level 0 gives a :class:`Level0Policy`; levels 1 and 2 the shipped policy
    (:func:`load_policy`).

    Raises:
        ValueError: unknown level, or no shipped policy for that horizon.
    """
    if level == 0:
        return Level0Policy(obs_params_for(horizon_nm))
    return load_policy(level, horizon_nm)
