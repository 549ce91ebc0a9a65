"""OpenSky history as recorded tracks: ``hasim import opensky FILE --history`` (docs/traffic.md).

Every aircraft's airborne reports between ``start_s`` and ``end_s`` become a recorded
track (:mod:`hasim.scenarios.tracks`) flown open loop: real traffic replayed as
non-cooperative intruders that do not react, for UAS added to the scenario (with
``[daa]``, DO-365 alerting against it; docs/daa.md). Each report gives a row: time
from ``start_s``, latitude, longitude, barometric altitude, the east/north velocity of
the ground speed along the true track, and the vertical rate (missing: 0, counted). An
aircraft enters the run at its first report and leaves it after its last, or while it
is outside the box. Reports on the ground, with a missing position, altitude, speed or
track, or at the time of an earlier one are left out and counted; vertical rates
beyond ``max_vertical_rate_fpm`` are clipped and listed; an aircraft with fewer than
two usable reports is excluded with its reason. Nothing is dropped silently.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hasim.io import UserError
from hasim.scenarios.importing import (
    MAX_VERTICAL_RATE_FPM,
    ImportReport,
    circular_centre,
    imported_scenario,
)
from hasim.scenarios.opensky import _unique_ids
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.statevectors import read_state_vectors
from hasim.units import FPM, KT, m_to_ft

__all__ = ["import_opensky_history"]


def import_opensky_history(
    path: str | Path,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    centre_deg: tuple[float, float] | None = None,
    box_width_km: float = 600.0,
    box_length_km: float = 300.0,
    max_vertical_rate_fpm: float = MAX_VERTICAL_RATE_FPM,
    name: str | None = None,
) -> tuple[ScenarioConfig, ImportReport]:
    """A scenario of every aircraft's reports in [start_s, end_s] as recorded tracks.

    Args:
        path: OpenSky state vectors (CSV or Parquet; the ``traffic`` layout too).
        start_s, end_s: the window, unix s (default: the file's first and last report).
        centre_deg: frame centre (default: the circular mean of the kept reports).
        box_width_km, box_length_km: the box (traffic outside is inactive there).
        max_vertical_rate_fpm: |vertical rate| limit of a row.
        name: scenario name.

    Raises:
        UserError: a malformed file, an empty window, or no aircraft with two reports.
    """
    src = str(path)
    tab = read_state_vectors(path)
    rep = ImportReport(source=src, fmt="opensky history")
    t = tab.num["time"]
    if not np.isfinite(t).any():
        raise UserError(f"{src}: no report has a time")
    t0 = float(np.nanmin(t)) if start_s is None else float(start_s)
    t1 = float(np.nanmax(t)) if end_s is None else float(end_s)
    if not t1 > t0:
        raise UserError(f"{src}: the window [{t0:g}, {t1:g}] s is empty")
    rep.time_s = t0
    keys = list(dict.fromkeys(k for k in tab.icao24 if k))
    last_cs = {k: c for k, c in zip(tab.icao24, tab.callsign, strict=True) if k and c}
    ids = _unique_ids([last_cs.get(k, "") for k in keys], keys, rep)
    rep.aircraft_in_source = ids
    by_key: dict[str, list[int]] = {}
    for r, k in enumerate(tab.icao24):
        if k and math.isfinite(t[r]) and t0 <= t[r] <= t1:
            by_key.setdefault(k, []).append(r)
    need = ("lat", "lon", "baroaltitude", "velocity", "heading")
    counts = dict.fromkeys(("on ground", "missing fields", "same time as an earlier one"), 0)
    tracks: dict[str, np.ndarray] = {}
    for ident, k in zip(ids, keys, strict=True):
        rows = sorted(by_key.get(k, []), key=lambda r: (t[r], r))
        keep: list[int] = []
        for r in rows:
            if tab.onground[r] == 1.0:
                counts["on ground"] += 1
            elif any(math.isnan(tab.num[c][r]) for c in need):
                counts["missing fields"] += 1
            elif keep and t[r] <= t[keep[-1]]:
                counts["same time as an earlier one"] += 1
            else:
                keep.append(r)
        if len(keep) < 2:
            rep.exclude("fewer than two airborne reports in the window", ident, f"{len(keep)}")
            continue
        a = np.array(keep)
        vz = tab.num["vertrate"][a]
        if np.isnan(vz).any():
            rep.filled.setdefault("vertrate missing: set to 0", []).append(ident)
        vz = np.nan_to_num(vz, nan=0.0)
        lim = max_vertical_rate_fpm * FPM
        if np.any(np.abs(vz) > lim):
            worst = float(vz[np.argmax(np.abs(vz))])
            rep.clipped.setdefault(f"vertical rate to +-{max_vertical_rate_fpm:g} ft/min", {})[
                ident
            ] = worst / FPM
            vz = np.clip(vz, -lim, lim)
        trk = np.deg2rad(tab.num["heading"][a])
        gs = tab.num["velocity"][a]
        tracks[ident] = np.column_stack([
            t[a] - t0, tab.num["lat"][a], tab.num["lon"][a], m_to_ft(tab.num["baroaltitude"][a]),
            gs * np.sin(trk) / KT, gs * np.cos(trk) / KT, vz / FPM,
        ])  # fmt: skip
    for why, n in counts.items():
        if n:
            rep.rows[f"reports left out: {why}"] = n
    if not tracks:
        raise UserError(f"{src}: no aircraft has two airborne reports in the window")
    first = np.array([tr[0, 1:3] for tr in tracks.values()])
    lat0, lon0 = centre_deg if centre_deg is not None else circular_centre(first[:, 0], first[:, 1])
    rep.centre_lat_deg, rep.centre_lon_deg = float(lat0), float(lon0)
    aircraft = []
    for ident, tr in tracks.items():
        ve, vn, vu = tr[0, 4] * KT, tr[0, 5] * KT, tr[0, 6] * FPM
        aircraft.append({
            "id": ident, "kind": "manned",
            "lat_deg": float(tr[0, 1]), "lon_deg": float(tr[0, 2]), "alt_ft": float(tr[0, 3]),
            "heading_deg": float(np.mod(math.degrees(math.atan2(ve, vn)), 360.0)),
            "speed_kt": max(float(math.sqrt(ve * ve + vn * vn + vu * vu) / KT), 1.0),
            "track": tr.tolist(),
        })  # fmt: skip
        rep.imported.append(ident)
    late = sum(1 for tr in tracks.values() if tr[0, 0] > 0)
    rep.notes.append(
        f"window {t0:.0f}-{t1:.0f} unix s; every aircraft flies its reports as a recorded "
        f"track ({late} enter after the start)"
    )
    cfg = imported_scenario(
        name or f"opensky_history_{Path(src).stem}", rep, aircraft, box_width_km, box_length_km,
        t1 - t0,
    )  # fmt: skip
    return cfg, rep
