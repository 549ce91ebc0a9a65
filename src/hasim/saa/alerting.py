"""DO-365 DAA alerting: alert levels per (ownship, intruder) pair, DAIDALUS-style.

An :class:`Alerter` lists alert levels 1..K (DO-365B: 1 preventive, 2 corrective,
3 warning), each with a well-clear volume (:class:`~hasim.geometry.wellclear.
WellClearVolume`), an alerting time and an early alerting time. At each instant:

1. **Raw level**: the most severe level k whose volume is violated within its alerting
   time under straight-line motion over the look-ahead (``t_in < t_out`` of
   :func:`~hasim.geometry.wellclear.wcv_interval` and ``t_in`` before the alerting
   time), else 0. The early alerting time replaces the alerting time of the level the
   pair was alerted at the previous instant (the alert holds longer than it takes to
   raise it).
2. **M of N**: the alert is the m-th highest raw level of the last n instants, so a
   level must be seen m times in n to be raised and is dropped once seen fewer times.
   After a gap longer than ``hysteresis_time_s`` (or at the first instant) the window
   restarts holding the current raw level m times.
3. **Persistence**: a raised level is not lowered before ``persistence_time_s`` has
   passed since it was raised.

This is the alerting logic of RTCA DO-365B as NASA's DAIDALUS v2 implements it
(``DaidalusCore.raw_alert_level``, ``AlertingHysteresis``, ``MofN``; read as
reference, not copied); :data:`DO_365B_NO_SUM` is its ``DO_365B_no_SUM.conf``
configuration, and tests/test_alerting.py checks every second of the H1 encounter
against DAIDALUS's own output. Vectorised over pairs; SI units.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hasim.geometry.wellclear import WellClearVolume, wcv_interval
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import FT, NM

__all__ = [
    "DO_365B_NO_SUM",
    "DWC_NON_COOP",
    "DWC_PHASE_I",
    "DWC_PHASE_II",
    "AlertHysteresis",
    "AlertLevel",
    "Alerter",
    "AlertingParams",
    "alert_series",
    "level_interval_array",
    "level_intervals",
    "level_times",
    "raw_alert_levels",
    "raw_levels",
    "volume_row",
    "volume_rows",
]

Region = Literal["NONE", "FAR", "MID", "NEAR"]


@dataclass(frozen=True, slots=True)
class AlertLevel:
    """One alert level: its volume and alerting times (s), and its bands region."""

    volume: WellClearVolume
    alerting_time_s: float
    early_alerting_time_s: float
    region: Region = "NONE"

    def __post_init__(self) -> None:
        if not (0 < self.alerting_time_s <= self.early_alerting_time_s):
            raise ValueError(
                f"alert level: need 0 < alerting_time_s <= early_alerting_time_s: {self}"
            )


@dataclass(frozen=True, slots=True)
class Alerter:
    """Alert levels 1..K in order of severity."""

    name: str
    levels: tuple[AlertLevel, ...]

    def __post_init__(self) -> None:
        if not self.levels:
            raise ValueError("alerter: needs at least one alert level")


def _dwc(
    name: str, dthr_m: float, tthr_s: float, times: tuple[tuple[float, float], ...]
) -> Alerter:
    regions: tuple[Region, ...] = ("NONE", "MID", "NEAR")
    zthr = (700.0 * FT if tthr_s > 0 else 450.0 * FT, 450.0 * FT, 450.0 * FT)
    return Alerter(
        name,
        tuple(
            AlertLevel(WellClearVolume(dthr_m, z, tthr_s, 0.0), at, early, reg)
            for (at, early), z, reg in zip(times, zthr, regions, strict=True)
        ),
    )


DWC_PHASE_I = _dwc("DWC_Phase_I", 0.66 * NM, 35.0, ((55.0, 75.0), (55.0, 75.0), (25.0, 55.0)))
"""DO-365B Phase I (en route), cooperative intruders: DTHR 0.66 nmi, TTHR 35 s; ZTHR 700 ft
for the preventive level, 450 ft for corrective and warning."""
DWC_PHASE_II = _dwc("DWC_Phase_II", 1500.0 * FT, 0.0, ((45.0, 75.0), (45.0, 75.0), (45.0, 75.0)))
"""DO-365B Phase II (terminal area): 1500 ft, 450 ft, no time threshold."""
DWC_NON_COOP = _dwc("DWC_Non_Coop", 2200.0 * FT, 0.0, ((55.0, 110.0), (55.0, 110.0), (25.0, 90.0)))
"""DO-365B non-cooperative intruders: 2200 ft, 450 ft, no time threshold."""


@dataclass(frozen=True, slots=True)
class AlertingParams:
    """The alerting configuration (DAIDALUS's names).

    Attributes:
        alerter: the alert levels.
        lookahead_s: detection look-ahead, s.
        m, n: M of N (a level is raised when seen in m of the last n instants).
        hysteresis_time_s: a gap longer than this between instants restarts the logic, s.
        persistence_time_s: a raised level is kept at least this long, s.
    """

    alerter: Alerter = field(default_factory=lambda: DWC_PHASE_I)
    lookahead_s: float = 180.0
    m: int = 2
    n: int = 4
    hysteresis_time_s: float = 5.0
    persistence_time_s: float = 4.0

    def __post_init__(self) -> None:
        if not (1 <= self.m <= self.n and self.lookahead_s > 0):
            raise ValueError(f"alerting: need 1 <= m <= n and lookahead_s > 0: {self}")
        if not (self.hysteresis_time_s >= 0 and self.persistence_time_s >= 0):
            raise ValueError(f"alerting: hysteresis and persistence times must be >= 0: {self}")


DO_365B_NO_SUM = AlertingParams()
"""DAIDALUS v2.0.4's ``DO_365B_no_SUM.conf`` (Phase I alerter; look-ahead 180 s, 2 of 4,
hysteresis 5 s, persistence 4 s)."""


def level_intervals(
    s: FloatArray, v: FloatArray, params: AlertingParams, compiled: bool = False
) -> list[tuple[FloatArray, FloatArray]]:
    """Each alert level's interval of violation within the look-ahead, (t_in, t_out) of
    :func:`~hasim.geometry.wellclear.wcv_interval`, level 1 first: (P,) arrays each.

    ``compiled``: by :func:`hasim.geometry.wellclear_kernel.wcv_intervals` (numba; the
    same bits).
    """
    if compiled:
        out = level_interval_array(s, v, params)
        return [(out[k, 0], out[k, 1]) for k in range(out.shape[0])]
    return [wcv_interval(s, v, lvl.volume, params.lookahead_s) for lvl in params.alerter.levels]


def level_interval_array(s: FloatArray, v: FloatArray, params: AlertingParams) -> FloatArray:
    """:func:`level_intervals` by the kernel as one (L, 2, P) array of (t_in, t_out)
    (:func:`hasim.geometry.wellclear_kernel.wcv_intervals`; the layout
    :meth:`AlertHysteresis.step_compiled` takes)."""
    from hasim.kernels import as_contiguous, import_kernels

    s, v = as_contiguous(np.float64, s, v)
    out: FloatArray = import_kernels("hasim.geometry.wellclear_kernel").wcv_intervals(
        s, v, volume_rows(params.alerter), float(params.lookahead_s)
    )
    return out


def volume_row(vol: WellClearVolume) -> tuple[float, float, float, float]:
    """(DTHR, ZTHR, TTHR, TCOA) of a volume, the layout of the well-clear kernels."""
    return (vol.dthr_m, vol.zthr_m, vol.tthr_s, vol.tcoa_s)


@functools.lru_cache(maxsize=16)
def volume_rows(alerter: Alerter) -> FloatArray:
    """(L, 4) :func:`volume_row` of every level of ``alerter`` (read-only; computed once)."""
    out = np.array([volume_row(lvl.volume) for lvl in alerter.levels])
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=16)
def level_times(alerter: Alerter) -> FloatArray:
    """(L, 2) each level's (alerting, early alerting) time, s (read-only; computed once)."""
    out = np.array([(lv.alerting_time_s, lv.early_alerting_time_s) for lv in alerter.levels])
    out.flags.writeable = False
    return out


def raw_levels(
    intervals: list[tuple[FloatArray, FloatArray]],
    params: AlertingParams,
    last: IntArray | None = None,
) -> IntArray:
    """Raw alert level of each pair (module doc, 1) from its :func:`level_intervals`.

    ``last``: each pair's alert at the previous instant (its level uses the early
    alerting time); None: none.
    """
    out = np.zeros(intervals[0][0].shape, np.int64)
    prev = np.full(out.shape, -1, np.int64) if last is None else np.asarray(last)
    for k in range(len(params.alerter.levels), 0, -1):
        lvl = params.alerter.levels[k - 1]
        t_in, t_out = intervals[k - 1]
        t_alert = np.where(prev == k, lvl.early_alerting_time_s, lvl.alerting_time_s)
        hit = (t_in < t_out) & (t_in < t_alert) & (out == 0)
        out = np.where(hit, k, out)
    return out


def raw_alert_levels(
    s: FloatArray, v: FloatArray, params: AlertingParams, last: IntArray | None = None
) -> IntArray:
    """Raw alert level of each pair (module doc, 1): (P,) from (P, 3) relative states
    (:func:`raw_levels` of :func:`level_intervals`)."""
    return raw_levels(level_intervals(s, v, params), params, last)


class AlertHysteresis:
    """M of N, hysteresis and persistence of ``n_pairs`` pairs (module doc, 2-3)."""

    def __init__(self, n_pairs: int, params: AlertingParams) -> None:
        self.params = params
        self.queue = np.full((n_pairs, params.n), -1, np.int64)
        self.last_time = np.full(n_pairs, np.nan)
        self.init_time = np.full(n_pairs, np.nan)
        self.last_alert = np.full(n_pairs, -1, np.int64)

    def update(self, raw: IntArray, t_s: float) -> IntArray:
        """The alert of every pair at time ``t_s`` from its raw level (P,)."""
        p = self.params
        raw = np.asarray(raw, np.int64)
        restart = (
            np.isnan(self.last_time)
            | (t_s <= self.last_time)
            | (t_s - self.last_time > p.hysteresis_time_s)
        )
        if restart.any():
            fill = np.where(np.arange(p.n) < p.m, raw[restart, None], -1)
            self.queue[restart] = fill
            self.init_time[restart] = np.nan
            self.last_alert[restart] = -1
        self.queue = np.concatenate([self.queue[:, 1:], raw[:, None]], axis=1)
        mofn = np.sort(self.queue, axis=1)[:, p.n - p.m]  # the m-th highest
        hold = (
            ~np.isnan(self.init_time)
            & (self.last_alert > 0)
            & (mofn < self.last_alert)
            & (t_s >= self.init_time)
            & (t_s - self.init_time < p.persistence_time_s)
        )
        invalid = mofn < 0
        rise = ~invalid & ~hold & (mofn > 0) & (mofn > self.last_alert)
        self.init_time = np.where(rise, t_s, np.where(invalid, np.nan, self.init_time))
        alert = np.where(invalid, raw, np.where(hold, self.last_alert, np.maximum(mofn, 0)))
        self.last_alert = alert
        self.last_time = np.full_like(self.last_time, t_s)
        out: IntArray = alert.copy()
        return out

    def step_compiled(
        self, intervals: FloatArray, act: BoolArray, last: IntArray, t_s: float,
        w: IntArray, i: IntArray, per_ac: IntArray,
    ) -> tuple[IntArray, IntArray]:  # fmt: skip
        """One instant as one kernel (:func:`hasim.saa.alerting_kernel.alert_step`; the
        same bits): the raw levels (:func:`raw_levels` of ``intervals`` (L, 2, P), 0
        where not ``act``), :meth:`update` of them, and each ownship's most severe alert
        (``per_ac`` (W, N) of the pairs' worlds ``w`` and ownships ``i``, raised in place).

        Returns:
            (raw, alert): (P,) each pair's raw level and alert (0 where not ``act``).
        """
        from hasim.kernels import as_contiguous, import_kernels

        p = self.params
        (iv,), (a,), (lst, ww, ii) = (
            as_contiguous(np.float64, intervals),
            as_contiguous(bool, act),
            as_contiguous(np.int64, last, w, i),
        )
        raw, alert = import_kernels("hasim.saa.alerting_kernel").alert_step(
            iv, level_times(p.alerter), a, lst, self.queue, self.last_time, self.init_time,
            self.last_alert, float(t_s), p.m, float(p.hysteresis_time_s),
            float(p.persistence_time_s), ww, ii, per_ac,
        )  # fmt: skip
        return raw, alert


def alert_series(
    s: FloatArray, v: FloatArray, t_s: FloatArray, params: AlertingParams = DO_365B_NO_SUM
) -> IntArray:
    """Alert levels (T, P) of pairs along recorded relative states (T, P, 3) at times (T,)."""
    s, v = np.asarray(s, np.float64), np.asarray(v, np.float64)
    hyst = AlertHysteresis(s.shape[1], params)
    out = np.zeros(s.shape[:2], np.int64)
    last: IntArray | None = None
    for k, t in enumerate(np.asarray(t_s, np.float64)):
        raw = raw_alert_levels(s[k], v[k], params, last)
        out[k] = last = hyst.update(raw, float(t))
    return out
