"""DAA bands over time: M of N and persistence of the colours, resolutions, a tracker.

DAIDALUS v2 filters each family's colours (``BandsHysteresis``, ``BandsMofN``, ``MofN``;
read as reference, not copied):

* **M of N**: every stretch of values keeps the queue of its region orders at the last
  ``n`` instants; it shows the most severe order seen at least ``m`` times (an order
  counts for every order below it). The queue restarts, holding the current colours
  ``m`` times, at the first instant and after a gap longer than the hysteresis time.
* **Persistence**: when the ownship's current value lay in a conflict band and its region
  became less severe less than the persistence time after it was entered, the previous
  band is kept.
* **Resolutions**: when the current value lies in a band at least as severe as the
  corrective region, the nearest value outside the contiguous such bands on each side;
  the preferred side is the nearer one.

:class:`BandsTracker` runs the three families of one ownship over time.
"""

from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass

import numpy as np

from hasim.saa.alerting import AlertingParams
from hasim.saa.bands import TWO_PI, BandsParams, Family
from hasim.saa.bands_regions import ORDER, Coloring, RawBands, order_at, paint, raw_bands
from hasim.saa.bands_resolution import ResolutionHysteresis, piece_at
from hasim.types import FloatArray, IntArray

__all__ = ["Bands", "BandsFilter", "BandsTracker", "mofn_colors"]

FAMILIES: tuple[Family, ...] = ("hdir", "hs", "vs")


def _mofn(orders: list[int], m: int) -> int:
    top = max(orders)
    for i in range(top, -1, -1):
        if sum(o >= i for o in orders) >= m:
            return i
    return -1


def mofn_colors(history: list[Coloring | None], m: int) -> Coloring:
    """The M of N colours of a history of colourings (None: an empty slot, order -1)."""
    cols = [c for c in history if c is not None]
    cuts = sorted({x for c in cols for a, b, _ in c for x in (a, b)})
    out: Coloring = []
    for a, b in itertools.pairwise(cuts):
        mid = 0.5 * (a + b)
        orders = [-1 if c is None else order_at(c, mid) for c in history]
        o = _mofn(orders, m)
        if out and out[-1][2] == o:
            out[-1] = (out[-1][0], b, o)
        else:
            out.append((a, b, o))
    return out


def _is_conflict(order: int) -> bool:
    return ORDER["FAR"] <= order <= ORDER["NEAR"]


def _resolution_pieces(col: Coloring, recovery: bool) -> Coloring:
    res = ORDER["RECOVERY"] if recovery else ORDER["NONE"]
    out: Coloring = []
    for a, b, o in col:
        c = res if o in (ORDER["NONE"], ORDER["RECOVERY"]) else o
        if out and out[-1][2] == c:
            out[-1] = (out[-1][0], b, c)
        else:
            out.append((a, b, c))
    return out


class BandsFilter:
    """M of N and persistence of one family's colours (module doc)."""

    def __init__(self, alerting: AlertingParams, params: BandsParams, family: Family) -> None:
        self.m, self.n = alerting.m, alerting.n
        self.hyst, self.pers = alerting.hysteresis_time_s, alerting.persistence_time_s
        self.persist_on = params.bands_persistence
        self.circular = family == "hdir"
        delta = {
            "hdir": params.persistence_preferred_hdir_rad,
            "hs": params.persistence_preferred_hs_mps,
            "vs": params.persistence_preferred_vs_mps,
        }[family]
        self.resolution = ResolutionHysteresis(self.hyst, self.pers, delta)
        self.history: deque[Coloring | None] = deque()
        self.last_time = float("nan")
        self._reset_persistence()

    def _reset_persistence(self) -> None:
        self.region, self.low, self.up = -1, float("nan"), float("nan")
        self.time_of = float("nan")

    def update(self, col: Coloring, t_s: float, val: float, recovery: bool) -> Coloring:
        """The filtered colours at time ``t_s`` of raw colours ``col``; ``val``: the
        ownship's current value; ``recovery``: recovery bands were computed (the
        resolution pieces, NONE or RECOVERY, are then shown as RECOVERY, else as NONE)."""
        if np.isnan(self.last_time) or t_s <= self.last_time or t_s - self.last_time > self.hyst:
            self.history.clear()
            self._reset_persistence()
            self.resolution.reset()
        self.last_time = t_s
        if self.hyst > 0 and 0 < self.m <= self.n:
            if not self.history:
                self.history.extend([col] * self.m + [None] * (self.n - self.m))
            self.history.popleft()
            self.history.append(col)
            col = mofn_colors(list(self.history), self.m)
        if self.hyst > 0 and self.pers > 0 and self.persist_on:
            if np.isfinite(self.low) and np.isfinite(self.up):
                cur = col[piece_at(col, val, self.circular)][2]
                if cur >= 0 and _is_conflict(self.region):
                    if (
                        not np.isnan(self.time_of)
                        and cur < self.region
                        and t_s >= self.time_of
                        and t_s - self.time_of < self.pers
                    ):
                        col = paint(col, self._band(), self.region, True)
                    elif _is_conflict(cur) and cur > self.region:
                        self.time_of = t_s
            else:
                self.time_of = t_s
        col = _resolution_pieces(col, recovery)
        if not np.isnan(self.time_of):
            self._remember(col, val)
        return col

    def _band(self) -> list[tuple[float, float]]:
        if self.low <= self.up:
            return [(self.low, self.up)]
        return [(self.low, TWO_PI), (0.0, self.up)]

    def _remember(self, col: Coloring, val: float) -> None:
        i = piece_at(col, val, self.circular)
        a, b, o = col[i]
        if not _is_conflict(o):
            self._reset_persistence()
            return
        self.region, self.low, self.up = o, a, b
        if self.circular and len(col) > 1:
            if i == 0 and col[-1][2] == o:
                self.low = col[-1][0]
            if i == len(col) - 1 and col[0][2] == o:
                self.up = col[0][1]


@dataclass(frozen=True, slots=True)
class Bands:
    """One family at one instant: the shown colours, the current region, resolutions.

    Attributes:
        colors: the filtered colours (:data:`~hasim.saa.bands_regions.Coloring`).
        current: the region order at the ownship's current value.
        low, up: the resolutions (:mod:`hasim.saa.bands_resolution`; NaN: none needed).
        up_preferred: the preferred side is up (right / faster / climb).
        raw: the unfiltered computation (recovery information, intruder sets).
    """

    colors: Coloring
    current: int
    low: float
    up: float
    up_preferred: bool
    raw: RawBands


class BandsTracker:
    """The three band families of one ownship over time."""

    def __init__(
        self, alerting: AlertingParams, params: BandsParams, families: tuple[Family, ...] = FAMILIES
    ) -> None:
        self.alerting, self.params, self.families = alerting, params, families
        self.filters = {f: BandsFilter(alerting, params, f) for f in families}

    def step(
        self,
        t_s: float,
        v_own: FloatArray,
        s_int: FloatArray,
        v_int: FloatArray,
        last_alert: IntArray | None = None,
    ) -> dict[Family, Bands]:
        """Bands at time ``t_s`` (arguments of :func:`~hasim.saa.bands_regions.raw_bands`)."""
        out: dict[Family, Bands] = {}
        corrective = ORDER[self.params.corrective_region]
        for f in self.families:
            raw = raw_bands(f, v_own, s_int, v_int, self.alerting, self.params, last_alert)
            circ = raw.spec.circular
            filt = self.filters[f]
            col = filt.update(raw.coloring, t_s, raw.spec.own, raw.recovery)
            low, up, pref = filt.resolution.update(
                col, raw.spec.own, t_s, raw.nfactor, circ, corrective
            )
            out[f] = Bands(col, col[piece_at(col, raw.spec.own, circ)][2], low, up, pref, raw)
        return out
