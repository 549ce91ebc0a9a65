"""A run's trajectories as one self-contained interactive HTML page (DESIGN 11).

:func:`build_replay` reads ``RUN_DIR/trajectories.parquet`` (the columns of
:data:`hasim.sim.recorder.SCHEMA`) and, when present, ``config.toml`` (separation
minima and airspace box) and ``summary.json`` (LoS/NMAC counts), and writes a page
with a plan view, a 3D view, a time slider and play controls. Everything is inlined
(no network, no CDN, no external fonts); the data sit in a
``<script type="application/json" id="hasim-data">`` block, described in
``docs/replay.md``:

* frames are downsampled evenly in time to at most ``max_frames``
  (:func:`select_frames`; the first and last recorded instants are always kept);
* aircraft never active in the kept frames are dropped;
* each channel is an integer array of ``nAircraft * nFrames`` values, aircraft-major,
  quantised (x, y to :data:`XY_QUANT_M` m, altitude to 1 ft, speed to 1 kt, heading
  to 1 degree, vertical rate to :data:`VS_QUANT_FPM` ft/min) and delta-coded along
  time (the first value of an aircraft is absolute), with inactive samples holding
  the last active value so that their deltas are zero;
* LoS pairs at each kept frame come from the exact positions: both aircraft flagged
  ``in_los`` and within the separation minima (DESIGN 4, the test of
  :mod:`hasim.sim.metrics`).

Units are converted here, at the edge, with :mod:`hasim.units`; the page only
scales the integers for display (nm, ft, kt).
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from pydantic import ValidationError

from hasim import __version__
from hasim.io import UserError
from hasim.io.atomic import atomic_write_text
from hasim.scenarios.loader import read_toml
from hasim.scenarios.schema import BoxConfig, SeparationConfig
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import FT, NM, m_to_ft, mps_to_fpm, mps_to_kt, rad_to_deg

__all__ = [
    "DEFAULT_MAX_FRAMES",
    "FORMAT_VERSION",
    "REQUIRED_COLUMNS",
    "VS_QUANT_FPM",
    "XY_QUANT_M",
    "build_replay",
    "render_replay_html",
    "replay_data",
    "select_frames",
]

DEFAULT_MAX_FRAMES = 1800
"""Default cap on the frames embedded in a page (1 frame per 2 s over an hour)."""
FORMAT_VERSION = 1
"""Version of the embedded data format (``docs/replay.md``)."""
XY_QUANT_M = 10.0
"""Quantum of the embedded horizontal positions, m."""
VS_QUANT_FPM = 10.0
"""Quantum of the embedded vertical rates, ft/min."""
T_QUANT_S = 1e-3
"""Quantum of the embedded frame times, s."""

REQUIRED_COLUMNS: tuple[str, ...] = tuple(
    "t_s world id kind level x_m y_m z_m vx_mps vy_mps vz_mps heading_rad active in_los".split()
)
"""Columns of ``trajectories.parquet`` the replay needs (``pitch_rad`` is not used)."""

_TYPES: dict[str, pa.DataType] = {
    "t_s": pa.float64(),
    "world": pa.int64(),
    "id": pa.string(),
    "kind": pa.int64(),
    "level": pa.int64(),
    "active": pa.bool_(),
    "in_los": pa.bool_(),
}
_TEMPLATE = "replay_template.html"
_DATA_MARK = "/*__HASIM_DATA__*/"
_TITLE_MARK = "__HASIM_TITLE__"


@dataclass(frozen=True)
class _Tracks:
    """Dense tracks of one world at the kept frames; arrays are (N, F), SI units."""

    times: FloatArray
    n_recorded: int
    ids: list[str]
    kind: IntArray
    pos: FloatArray  # (N, F, 3)
    vel: FloatArray  # (N, F, 3)
    heading: FloatArray
    level: IntArray
    active: BoolArray
    in_los: BoolArray


def select_frames(times: FloatArray, max_frames: int) -> IntArray:
    """Indices of at most ``max_frames`` instants spread evenly in time.

    Each of ``max_frames`` equally spaced target times between the first and the last
    instant takes the nearest recorded instant; duplicates are merged, so fewer
    indices come back when the recording is uneven. The first and last instants are
    always kept; every instant is kept when there are at most ``max_frames``.

    Args:
        times: sorted, distinct recording instants, s.
        max_frames: the cap (at least 2).

    Returns:
        Sorted distinct indices into ``times``.
    """
    n = int(times.size)
    if max_frames < 2:
        raise ValueError(f"max_frames must be at least 2, got {max_frames}")
    if n <= max_frames:
        return np.arange(n, dtype=np.int64)
    targets = np.linspace(times[0], times[-1], max_frames)
    right = np.clip(np.searchsorted(times, targets), 1, n - 1)
    left = right - 1
    nearer_left = targets - times[left] <= times[right] - targets
    idx = np.where(nearer_left, left, right).astype(np.int64)
    idx[0], idx[-1] = 0, n - 1
    return np.unique(idx)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _read_table(path: Path, world: int) -> pa.Table:
    """The required columns of ``world``, cast to the types used here."""
    if not path.is_file():
        raise UserError(f"{path}: no such file (a run directory of `hasim run` has one)")
    try:
        names = pq.read_schema(path).names
    except (pa.ArrowException, OSError) as exc:
        raise UserError(f"{path}: not a readable Parquet file ({_first_line(exc)})") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in names]
    if missing:
        raise UserError(f"{path}: missing column(s) {', '.join(missing)}")
    try:
        table = pq.read_table(path, columns=list(REQUIRED_COLUMNS))
        table = table.filter(pc.equal(table["world"], world))
        cols = [table[c].cast(_TYPES.get(c, pa.float64())) for c in REQUIRED_COLUMNS]
    except (pa.ArrowException, OSError) as exc:
        raise UserError(f"{path}: cannot read the columns ({_first_line(exc)})") from None
    table = pa.table(cols, names=list(REQUIRED_COLUMNS))
    if table.num_rows == 0:
        raise UserError(f"--world {world}: {path} has no rows for that world")
    nulls = [c for c in REQUIRED_COLUMNS if table[c].null_count]
    if nulls:
        raise UserError(f"{path}: missing values in column(s) {', '.join(nulls)}")
    return table


def _hold(values: np.ndarray[Any, Any], active: BoolArray) -> np.ndarray[Any, Any]:
    """``values`` (N, F, ...) with inactive samples replaced by the last active one.

    Samples before an aircraft's first active frame take that frame's value.
    """
    f = active.shape[1]
    idx = np.maximum.accumulate(np.where(active, np.arange(f), -1), axis=1)
    idx = np.where(idx < 0, np.argmax(active, axis=1)[:, None], idx)
    idx = idx.reshape(idx.shape + (1,) * (values.ndim - 2))
    return np.take_along_axis(values, idx, axis=1)


def _dense_tracks(table: pa.Table, path: Path, max_frames: int) -> _Tracks:
    """Scatter the rows into (aircraft, kept frame) arrays; drop never-active aircraft."""
    t = table["t_s"].to_numpy()
    if not np.isfinite(t).all():
        raise UserError(f"{path}: non-finite t_s values")
    times, t_inv = np.unique(t, return_inverse=True)
    sel = select_frames(times, max_frames)
    frame_of = np.full(times.size, -1, np.int64)
    frame_of[sel] = np.arange(sel.size)
    f_row = frame_of[t_inv]
    keep = f_row >= 0
    enc = table["id"].combine_chunks().dictionary_encode()
    a_row = enc.indices.to_numpy(zero_copy_only=False).astype(np.int64)[keep]
    f_row = f_row[keep]
    n, f = len(enc.dictionary), sel.size

    def dense(name: str, dtype: type[Any], fill: Any = 0) -> np.ndarray[Any, Any]:
        out = np.full((n, f), fill, dtype)
        out[a_row, f_row] = table[name].to_numpy(zero_copy_only=False)[keep]
        return out

    active = dense("active", np.bool_, False)
    pos = np.stack([dense(c, np.float64) for c in ("x_m", "y_m", "z_m")], axis=-1)
    vel = np.stack([dense(c, np.float64) for c in ("vx_mps", "vy_mps", "vz_mps")], axis=-1)
    heading = dense("heading_rad", np.float64)
    if not (np.isfinite(pos[active]).all() and np.isfinite(vel[active]).all()):
        raise UserError(f"{path}: non-finite position or velocity of an active aircraft")
    if not np.isfinite(heading[active]).all():
        raise UserError(f"{path}: non-finite heading of an active aircraft")
    alive = active.any(axis=1)
    if not alive.any():
        raise UserError(f"{path}: no aircraft is ever active")
    first = np.argmax(active[alive], axis=1)
    names = enc.dictionary.to_pylist()
    kind = dense("kind", np.int64)[alive]
    return _Tracks(
        times=times[sel],
        n_recorded=int(times.size),
        ids=[str(names[i]) for i in np.flatnonzero(alive)],
        kind=kind[np.arange(kind.shape[0]), first],
        pos=pos[alive],
        vel=vel[alive],
        heading=heading[alive],
        level=dense("level", np.int64)[alive],
        active=active[alive],
        in_los=dense("in_los", np.bool_, False)[alive] & active[alive],
    )


def _los_pairs(tr: _Tracks, sep: SeparationConfig) -> IntArray:
    """(P, 3) rows ``[frame, i, j]`` (i < j) of the pairs in loss of separation.

    Both aircraft flagged ``in_los`` and, at their exact positions, closer than the
    horizontal minimum and the vertical minimum (strict, as :mod:`hasim.sim.metrics`).
    The loop runs over the offset between flagged aircraft of one frame, so at most
    over the largest number of aircraft in LoS at once.
    """
    k, a = np.nonzero(tr.in_los.T)  # sorted by frame, then by aircraft
    h_m, v_m = sep.horizontal_nm * NM, sep.vertical_ft * FT
    found: list[IntArray] = [np.empty((0, 3), np.int64)]
    for off in range(1, k.size):
        e = np.arange(k.size - off)
        e = e[k[e] == k[e + off]]
        if e.size == 0:
            break
        i, j, fr = a[e], a[e + off], k[e]
        d = tr.pos[j, fr] - tr.pos[i, fr]
        ok = (np.hypot(d[:, 0], d[:, 1]) < h_m) & (np.abs(d[:, 2]) < v_m)
        found.append(np.stack([fr[ok], i[ok], j[ok]], axis=1).astype(np.int64))
    pairs = np.concatenate(found)
    return pairs[np.lexsort((pairs[:, 2], pairs[:, 1], pairs[:, 0]))]


def _delta(q: IntArray, wrap: int | None = None) -> list[int]:
    """Flattened aircraft-major deltas along time; first column absolute."""
    d = np.diff(q, axis=1, prepend=0)
    if wrap is not None:
        d[:, 1:] = (d[:, 1:] + wrap // 2) % wrap - wrap // 2
    out: list[int] = d.ravel().tolist()
    return out


def _rint(x: FloatArray) -> IntArray:
    return np.rint(x).astype(np.int64)


def _read_config(run_dir: Path) -> tuple[str | None, SeparationConfig, BoxConfig | None]:
    """Scenario name, separation minima and box of ``config.toml`` (defaults if absent)."""
    path = run_dir / "config.toml"
    if not path.is_file():
        return None, SeparationConfig(), None
    data = read_toml(path, "a run's config.toml")
    try:
        sep = SeparationConfig.model_validate(data.get("separation", {}))
        box = BoxConfig.model_validate(data.get("box", {}))
    except (ValidationError, ValueError) as exc:
        raise UserError(f"{path}: {_first_line(exc)}") from None
    name = data.get("name")
    return (name if isinstance(name, str) else None), sep, box


def _read_summary(run_dir: Path) -> dict[str, Any] | None:
    path = run_dir / "summary.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not valid JSON ({_first_line(exc)})") from None
    if not isinstance(data, dict):
        raise UserError(f"{path}: expected a JSON object")
    return data


def _summary_view(summary: dict[str, Any]) -> dict[str, Any]:
    """The figures of ``summary.json`` shown on the page (exact, unlike the frames)."""
    keys = ("los_events", "nmac_events", "time_in_los_s", "end_time_s", "seed", "hasim_version")
    return {k: summary[k] for k in keys if isinstance(summary.get(k), int | float | str)}


def replay_data(
    run_dir: str | Path, max_frames: int = DEFAULT_MAX_FRAMES, world: int = 0
) -> dict[str, Any]:
    """The JSON-ready data embedded in a replay page (format in ``docs/replay.md``).

    Args:
        run_dir: a run directory of ``hasim run``.
        max_frames: cap on the embedded frames (at least 2).
        world: which world of the run to show.

    Returns:
        A dict of plain Python values (ints, floats, strings, lists).

    Raises:
        UserError: a missing directory or file, a bad Parquet file or config.
    """
    run_dir = Path(run_dir)
    if max_frames < 2:
        raise UserError(f"--max-frames {max_frames}: must be at least 2")
    if not run_dir.is_dir():
        raise UserError(f"{run_dir}: no such run directory")
    name, sep, box = _read_config(run_dir)
    summary = _read_summary(run_dir)
    path = run_dir / "trajectories.parquet"
    tr = _dense_tracks(_read_table(path, world), path, max_frames)
    pairs = _los_pairs(tr, sep)

    pos = _hold(tr.pos, tr.active)
    vel = _hold(tr.vel, tr.active)
    level = np.clip(_hold(tr.level, tr.active), -1, 60)
    state = tr.active.astype(np.int64) + 2 * tr.in_los + 4 * (level + 1)
    hx, hy = box.half_extent_m() if box is not None else (math.inf, math.inf)
    if summary is not None and name is None and isinstance(summary.get("scenario"), str):
        name = summary["scenario"]
    return {
        "format": "hasim-replay",
        "version": FORMAT_VERSION,
        "meta": {
            "scenario": name or run_dir.resolve().name,
            "run_dir": run_dir.resolve().name,
            "world": world,
            "generator": f"hasim {__version__}",
            "n_recorded_frames": tr.n_recorded,
            "sep_h_nm": sep.horizontal_nm,
            "sep_v_ft": sep.vertical_ft,
            "box_half_x_nm": hx / NM if math.isfinite(hx) else None,
            "box_half_y_nm": hy / NM if math.isfinite(hy) else None,
            "floor_ft": box.floor_ft if box is not None else None,
            "ceiling_ft": box.ceiling_ft if box is not None else None,
        },
        "summary": _summary_view(summary) if summary is not None and world == 0 else None,
        "units": {"nm_m": NM, "ft_m": FT},
        "scale": {"xy_m": XY_QUANT_M, "z_ft": 1, "spd_kt": 1, "hdg_deg": 1, "vs_fpm": VS_QUANT_FPM},
        "nFrames": int(tr.times.size),
        "nAircraft": len(tr.ids),
        "ids": tr.ids,
        "kind": tr.kind.tolist(),
        "t_ms": _delta(_rint(tr.times / T_QUANT_S)[None]),
        "x": _delta(_rint(pos[..., 0] / XY_QUANT_M)),
        "y": _delta(_rint(pos[..., 1] / XY_QUANT_M)),
        "z": _delta(_rint(m_to_ft(pos[..., 2]))),
        "spd": _delta(_rint(mps_to_kt(np.linalg.norm(vel, axis=-1)))),
        "hdg": _delta(_rint(rad_to_deg(_hold(tr.heading, tr.active))) % 360, wrap=360),
        "vs": _delta(_rint(mps_to_fpm(vel[..., 2]) / VS_QUANT_FPM)),
        "st": _delta(state),
        "pairs": pairs.ravel().tolist(),
    }


def render_replay_html(data: dict[str, Any]) -> str:
    """The page: the packaged template with ``data`` inlined as JSON.

    ``<``, ``>`` and ``&`` are escaped as ``\\u003c`` ... inside the JSON, so no
    aircraft id can close the script element.
    """
    template = resources.files("hasim.viz").joinpath(_TEMPLATE).read_text(encoding="utf-8")
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    title = html.escape(f"hasim replay: {data['meta']['scenario']}")
    return template.replace(_TITLE_MARK, title).replace(_DATA_MARK, text)


def build_replay(
    run_dir: str | Path,
    out_path: str | Path,
    max_frames: int = DEFAULT_MAX_FRAMES,
    world: int = 0,
) -> Path:
    """Write the self-contained replay page of a run.

    Args:
        run_dir: a run directory of ``hasim run`` (``trajectories.parquet`` required;
            ``config.toml`` and ``summary.json`` used when present).
        out_path: the HTML file to write (atomically; parent directories are created).
        max_frames: cap on the embedded frames, spread evenly in time (at least 2).
        world: which world of the run to show.

    Returns:
        ``out_path`` as a :class:`~pathlib.Path`.

    Raises:
        UserError: bad input (nothing is written).
    """
    out = Path(out_path)
    if out.is_dir():
        raise UserError(f"--out {out}: is a directory")
    page = render_replay_html(replay_data(run_dir, max_frames=max_frames, world=world))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out, page)
    except OSError as exc:
        raise UserError(f"--out {out}: {exc.strerror or _first_line(exc)}") from None
    return out
