"""Import a DAIDALUS ``.daa`` encounter file as a scenario (``hasim import daa``; docs/daa.md).

A ``.daa`` file (DAIDALUS's encounter format) has a header line of column names
(``NAME, lat, lon, alt, vx, vy, vz, time``, or ``trk, gs, vs`` for the velocity: true
track, ground speed, vertical speed; other columns are ignored), a line of units
(``unitless, [deg], [deg], [ft], [knot], [knot], [fpm], [s]``) and one row per aircraft
and time, comma- or blank-separated; ``vx``/``vy`` are the east and north velocities;
``#`` lines are comments. The first aircraft
named is the ownship: it becomes the UAS, the DAA ownship; every other aircraft is an
intruder. Every aircraft flies its rows as a recorded track (open loop,
:mod:`hasim.dynamics.tracks`), so nothing resolves (``[saa] equipped = "none"``), and
the UAS alerts with DO-365B (``[daa] alerting = "DO_365B_no_SUM"``, ``projection =
"daidalus"``): ``hasim run`` of the scenario then gives DAIDALUS's alert levels, times to
the volumes, modified tau and HMD (docs/daa.md). Frame at the ownship's first
position, no box, 1 s steps, recorded every 1 s. An aircraft that does not start at
the file's first time is excluded (tracks start at 0) and reported. The file is read
as text (at most 64 MiB); a malformed line is a one-line error with its number.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from hasim.io import UserError
from hasim.scenarios.importing import ImportReport, imported_scenario
from hasim.scenarios.schema import ScenarioConfig
from hasim.units import FPM, FT, KT, m_to_ft, mps_to_kt

__all__ = ["import_daa", "parse_daa"]

_MAX_BYTES = 64 << 20
_BASE = ("name", "lat", "lon", "alt", "time")
_VELOCITY = (("vx", "vy", "vz"), ("trk", "gs", "vs"))  # east/north/up, or track/speed/rate
_UNITS: dict[str, dict[str, float]] = {  # unit -> factor to SI, per quantity kind
    "deg": {"deg": 1.0},
    "alt": {"ft": FT, "m": 1.0},
    "hv": {"knot": KT, "kn": KT, "m/s": 1.0, "fpm": FPM},
    "vz": {"fpm": FPM, "m/s": 1.0, "knot": KT, "ft/min": FPM},
    "time": {"s": 1.0},
}
_KIND = {
    "lat": "deg", "lon": "deg", "alt": "alt", "vx": "hv", "vy": "hv", "vz": "vz", "time": "time",
    "trk": "deg", "gs": "hv", "vs": "vz",
}  # fmt: skip
_ID_BAD = re.compile(r"[^A-Za-z0-9_-]")


def _split(line: str) -> list[str]:
    return [c for c in re.split(r"[,\s]+", line.strip()) if c]


def parse_daa(text: str, source: str) -> dict[str, np.ndarray]:
    """Rows per aircraft name, in file order: (K, 7) t s, lat, lon deg, alt m, ve, vn, vu m/s.

    Raises:
        UserError: no header, unknown columns or units, a malformed row (its line).
    """
    lines = [
        (k + 1, ln)
        for k, ln in enumerate(text.splitlines())
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if len(lines) < 3:
        raise UserError(f"{source}: not a .daa file (a header, a units line and rows needed)")
    head = [c.lower() for c in _split(lines[0][1])]
    vel = next((v for v in _VELOCITY if all(c in head for c in v)), None)
    if "sx" in head and "lat" not in head:
        raise UserError(f"{source}: Euclidean (sx, sy, sz) files are not read; lat/lon only")
    need = (*_BASE, *(vel or _VELOCITY[0]))
    missing = [c for c in need if c not in head]
    if missing:
        raise UserError(f"{source}:{lines[0][0]}: missing column(s) {', '.join(missing)}")
    assert vel is not None
    units = [u.strip("[]") for u in _split(lines[1][1])]
    if len(units) != len(head):
        raise UserError(f"{source}:{lines[1][0]}: {len(units)} units for {len(head)} columns")
    col = {c: head.index(c) for c in need}
    scale: dict[str, float] = {}
    for c in need[1:]:
        u = units[col[c]]
        if u not in _UNITS[_KIND[c]]:
            raise UserError(f"{source}:{lines[1][0]}: column {c}: unit [{u}] not supported")
        scale[c] = _UNITS[_KIND[c]][u]
    out: dict[str, list[list[float]]] = {}
    for no, ln in lines[2:]:
        cells = _split(ln)
        if len(cells) != len(head):
            raise UserError(f"{source}:{no}: {len(cells)} values for {len(head)} columns")
        try:
            vals = {c: float(cells[col[c]]) * scale[c] for c in need[1:]}
        except ValueError:
            raise UserError(f"{source}:{no}: a value is not a number") from None
        if not all(math.isfinite(v) for v in vals.values()):
            raise UserError(f"{source}:{no}: a value is not finite")
        if vel[0] == "vx":
            ve, vn, vu = vals["vx"], vals["vy"], vals["vz"]
        else:  # true track (deg) and ground speed
            trk = math.radians(vals["trk"])
            ve, vn, vu = vals["gs"] * math.sin(trk), vals["gs"] * math.cos(trk), vals["vs"]
        out.setdefault(cells[col["name"]], []).append(
            [vals["time"], vals["lat"], vals["lon"], vals["alt"], ve, vn, vu]
        )
    return {name: np.array(rows) for name, rows in out.items()}


def _ident(name: str, taken: set[str]) -> str:
    base = _ID_BAD.sub("_", name)[:28] or "AC"
    ident, k = base, 1
    while ident in taken:
        k += 1
        ident = f"{base}_{k}"
    return ident


def import_daa(path: str | Path, *, name: str | None = None) -> tuple[ScenarioConfig, ImportReport]:
    """The scenario of a ``.daa`` file (module doc) and its import report.

    Raises:
        UserError: unreadable or malformed file, fewer than two aircraft, an ownship
            whose rows do not increase in time.
    """
    src = str(path)
    p = Path(path)
    try:
        if p.stat().st_size > _MAX_BYTES:
            raise UserError(f"{src}: larger than 64 MiB")
        text = p.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise UserError(f"{src}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{src}: cannot read as UTF-8 text ({exc})") from None
    per = parse_daa(text, src)
    names = list(per)
    if len(names) < 2:
        raise UserError(f"{src}: needs an ownship and at least one intruder")
    t0 = float(per[names[0]][0, 0])
    rep = ImportReport(source=src, fmt="daa", aircraft_in_source=names)
    own = per[names[0]]
    rep.centre_lat_deg, rep.centre_lon_deg = float(own[0, 1]), float(own[0, 2])
    duration = float(own[-1, 0] - t0)
    taken: set[str] = set()
    aircraft: list[dict[str, Any]] = []
    for k, nm in enumerate(names):
        rows = per[nm]
        if rows[0, 0] != t0:
            rep.exclude("starts after the file's first time", nm, f"first time {rows[0, 0]:g} s")
            continue
        if np.any(np.diff(rows[:, 0]) <= 0):
            raise UserError(f"{src}: aircraft {nm}: times do not increase")
        ident = _ident(nm, taken)
        taken.add(ident)
        track = np.column_stack([
            rows[:, 0] - t0, rows[:, 1], rows[:, 2], m_to_ft(rows[:, 3]),
            mps_to_kt(rows[:, 4]), mps_to_kt(rows[:, 5]), rows[:, 6] / FPM,
        ])  # fmt: skip
        ve, vn, vu = rows[0, 4:7]
        entry: dict[str, Any] = {
            "id": ident,
            "kind": "uas" if k == 0 else "manned",
            "lat_deg": float(track[0, 1]),
            "lon_deg": float(track[0, 2]),
            "alt_ft": float(track[0, 3]),
            "speed_kt": float(mps_to_kt(math.sqrt(ve * ve + vn * vn + vu * vu))) or 1.0,
            "heading_deg": float(np.mod(math.degrees(math.atan2(ve, vn)), 360.0)),
            "track": track.tolist(),
        }
        aircraft.append(entry)
        rep.imported.append(nm)
        duration = max(duration, float(rows[-1, 0] - t0))
    if len(aircraft) < 2:
        raise UserError(f"{src}: no intruder starts with the ownship")
    rep.notes.append(
        f"{names[0]} is the ownship (the UAS, DO-365B alerting); every aircraft flies its "
        "recorded track"
    )
    cfg = imported_scenario(name or f"daa_{p.stem}", rep, aircraft, None, None, max(duration, 1.0))
    data = cfg.model_dump(mode="json", exclude_none=True)
    data["sim"] = {**data["sim"], "dt_s": 1.0, "record_every_s": 1.0}
    data["saa"] = {"equipped": "none"}
    data["daa"] = {"alerting": "DO_365B_no_SUM", "projection": "daidalus", "bands": True}
    from hasim.scenarios.loader import parse_scenario

    return parse_scenario(data, src), rep
