"""Real traffic from OpenSky state vectors (CSV or Parquet) into a scenario (DESIGN 8.3).

Two kinds of problems, kept apart (docs/traffic.md):

* **A malformed file** is a :class:`~hasim.io.UserError` naming the file, the line or
  row and the column (:func:`hasim.scenarios.statevectors.read_state_vectors`).
  Nothing is imported.
* **Imperfect real data** never stops the import and is never dropped silently:
  every aircraft of the file ends up imported or excluded with its reason, and
  every clip and fill is listed in the :class:`~hasim.scenarios.importing.ImportReport`
  with the ids.

The state of each aircraft is its last report at or before the import time
(default: the latest time in the file), as reported (no extrapolation). OpenSky's
``velocity`` is a ground speed (horizontal), so the 3-D speed is
``sqrt(velocity^2 + vertrate^2)`` and a climbing aircraft keeps its reported
horizontal speed (no wind in hasim: the airspeed is that 3-D speed); the true track
is converted to the frame's grid heading.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hasim.geometry.frames import latlon_to_local
from hasim.io import UserError
from hasim.scenarios.importing import (
    MAX_VERTICAL_RATE_FPM,
    ImportReport,
    circular_centre,
    clip_envelope,
    imported_scenario,
    note_initial_los,
)
from hasim.scenarios.schema import DynamicsConfig, ScenarioConfig
from hasim.scenarios.statevectors import NUMERIC_COLUMNS, StateVectors, read_state_vectors
from hasim.scenarios.traffic import beyond_box_targets, grid_heading_from_true
from hasim.units import FT, KM, NM, m_to_ft, mps_to_fpm, mps_to_kt

__all__ = ["import_opensky"]


def _unique_ids(names: list[str], keys: list[str], report: ImportReport) -> list[str]:
    """Ids from names (callsigns, else keys); every colliding name becomes ``name_key``."""
    base = [n or k for n, k in zip(names, keys, strict=True)]
    count: dict[str, int] = {}
    for b in base:
        count[b] = count.get(b, 0) + 1
    ids = []
    for b, k in zip(base, keys, strict=True):
        new = b if count[b] == 1 or b == k else f"{b}_{k}"
        if new != b:
            report.renamed[k] = new
        ids.append(new)
    return ids


PLAUSIBLE_MIN_SPEED_KT: tuple[tuple[float, float], ...] = ((20000.0, 150.0), (10000.0, 100.0))
"""(altitude ft, ground speed kt), highest band first: an airborne report at or above the
altitude and below the speed is hardly an aircraft in flight (a jet at FL200 flies 250 kt
or more; a ground speed this low up there is a stuck transponder or a glider, not
traffic to import)."""


def _implausible(alt_m: float, gs_mps: float) -> str:
    """Why an airborne report is implausible ("" when it is not)."""
    alt_ft, gs_kt = float(m_to_ft(alt_m)), float(mps_to_kt(gs_mps))
    for above_ft, min_kt in PLAUSIBLE_MIN_SPEED_KT:
        if alt_ft >= above_ft and gs_kt < min_kt:
            return (
                f"{gs_kt:.0f} kt at {alt_ft:.0f} ft (at least {min_kt:g} kt above {above_ft:g} ft)"
            )
    return ""


def _select(
    tab: StateVectors, time_s: float | None, src: str
) -> tuple[float, list[str], dict[str, int]]:
    """Import time, aircraft keys (icao24, file order) and the chosen row of each."""
    t = tab.num["time"]
    ok = ~np.isnan(t) & np.array([bool(k) for k in tab.icao24])
    if not ok.any():
        raise UserError(f"{src}: no row has both a time and an icao24")
    t_sel = float(np.max(t[ok])) if time_s is None else float(time_s)
    if time_s is not None and t_sel < float(np.min(t[ok])):
        raise UserError(
            f"{src}: --time {t_sel:.0f} is before the first report ({np.min(t[ok]):.0f})"
        )
    keys = list(dict.fromkeys(k for k in tab.icao24 if k))
    best: dict[str, int] = {}
    for r in np.flatnonzero(ok & (t <= t_sel)):  # last report at or before t (ties: last line)
        k = tab.icao24[r]
        if k not in best or t[r] >= t[best[k]]:
            best[k] = int(r)
    return t_sel, keys, best


def import_opensky(
    path: str | Path,
    *,
    time_s: float | None = None,
    centre_deg: tuple[float, float] | None = None,
    box_width_km: float = 600.0,
    box_length_km: float = 300.0,
    max_age_s: float = 60.0,
    max_vertical_rate_fpm: float = MAX_VERTICAL_RATE_FPM,
    destination_beyond_nm: float = 50.0,
    duration_s: float = 3600.0,
    pilot: str = "level0",
    name: str | None = None,
) -> tuple[ScenarioConfig, ImportReport]:
    """A scenario of the traffic in an OpenSky file at one instant (rules: docs/traffic.md).

    Args:
        path: CSV, or Parquet (suffix ``.parquet``/``.pq``).
        time_s: import time, unix s (default: the latest report).
        centre_deg: frame centre (lat, lon) (default: mean of the airborne aircraft).
        box_width_km, box_length_km: the box about the centre; aircraft outside are excluded.
        max_age_s: a last report older than this at ``time_s`` is stale (excluded).
        max_vertical_rate_fpm: |vertical rate| limit (also the +-10 deg pitch limit).
        destination_beyond_nm: destinations lie this far past the box edge on the track.
        duration_s, pilot, name: the scenario's ``[sim] duration_s``, pilot and name.

    Returns:
        The validated scenario (kind manned, lat/lon starts, ``[frame]``) and the report.

    Raises:
        UserError: malformed file, ``time_s`` before the first report, or no aircraft left.
    """
    src = str(path)
    tab = read_state_vectors(path)
    rep = ImportReport(source=src, fmt="opensky")
    rep.rows["rows in file"] = len(tab.where)
    first = dict.fromkeys(tab.raw)
    if len(first) < len(tab.raw):
        rep.rows["exact duplicate rows dropped"] = len(tab.raw) - len(first)
    t_sel, keys, best = _select(tab, time_s, src)
    rep.time_s = t_sel
    pairs = {(tab.icao24[r], tab.num["time"][r]) for r in range(len(tab.raw))}
    conflicting = len(set(zip(tab.icao24, tab.num["time"], tab.raw, strict=True))) - len(pairs)
    if conflicting:
        rep.rows["rows with the same icao24 and time, other values (last line kept)"] = conflicting
    last_cs = {k: c for k, c in zip(tab.icao24, tab.callsign, strict=True) if k and c}
    names = [(tab.callsign[best[k]] if k in best else "") or last_cs.get(k, "") for k in keys]
    ids = _unique_ids(names, keys, rep)
    rep.aircraft_in_source = ids
    lines = [r for r in range(len(tab.raw)) if not tab.icao24[r] or np.isnan(tab.num["time"][r])]
    if lines:
        rep.rows["rows without icao24 or time (unusable)"] = len(lines)
        rep.notes.append("unusable rows at " + ", ".join(tab.where[r] for r in lines[:50]))
    for col in NUMERIC_COLUMNS:  # every missing field of the file, kept rows or not
        n_missing = int(np.isnan(tab.num[col]).sum())
        if n_missing:
            rep.rows[f"rows with {col} missing"] = n_missing
    n_ground = int(np.isnan(tab.onground).sum())
    if n_ground:
        rep.rows["rows with onground missing"] = n_ground
    dyn = DynamicsConfig()
    timed = {k for k, t in zip(tab.icao24, tab.num["time"], strict=True) if not math.isnan(t)}
    keep: list[tuple[str, int]] = []
    for ident, k in zip(ids, keys, strict=True):  # per-aircraft bookkeeping for the report
        r = best.get(k)
        if r is None:
            why = "first report after the import time" if k in timed else "no report has a time"
            rep.exclude(why, ident)
            continue
        age = t_sel - float(tab.num["time"][r])
        if age > max_age_s:
            rep.exclude(f"stale: last report more than {max_age_s:g} s old", ident, f"{age:.0f} s")
        elif tab.onground[r] == 1.0:
            rep.exclude("on ground", ident)
        elif gone := [c for c in NUMERIC_COLUMNS[1:6] if np.isnan(tab.num[c][r])]:
            rep.exclude("missing fields", ident, " ".join(gone))
        else:
            keep.append((ident, r))
            if why := _implausible(tab.num["baroaltitude"][r], tab.num["velocity"][r]):
                rep.flagged.setdefault(
                    "implausible: airborne below the speed envelope (imported as reported)", {}
                )[ident] = why
            if np.isnan(tab.onground[r]):
                rep.filled.setdefault("onground missing: taken as airborne", []).append(ident)
            if np.isnan(tab.num["vertrate"][r]):
                rep.filled.setdefault("vertrate missing: set to 0", []).append(ident)
    if not keep:
        raise UserError(
            f"{src}: no airborne aircraft to import; " + "; ".join(rep.summary_lines()[1:])
        )
    rows = np.array([r for _, r in keep])
    kid = [i for i, _ in keep]
    lat, lon = tab.num["lat"][rows], tab.num["lon"][rows]
    lat0, lon0 = centre_deg if centre_deg is not None else circular_centre(lat, lon)
    rep.centre_lat_deg, rep.centre_lon_deg = lat0, lon0
    x, y = latlon_to_local(lat, lon, lat0, lon0)
    hx, hy = 0.5 * box_width_km * KM, 0.5 * box_length_km * KM
    inside = (np.abs(x) <= hx) & (np.abs(y) <= hy)
    for o in np.flatnonzero(~inside):
        rep.exclude("outside the box", kid[o], f"x {x[o] / KM:.1f} km, y {y[o] / KM:.1f} km")
    sel = np.flatnonzero(inside)
    if sel.size == 0:
        raise UserError(
            f"{src}: every airborne aircraft is outside the {box_width_km} x {box_length_km} km box"
        )
    kid = [kid[o] for o in sel]
    rows, lat, lon, x, y = rows[sel], lat[sel], lon[sel], x[sel], y[sel]
    alt = tab.num["baroaltitude"][rows]
    vz = np.nan_to_num(tab.num["vertrate"][rows], nan=0.0)
    speed = np.hypot(tab.num["velocity"][rows], vz)  # ground speed is horizontal
    alt, speed, vz = clip_envelope(kid, alt, speed, vz, dyn, max_vertical_rate_fpm, rep)
    psi = grid_heading_from_true(lat, lon, tab.num["heading"][rows], lat0, lon0)
    dest = beyond_box_targets(
        np.column_stack([x, y]), alt, psi, vz, speed, (hx, hy),
        destination_beyond_nm * NM, (0.0, 45000.0 * FT),
    )  # fmt: skip
    rep.imported = kid
    note_initial_los(kid, np.column_stack([x, y, alt]), rep)
    ages = t_sel - tab.num["time"][rows]
    rep.notes.append(f"report ages at the import time: up to {float(np.max(ages)):.0f} s")
    aircraft = [
        {
            "id": ident,
            "kind": "manned",
            "lat_deg": float(lat[k]),
            "lon_deg": float(lon[k]),
            "alt_ft": float(m_to_ft(alt[k])),
            "heading_deg": float(np.mod(math.degrees(psi[k]), 360.0)),
            "speed_kt": float(mps_to_kt(speed[k])),
            "vertical_rate_fpm": float(mps_to_fpm(vz[k])),
            "destination": {
                "x_nm": float(dest[k, 0] / NM),
                "y_nm": float(dest[k, 1] / NM),
                "alt_ft": float(m_to_ft(dest[k, 2])),
            },
            "pilot": pilot,
        }
        for k, ident in enumerate(kid)
    ]
    return imported_scenario(
        name or f"opensky_{Path(src).stem}", rep, aircraft, box_width_km, box_length_km, duration_s
    ), rep
