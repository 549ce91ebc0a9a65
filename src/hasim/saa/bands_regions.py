"""Band regions of one ownship instant: conflict and peripheral intruders, recovery, colours.

Step 3 of :mod:`hasim.saa.bands` (DAIDALUS v2 ``DaidalusRealBands.compute`` and
``DaidalusCore.conflict_aircraft``, read as reference, not copied). For each conflict
region (NEAR, MID, FAR, most severe first) with an alert level ``k`` in the alerter:

* an intruder is *in conflict* for the region when it violates level ``k``'s volume now
  or within its alerting time (the early alerting time when ``k`` was the pair's alert
  at the previous instant) on straight lines; its bands use the whole look-ahead;
* otherwise it is *peripheral* when some manoeuvre of the family loses the volume within
  the alerting time; its bands use the window up to the alerting time;
* the region's NONE set is the intersection of its intruders' NONE intervals.

The regions are computed in order until one saturates (no NONE value). When a region
at least as severe as the corrective region (MID) saturates, *recovery bands* replace the
corrective region's set: the values that stay out of a recovery cylinder (0.66 nmi x
450 ft, shrunk by ``ca_factor`` steps towards the NMAC cylinder while none exists) and
regain the volumes soonest: the earliest time B, found by bisection to 0.5 s, from which
the volumes are clear up to their window, plus the 3 s stability time. The colours:
NONE, then each computed region painted outside its NONE set (more severe first wins),
then RECOVERY over the recovery set.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from hasim.geometry.wellclear import WellClearVolume, wcv_interval
from hasim.saa.alerting import AlertingParams, AlertLevel
from hasim.saa.bands import (
    BandsParams,
    Family,
    FamilySpec,
    Window,
    family_spec,
    intersect,
    none_intervals,
)
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "ORDER",
    "REGIONS",
    "Coloring",
    "RawBands",
    "in_conflict",
    "order_at",
    "paint",
    "raw_bands",
    "severe_regions",
]

REGIONS: tuple[str, ...] = ("NONE", "FAR", "MID", "NEAR", "RECOVERY")
"""Region names by order (DAIDALUS ``orderOfRegion``: NONE 0 ... RECOVERY 4)."""
ORDER: dict[str, int] = {r: i for i, r in enumerate(REGIONS)}
CONFLICT_REGIONS: tuple[str, ...] = ("NEAR", "MID", "FAR")

Coloring = list[tuple[float, float, int]]
"""Consecutive (lo, hi, region order) pieces covering a family's value range."""

Intervals = list[tuple[float, float]]


def order_at(col: Coloring, x: float) -> int:
    """The region order of the piece holding ``x`` (the first one on an edge; -1 outside)."""
    return next((o for a, b, o in col if a <= x <= b), -1)


def severe_regions(corrective: str) -> tuple[str, ...]:
    """The conflict regions at least as severe as ``corrective`` (most severe first)."""
    return CONFLICT_REGIONS[: CONFLICT_REGIONS.index(corrective) + 1]


def in_conflict(
    s_int: FloatArray,
    v_rel: FloatArray,
    level: AlertLevel,
    lookahead_s: float,
    t_alert_s: FloatArray | float,
) -> BoolArray:
    """Intruders (I,) that violate ``level``'s volume now or within ``t_alert_s`` on straight
    lines (relative positions ``s_int`` and velocities ``v_rel``, intruder - own)."""
    t_in, t_out = wcv_interval(s_int, v_rel, level.volume, lookahead_s)
    out: BoolArray = (t_in < t_out) & ((t_in <= 0.0) | (t_in < t_alert_s))
    return out


def paint(col: Coloring, iv: Intervals, order: int, over: bool) -> Coloring:
    """``col`` with the intervals ``iv`` set to ``order`` (``over``: whatever was there;
    else only where the colour is less severe); adjacent equal pieces merged."""
    cuts = sorted({x for a, b, _ in col for x in (a, b)} | {x for a, b in iv for x in (a, b)})
    lo, hi = col[0][0], col[-1][1]
    out: Coloring = []
    for a, b in itertools.pairwise(cuts):
        if b <= lo or a >= hi or b - a <= 0:
            continue
        m = 0.5 * (a + b)
        c = order_at(col, m)
        if any(x <= m <= y for x, y in iv):
            c = order if over else max(c, order)
        if out and out[-1][2] == c:
            out[-1] = (out[-1][0], b, c)
        else:
            out.append((a, b, c))
    return out


def _complement(iv: Intervals, lo: float, hi: float) -> Intervals:
    out: Intervals = []
    x = lo
    for a, b in iv:
        if a > x:
            out.append((x, a))
        x = max(x, b)
    if hi > x:
        out.append((x, hi))
    return out


@dataclass(slots=True)
class RawBands:
    """One family's bands at one instant, before M of N and persistence.

    Attributes:
        spec: the family's grid.
        coloring: the colours (:data:`Coloring`).
        recovery: recovery bands were computed (a region at least as severe as the
            corrective one saturated).
        recovery_time_s, recovery_h_m, recovery_v_m, nfactor: the recovery information
            (NaN, -1 when none was computed; time -inf when no recovery exists).
        conflict: per region, the indices of intruders in conflict; ``peripheral``: the
            others that count for it.
    """

    spec: FamilySpec
    coloring: Coloring
    recovery: bool = False
    recovery_time_s: float = float("nan")
    recovery_h_m: float = float("nan")
    recovery_v_m: float = float("nan")
    nfactor: int = -1
    conflict: dict[str, list[int]] = field(default_factory=dict)
    peripheral: dict[str, list[int]] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class _Ac:
    """An intruder counting for a region: index, volume, window end T (s)."""

    index: int
    volume: WellClearVolume
    t_s: float


class _Instant:
    """The state of one bands computation (ownship velocity, intruders, parameters)."""

    def __init__(
        self,
        spec: FamilySpec,
        v_own: FloatArray,
        s_int: FloatArray,
        v_int: FloatArray,
        params: BandsParams,
    ) -> None:
        self.spec, self.v_own, self.s, self.v, self.p = spec, v_own, s_int, v_int, params
        self.full: Intervals = [(spec.lo, spec.hi)]

    def none_one(
        self,
        i: int,
        det: WellClearVolume,
        rec: WellClearVolume | None,
        b: float,
        t: float,
        backed: bool = False,
    ) -> Intervals:
        win = Window(det, rec, b, t, backed)
        return none_intervals(self.spec, self.v_own, self.s[i], self.v[i], win, self.p)

    def none_set(
        self, acs: list[_Ac], det: WellClearVolume | None, rec: WellClearVolume | None, b: float
    ) -> Intervals:
        """DAIDALUS ``compute_none_bands``: intersection over ``acs`` (``det`` overrides
        each one's volume: a recovery cylinder; past its window only the recovery
        cylinder counts)."""
        out = list(self.full)
        for ac in acs:
            if b > ac.t_s:
                one = (
                    self.full
                    if rec is None
                    else self.none_one(ac.index, rec, None, 0.0, ac.t_s, backed=True)
                )
            elif det is not None:
                one = self.none_one(ac.index, det, rec, b, ac.t_s, backed=True)
            else:
                one = self.none_one(ac.index, ac.volume, rec, b, ac.t_s)
            out = intersect(out, one)
            if not out:
                break
        return out

    def any_red(self, i: int, det: WellClearVolume, t: float) -> bool:
        """Some manoeuvre of either side violates ``det`` within ``[0, t]``."""
        return self.none_one(i, det, None, 0.0, t) != self.full


def _cylinder(h: float, v: float) -> WellClearVolume:
    return WellClearVolume(h, v, 0.0, 0.0)


def _recovery(inst: _Instant, acs: list[_Ac], lookahead: float, out: RawBands) -> Intervals:
    """DAIDALUS ``compute_recovery_bands``; fills ``out``'s recovery information."""
    p = inst.p
    out.recovery_time_s = out.recovery_h_m = out.recovery_v_m = -np.inf
    out.nfactor = 0
    nmac = _cylinder(p.horizontal_nmac_m, p.vertical_nmac_m)
    none = inst.none_set(acs, nmac, None, 0.0)
    if not none:
        return none
    h, v = p.min_horizontal_recovery_m, p.min_vertical_recovery_m
    while h > p.horizontal_nmac_m or v > p.vertical_nmac_m:
        cyl = _cylinder(h, v)
        none = inst.none_set(acs, cyl, None, 0.0)
        if not none and not p.ca_bands:
            return none
        if none:
            red, green = 0.0, lookahead + 1.0
            pivot = green - 1.0
            while green - red > 0.5:
                if inst.none_set(acs, None, cyl, pivot):
                    green = pivot
                else:
                    red = pivot
                pivot = 0.5 * (red + green)
            rt = min(lookahead, green + p.recovery_stability_time_s) if green <= lookahead else red
            none = inst.none_set(acs, None, cyl, rt)
            if none:
                out.recovery_time_s, out.recovery_h_m, out.recovery_v_m = rt, h, v
                return none
            if not p.ca_bands:
                return none
        out.nfactor += 1
        h = max(p.horizontal_nmac_m, h * (1.0 - p.ca_factor))
        v = max(p.vertical_nmac_m, v * (1.0 - p.ca_factor))
    return none


def raw_bands(
    family: Family,
    v_own: FloatArray,
    s_int: FloatArray,
    v_int: FloatArray,
    alerting: AlertingParams,
    params: BandsParams,
    last_alert: IntArray | None = None,
) -> RawBands:
    """The bands of ``family`` for an ownship flying ``v_own`` (3,) m/s among intruders at
    relative positions ``s_int`` (I, 3) (intruder - own, m) flying ``v_int`` (I, 3) m/s
    (module doc)."""
    v_own = np.asarray(v_own, np.float64)
    s_int = np.asarray(s_int, np.float64).reshape(-1, 3)
    v_int = np.asarray(v_int, np.float64).reshape(-1, 3)
    spec = family_spec(family, v_own, params)
    inst = _Instant(spec, v_own, s_int, v_int, params)
    out = RawBands(spec, [(spec.lo, spec.hi, 0)])
    la = alerting.lookahead_s
    levels = alerting.alerter.levels
    regions = [r for r in CONFLICT_REGIONS if any(lv.region == r for lv in levels)]
    acs: dict[str, list[_Ac]] = {}
    for region in regions:
        k, lvl = next((k, lv) for k, lv in enumerate(levels, 1) if lv.region == region)
        held = np.zeros(len(s_int), bool) if last_alert is None else np.asarray(last_alert) == k
        t_alert = np.where(held, lvl.early_alerting_time_s, lvl.alerting_time_s).clip(max=la)
        conflict = in_conflict(s_int, v_int - v_own[None, :], lvl, la, t_alert)
        out.conflict[region] = [int(i) for i in np.flatnonzero(conflict)]
        out.peripheral[region] = [
            int(i)
            for i in np.flatnonzero(~conflict)
            if inst.any_red(int(i), lvl.volume, float(t_alert[i]))
        ]
        acs[region] = [_Ac(i, lvl.volume, la) for i in out.conflict[region]] + [
            _Ac(i, lvl.volume, float(t_alert[i])) for i in out.peripheral[region]
        ]
    corrective = params.corrective_region
    severe = severe_regions(corrective)
    none_sets: dict[str, Intervals] = {}
    painted: list[str] = []
    for region in regions:
        none_sets[region] = inst.none_set(acs[region], None, None, 0.0)
        painted.append(region)
        if not none_sets[region]:
            if params.recovery and region in severe:
                out.recovery = True
                none_sets[corrective] = _recovery(inst, acs.get(corrective, []), la, out)
            break
    col: Coloring = [(spec.lo, spec.hi, 0)]
    for region in painted:
        col = paint(col, _complement(none_sets[region], spec.lo, spec.hi), ORDER[region], False)
    if out.recovery:
        col = paint(col, none_sets.get(corrective, []), ORDER["RECOVERY"], True)
    out.coloring = col
    return out
