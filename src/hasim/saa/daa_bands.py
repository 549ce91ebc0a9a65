"""DAA guidance bands in a run: each DAA ownship's bands at every instant (docs/daa.md).

With ``[daa] bands = true`` the DAA monitor (:mod:`hasim.saa.daa`) keeps one
:class:`~hasim.saa.bands_filter.BandsTracker` per ownship and, at every instant, computes
its horizontal direction, horizontal speed and vertical speed bands against all its
active intruders (:mod:`hasim.saa.bands`), in the geometry the alerting uses. The rows
(one per instant, ownship, family and band piece) become ``daa_bands.parquet``: the
piece's edges in the family's unit (deg, kt, fpm, the units DAIDALUS prints), its region,
and the instant's current region, resolutions, preferred side and recovery time.

The bands search is per ownship (a kinematic search of up to 361 manoeuvres per family
and intruder, DAIDALUS-style): a run with many DAA ownships pays for it every instant.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hasim.saa.alerting import AlertingParams
from hasim.saa.bands import DO_365B_BANDS, BandsParams, Family
from hasim.saa.bands_filter import BandsTracker
from hasim.saa.bands_regions import REGIONS
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import FPM, KT

__all__ = ["BANDS_COLUMNS", "FAMILY_UNITS", "BandsLog"]

FAMILY_UNITS: dict[Family, tuple[str, float]] = {
    "hdir": ("deg", float(np.degrees(1.0))),
    "hs": ("kt", 1.0 / KT),
    "vs": ("fpm", 1.0 / FPM),
}
"""Each family's output unit and the factor from SI (rad, m/s)."""

BANDS_COLUMNS: tuple[str, ...] = (
    "t_s", "world", "ownship", "family", "unit", "lo", "hi", "region", "current_region",
    "resolution_low", "resolution_up", "preferred", "recovery_time_s",
)  # fmt: skip
"""Columns of ``daa_bands.parquet``: ``lo``, ``hi``, the resolutions in ``unit``;
``preferred`` "up" (right, faster, climb) or "low"; the resolutions NaN when the current
value needs none (+-inf: none on that side); ``recovery_time_s`` NaN unless recovery
bands were computed (-inf: no recovery found)."""


class BandsLog:
    """The bands of every DAA ownship of a run over time."""

    def __init__(self, alerting: AlertingParams, params: BandsParams = DO_365B_BANDS) -> None:
        self.alerting, self.params = alerting, params
        self.trackers: dict[tuple[int, int], BandsTracker] = {}
        self.rows: list[tuple[Any, ...]] = []

    def update(
        self,
        t: float,
        w: IntArray,
        i: IntArray,
        s: FloatArray,
        v: FloatArray,
        v_own: FloatArray,
        act: BoolArray,
        own_active: BoolArray,
        last_alert: IntArray,
    ) -> None:
        """Bands at time ``t`` of every active ownship from its pairs (``w``, ``i``: the
        pairs' world and ownship slots; ``s``, ``v``: intruder-minus-ownship position and
        velocity; ``v_own``: the ownship's velocity in the same frame; ``act``: both
        active; ``last_alert``: each pair's alert at the previous instant)."""
        for ww, ii in zip(*np.nonzero(own_active), strict=True):  # per ownship: one search
            pair = (w == ww) & (i == ii)
            if not pair.any():
                continue
            sel = pair & act
            vo = v_own[np.argmax(pair)]
            key = (int(ww), int(ii))
            tracker = self.trackers.setdefault(key, BandsTracker(self.alerting, self.params))
            out = tracker.step(t, vo, s[sel], vo[None, :] + v[sel], last_alert[sel])
            for fam, b in out.items():
                unit, k = FAMILY_UNITS[fam]
                rt = b.raw.recovery_time_s
                for lo, hi, order in b.colors:
                    self.rows.append((
                        t, key[0], key[1], fam, unit, lo * k, hi * k,
                        REGIONS[order] if order >= 0 else "UNKNOWN",
                        REGIONS[b.current] if b.current >= 0 else "UNKNOWN",
                        b.low * k, b.up * k, "up" if b.up_preferred else "low", rt,
                    ))  # fmt: skip

    def table(self) -> dict[str, list[Any]]:
        """The rows so far, one list per :data:`BANDS_COLUMNS` entry."""
        cols: dict[str, list[Any]] = {c: [] for c in BANDS_COLUMNS}
        for row in self.rows:
            for c, x in zip(BANDS_COLUMNS, row, strict=True):
                cols[c].append(x)
        return cols
