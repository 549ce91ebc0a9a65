"""Recorded tracks in scenario files: ``track = [[t_s, lat, lon, alt_ft, ve, vn, vu], ...]``.

An ``[[aircraft]]`` entry with a ``track`` flies it open loop
(:mod:`hasim.dynamics.tracks`): rows of time (s, from >= 0, strictly increasing; the
aircraft enters the run at its first row),
latitude and longitude (deg), altitude (ft) and the east, north and up velocity (kt,
kt, ft/min), as a DAIDALUS ``.daa`` file or an ADS-B history gives them. The scenario
needs a ``[frame]``; the aircraft's start (``lat_deg``, ``lon_deg``, ``alt_ft``) is the
first row, and its plan (destination or waypoint) the last one when none is given.
:func:`check_track` validates the rows; :func:`recorded_tracks` builds the engine's
arrays (local positions by the frame's projection, local velocities turned by the
grid convergence at each row).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hasim.dynamics.tracks import RecordedTracks
from hasim.geometry.frames import grid_heading_from_true, latlon_to_local
from hasim.types import FloatArray
from hasim.units import FPM, FT, KT

__all__ = ["MAX_TRACK_ROWS", "TRACK_COLUMNS", "check_track", "recorded_tracks", "track_si"]

TRACK_COLUMNS: tuple[str, ...] = (
    "t_s", "lat_deg", "lon_deg", "alt_ft", "v_east_kt", "v_north_kt", "v_up_fpm",
)  # fmt: skip
"""The columns of a ``track`` row."""
MAX_TRACK_ROWS: int = 200_000
"""Rows per track (55 h at 1 s)."""
_MAX_SPEED_KT = 2000.0
_MAX_VS_FPM = 30000.0


def check_track(rows: Sequence[Sequence[float]]) -> str | None:
    """The first problem of a track's rows (one line, naming the row), or None."""
    if len(rows) < 2:
        return "needs at least 2 rows"
    if len(rows) > MAX_TRACK_ROWS:
        return f"{len(rows)} rows is more than {MAX_TRACK_ROWS}"
    prev = -math.inf
    for k, row in enumerate(rows):
        if len(row) != len(TRACK_COLUMNS):
            names = ", ".join(TRACK_COLUMNS)
            return f"row {k}: {len(row)} values, need {len(TRACK_COLUMNS)} ({names})"
        if not all(math.isfinite(float(x)) for x in row):
            return f"row {k}: not finite"
        t, lat, lon, _, ve, vn, vu = (float(x) for x in row)
        if k == 0 and t < 0.0:
            return f"row 0: t_s must be >= 0 (got {t:g})"
        if t <= prev:
            return f"row {k}: t_s {t:g} is not after the previous row's {prev:g}"
        if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0):
            return f"row {k}: lat/lon ({lat:g}, {lon:g}) outside [-90, 90] x [-180, 180]"
        if math.hypot(ve, vn) > _MAX_SPEED_KT or abs(vu) > _MAX_VS_FPM:
            return f"row {k}: velocity beyond {_MAX_SPEED_KT:g} kt / {_MAX_VS_FPM:g} ft/min"
        prev = t
    return None


def track_si(rows: Sequence[Sequence[float]]) -> FloatArray:
    """(K, 7) rows in SI: t s, lat deg, lon deg, alt m, v_east, v_north, v_up m/s."""
    a = np.asarray(rows, dtype=np.float64)
    scale = np.array([1.0, 1.0, 1.0, FT, KT, KT, FPM])
    out: FloatArray = a * scale
    return out


def _local_velocity(si: FloatArray, lat0: float, lon0: float) -> FloatArray:
    """(K, 3) velocities in the local frame: the horizontal velocity turned by the grid
    convergence at each row (the projected direction of a 50 m great-circle step)."""
    ve, vn = si[:, 4], si[:, 5]
    gs = np.hypot(ve, vn)
    true_deg = np.rad2deg(np.arctan2(ve, vn))
    psi = grid_heading_from_true(si[:, 1], si[:, 2], true_deg, lat0, lon0)
    return np.stack([gs * np.sin(psi), gs * np.cos(psi), si[:, 6]], axis=-1)


def recorded_tracks(
    tracks: Sequence[Sequence[FloatArray | None]], n_slots: int, frame_deg: tuple[float, float]
) -> RecordedTracks:
    """The engine's arrays of every world's tracks (None: the slot flies no track)."""
    w = len(tracks)
    k = max((t.shape[0] for row in tracks for t in row if t is not None), default=2)
    out = {
        "t_s": np.zeros((w, n_slots, k)), "pos": np.zeros((w, n_slots, k, 3)),
        "vel": np.zeros((w, n_slots, k, 3)), "geo": np.zeros((w, n_slots, k, 3)),
        "v_enu": np.zeros((w, n_slots, k, 3)),
    }  # fmt: skip
    tracked = np.zeros((w, n_slots), bool)
    n = np.zeros((w, n_slots), np.int64)
    lat0, lon0 = frame_deg
    for wi, row in enumerate(tracks):
        for j, si in enumerate(row):
            if si is None:
                continue
            m = si.shape[0]
            pad = np.concatenate([np.arange(m), np.full(k - m, m - 1)])
            x, y = latlon_to_local(si[:, 1], si[:, 2], lat0, lon0)
            pos = np.stack([x, y, si[:, 3]], axis=-1)
            parts = {
                "t_s": si[:, 0], "pos": pos, "vel": _local_velocity(si, lat0, lon0),
                "geo": si[:, 1:4], "v_enu": si[:, 4:7],
            }  # fmt: skip
            for name, value in parts.items():
                out[name][wi, j] = value[pad]
            tracked[wi, j], n[wi, j] = True, m
    return RecordedTracks(tracked=tracked, n=n, **out)
