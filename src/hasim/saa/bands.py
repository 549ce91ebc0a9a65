"""DAA guidance bands: DAIDALUS-style kinematic direction, speed and vertical-speed bands.

For one ownship and its intruders, a *band family* (:data:`Family`: horizontal
direction ``"hdir"``, horizontal speed ``"hs"``, vertical speed ``"vs"``) is the set of
values the ownship could change to by a kinematic manoeuvre; each value is coloured by
the most severe alert region (NEAR, MID, FAR) whose well-clear volume it would enter
within that region's time, NONE where it enters none, RECOVERY where the ownship,
already unable to stay clear, would regain well clear soonest. This is DO-365B's
guidance as NASA's DAIDALUS v2 computes it (``DaidalusRealBands``,
``DaidalusIntegerBands``, ``DaidalusDirBands``/``HsBands``/``VsBands``; read as
reference, not copied):

1. **Trajectories** (:func:`trajectories`): step ``k`` to either side is the manoeuvre
   that reaches ``own value +- k step``: a turn at the configured rate for
   ``k step / rate`` s (direction), a constant acceleration (speed), a constant vertical
   acceleration (vertical speed), each followed by straight flight.
2. **Free steps** (:func:`none_intervals`, :class:`Window`): for an alert volume with
   window ``[B, T]``, step ``k`` is free of an intruder when the straight continuation
   from the manoeuvre's end at ``t_k = k step / rate`` does not violate the volume
   within ``[max(B, t_k), t_k + T]`` (the alerting time counted from the end of the
   manoeuvre) and, with a recovery cylinder, does not enter it within ``[t_k, t_k + B]``;
   a recovery cylinder as the volume itself (``backed``) is tested on the
   continuation's line extended back to now, within ``[B, t_k + T]``. The search of a
   side stops at the first step whose end state already violates the volume (or the
   recovery cylinder). Runs of at least two consecutive free steps, both sides joined
   at step 0, become the NONE intervals ``own + step [lb, ub]``. These windows were
   settled against DAIDALUS v2.0.4's output for H1 (docs/daa.md, "Guidance bands"),
   where the sources read differ from the release that printed it.
3. **Regions** (:mod:`hasim.saa.bands_regions`): which intruders count for a region
   (in conflict within the alerting time: window up to the look-ahead; *peripheral*,
   only kinematically in conflict: window up to the alerting time), the intersection of
   their NONE sets, recovery bands once a region saturates, the colours; over time
   (:mod:`hasim.saa.bands_filter`) DAIDALUS's M of N and persistence.

Units: SI inside (m, m/s, rad); direction values are compass angles in [0, 2 pi).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from hasim.geometry.wellclear import WellClearVolume, wcv, wcv_interval
from hasim.types import BoolArray, FloatArray
from hasim.units import FPM, FT, G0, KT, NM

__all__ = [
    "DO_365B_BANDS",
    "BandsParams",
    "Family",
    "FamilySpec",
    "Window",
    "family_spec",
    "none_intervals",
    "trajectories",
]

Family = Literal["hdir", "hs", "vs"]
TWO_PI = 2.0 * np.pi
ALMOST = 1e-9
"""Values (rad, m/s) closer than this count as equal when joining intervals."""


@dataclass(frozen=True, slots=True)
class BandsParams:
    """DAIDALUS's bands parameters (SI; the names of its configuration, without units).

    Defaults: ``DO_365B_no_SUM.conf``: 1 deg / 5 kt / 100 fpm steps; a 3 deg/s turn,
    2 m/s^2, 0.25 g; 10-700 kt, +-6000 fpm; 180 deg either side; recovery volume
    0.66 nmi x 450 ft shrunk by ``ca_factor`` towards the 500 ft x 100 ft NMAC cylinder;
    3 s recovery stability; bands persistence on; resolutions kept within 15 deg, 100 kt,
    250 fpm of a new one.
    """

    step_hdir_rad: float = np.radians(1.0)
    step_hs_mps: float = 5.0 * KT
    step_vs_mps: float = 100.0 * FPM
    turn_rate_rps: float = np.radians(3.0)
    horizontal_accel_mps2: float = 2.0
    vertical_accel_mps2: float = 0.25 * G0
    left_hdir_rad: float = np.pi
    right_hdir_rad: float = np.pi
    min_hs_mps: float = 10.0 * KT
    max_hs_mps: float = 700.0 * KT
    min_vs_mps: float = -6000.0 * FPM
    max_vs_mps: float = 6000.0 * FPM
    min_horizontal_recovery_m: float = 0.66 * NM
    min_vertical_recovery_m: float = 450.0 * FT
    recovery: bool = True
    ca_bands: bool = True
    ca_factor: float = 0.1
    horizontal_nmac_m: float = 500.0 * FT
    vertical_nmac_m: float = 100.0 * FT
    recovery_stability_time_s: float = 3.0
    bands_persistence: bool = True
    persistence_preferred_hdir_rad: float = np.radians(15.0)
    persistence_preferred_hs_mps: float = 100.0 * KT
    persistence_preferred_vs_mps: float = 250.0 * FPM
    corrective_region: Literal["FAR", "MID", "NEAR"] = "MID"

    def __post_init__(self) -> None:
        steps = (self.step_hdir_rad, self.step_hs_mps, self.step_vs_mps)
        rates = (self.turn_rate_rps, self.horizontal_accel_mps2, self.vertical_accel_mps2)
        if min(steps) <= 0 or min(rates) <= 0:
            raise ValueError(f"bands: steps, turn rate and accelerations must be > 0: {self}")
        if not (0 < self.left_hdir_rad <= np.pi and 0 < self.right_hdir_rad <= np.pi):
            raise ValueError(f"bands: left/right direction limits must be in (0, 180] deg: {self}")
        if not (0 <= self.min_hs_mps < self.max_hs_mps and self.min_vs_mps < self.max_vs_mps):
            raise ValueError(f"bands: need 0 <= min_hs < max_hs and min_vs < max_vs: {self}")
        if not (0 < self.ca_factor < 1):
            raise ValueError(f"bands: ca_factor must be in (0, 1): {self}")


DO_365B_BANDS = BandsParams()
"""The bands parameters of DAIDALUS v2.0.4's ``DO_365B_no_SUM.conf``."""


@dataclass(frozen=True, slots=True)
class FamilySpec:
    """One band family for one ownship state: its value, grid and limits (SI).

    Attributes:
        family: which one.
        own: the ownship's current value (rad, m/s).
        step: value step; ``tstep``: manoeuvre time per step, s.
        down, up: number of steps to the low / high side.
        lo, hi: the value range (direction: 0, 2 pi, circular).
        circular: values modulo 2 pi.
    """

    family: Family
    own: float
    step: float
    tstep: float
    down: int
    up: int
    lo: float
    hi: float
    circular: bool


def _steps(span: float, step: float, half_circle: bool) -> int:
    n = int(np.ceil(span / step - ALMOST))
    if half_circle and n * step > np.pi + ALMOST:
        n -= 1
    return n


def family_spec(family: Family, v_own: FloatArray, p: BandsParams) -> FamilySpec:
    """The grid of ``family`` about the ownship velocity ``v_own`` (3,) m/s (east, north, up)."""
    gs = float(np.hypot(v_own[0], v_own[1]))
    if family == "hdir":
        own = float(np.arctan2(v_own[0], v_own[1]) % TWO_PI)
        s = p.step_hdir_rad
        return FamilySpec(
            family, own, s, s / p.turn_rate_rps,
            _steps(p.left_hdir_rad, s, True), _steps(p.right_hdir_rad, s, True),
            0.0, TWO_PI, True,
        )  # fmt: skip
    if family == "hs":
        own, s, rate = gs, p.step_hs_mps, p.horizontal_accel_mps2
        lo, hi = p.min_hs_mps, p.max_hs_mps
    else:
        own, s, rate = float(v_own[2]), p.step_vs_mps, p.vertical_accel_mps2
        lo, hi = p.min_vs_mps, p.max_vs_mps
    down, up = _steps(max(own - lo, 0.0), s, False), _steps(max(hi - own, 0.0), s, False)
    return FamilySpec(family, own, s, s / rate, down, up, lo, hi, False)


def trajectories(
    spec: FamilySpec, v_own: FloatArray, t: FloatArray, sign: int, p: BandsParams
) -> tuple[FloatArray, FloatArray]:
    """Ownship displacement and velocity at times ``t`` (K,) into the manoeuvre of
    ``spec`` towards ``sign`` (+1 right / faster / up, -1 the other way): (K, 3) each."""
    t = np.asarray(t, np.float64)
    v = np.asarray(v_own, np.float64)
    pos = np.empty((t.size, 3))
    vel = np.empty((t.size, 3))
    if spec.family == "hdir":
        gs = float(np.hypot(v[0], v[1]))
        w = sign * p.turn_rate_rps
        psi = spec.own + w * t
        pos[:, 0] = gs / w * (np.cos(spec.own) - np.cos(psi))
        pos[:, 1] = gs / w * (np.sin(psi) - np.sin(spec.own))
        pos[:, 2] = v[2] * t
        vel[:, 0], vel[:, 1], vel[:, 2] = gs * np.sin(psi), gs * np.cos(psi), v[2]
    elif spec.family == "hs":
        gs = float(np.hypot(v[0], v[1]))
        a = sign * p.horizontal_accel_mps2
        u = v[:2] / gs if gs > 0 else np.array([np.sin(spec.own), np.cos(spec.own)])
        d = gs * t + 0.5 * a * t * t
        pos[:, :2] = d[:, None] * u
        pos[:, 2] = v[2] * t
        vel[:, :2] = (gs + a * t)[:, None] * u
        vel[:, 2] = v[2]
    else:
        a = sign * p.vertical_accel_mps2
        pos[:, :2] = t[:, None] * v[:2]
        pos[:, 2] = v[2] * t + 0.5 * a * t * t
        vel[:, :2] = v[:2]
        vel[:, 2] = v[2] + a * t
    return pos, vel


def _conflict(
    rel: FloatArray,
    relv: FloatArray,
    tk: FloatArray,
    vol: WellClearVolume,
    b: float,
    t: float,
    backed: bool,
) -> BoolArray:
    """Violations of ``vol`` by the straight lines through the relative states ``rel``,
    ``relv`` (K, 3) at the manoeuvre ends ``tk`` (K,) (module doc, 2): within
    ``[max(b, tk), tk + t]`` from the manoeuvre's end, or (``backed``) within
    ``[b, tk + t]`` along the line extended back to now."""
    end = tk + t
    if backed:
        t_in, t_out = wcv_interval(rel - tk[:, None] * relv, relv, vol, float(end.max()))
        return (t_in < t_out) & (np.maximum(t_in, b) < np.minimum(t_out, end))
    t_in, t_out = wcv_interval(rel, relv, vol, max(t, 0.0))
    out: BoolArray = (t_in < t_out) & (np.maximum(t_in + tk, b) < t_out + tk)
    return out


@dataclass(frozen=True, slots=True)
class Window:
    """What a step must stay clear of (module doc, 2).

    Attributes:
        det: the volume; ``b``, ``t``: its window, s.
        rec: a recovery cylinder to avoid within ``[0, b]`` too, or None.
        backed: ``det`` is a recovery cylinder, tested on the line extended back to now.
    """

    det: WellClearVolume
    rec: WellClearVolume | None
    b: float
    t: float
    backed: bool = False


def _free_steps(
    spec: FamilySpec,
    v_own: FloatArray,
    s_int: FloatArray,
    v_int: FloatArray,
    win: Window,
    sign: int,
    p: BandsParams,
) -> BoolArray:
    """Free steps 0..max of one side (module doc, 2); False from the search cut on."""
    det, rec, b, t = win.det, win.rec, win.b, win.t
    n = spec.up if sign > 0 else spec.down
    tk: FloatArray = np.arange(n + 1, dtype=np.float64) * spec.tstep
    pos, vel = trajectories(spec, v_own, tk, sign, p)
    rel = s_int[None, :] + tk[:, None] * v_int[None, :] - pos  # intruder - own at t_k
    relv = v_int[None, :] - vel
    los = wcv(rel, relv, det) & (tk >= b)
    free = ~_conflict(rel, relv, tk, det, b, t, win.backed)
    if rec is not None:
        los |= wcv(rel, relv, rec)
        free &= ~_conflict(rel, relv, tk, rec, 0.0, b, False)
    if los.any():
        free[int(np.argmax(los)) :] = False
    return free


def _runs(free: BoolArray) -> list[tuple[int, int]]:
    """Maximal runs [d, e] of True (DAIDALUS drops a one-step run at the end)."""
    out: list[tuple[int, int]] = []
    n = free.size - 1
    d = -1
    for k in range(free.size):
        if free[k] and d < 0:
            d = k
        elif not free[k] and d >= 0:
            out.append((d, k - 1))
            d = -1
    if d >= 0 and d != n:
        out.append((d, n))
    return out


def none_intervals(
    spec: FamilySpec,
    v_own: FloatArray,
    s_int: FloatArray,
    v_int: FloatArray,
    win: Window,
    p: BandsParams,
) -> list[tuple[float, float]]:
    """The NONE intervals (value units; direction modulo 2 pi, split at 0) of one intruder
    at relative position ``s_int`` (intruder - own, m) flying ``v_int`` (m/s), clear of
    ``win``."""
    left = [(-e, -d) for d, e in _runs(_free_steps(spec, v_own, s_int, v_int, win, -1, p))]
    left = left[::-1]
    right = _runs(_free_steps(spec, v_own, s_int, v_int, win, +1, p))
    if left and right and right[0][0] - left[-1][1] <= 1:
        left[-1] = (left[-1][0], right[0][1])
        right = right[1:]
    out: list[tuple[float, float]] = []
    for lb, ub in left + right:
        if lb == ub:
            continue
        out.extend(_to_values(spec, spec.own + lb * spec.step, spec.own + ub * spec.step))
    return _union(out)


def _to_values(spec: FamilySpec, lo: float, hi: float) -> list[tuple[float, float]]:
    if not spec.circular:
        lo, hi = max(lo, spec.lo), min(hi, spec.hi)
        return [(lo, hi)] if hi - lo > ALMOST else []
    if hi - lo >= TWO_PI - ALMOST:
        return [(0.0, TWO_PI)]
    a, b = lo % TWO_PI, hi % TWO_PI
    if abs(b) < ALMOST:
        b = TWO_PI
    if a < b:
        return [(a, b)]
    return [(a, TWO_PI), (0.0, b)] if b > ALMOST else [(a, TWO_PI)]


def _union(iv: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for lo, hi in sorted(iv):
        if out and lo <= out[-1][1] + ALMOST:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def intersect(
    a: list[tuple[float, float]], b: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Intersection of two sorted interval lists (intervals shorter than ALMOST dropped)."""
    out: list[tuple[float, float]] = []
    i = j = 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if hi - lo > ALMOST:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out
