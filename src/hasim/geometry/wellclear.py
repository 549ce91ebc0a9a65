"""DO-365 DAA well clear: modified tau, miss distances and the WCV_TAUMOD volume.

RTCA DO-365 defines a UAS's well clear against another aircraft by three thresholds
(:class:`WellClearVolume`; Phase I en route: DTHR 0.66 nmi, ZTHR 450 ft, TTHR 35 s,
TCOA 0 s). With ``s`` the relative position and ``v`` the relative velocity (intruder
minus ownship, or the reverse: every quantity here is symmetric), horizontal ``s_h``,
``v_h`` and vertical ``s_z``, ``v_z``:

* modified tau ``tau_mod = (DTHR^2 - |s_h|^2) / (s_h . v_h)`` while closing
  (``s_h . v_h < 0``), else undefined (-1 here);
* horizontal violation: ``|s_h| <= DTHR``, or the horizontal miss distance of the
  straight-line motion is at most DTHR and ``0 <= tau_mod <= TTHR``;
* vertical violation: ``|s_z| <= ZTHR``, or the time to co-altitude
  ``t_coa = -s_z / v_z`` lies in [0, TCOA];
* loss of well clear (WCV): both at once.

TTHR = 0 and TCOA = 0 give the plain cylinder DTHR x ZTHR (the paper's LoS cylinder
with DTHR 5 nm, ZTHR 1000 ft). :func:`wcv_interval` gives the interval of violation
under straight-line motion within a look-ahead, the quantity DAIDALUS reports as the
time to a volume (tests/test_wellclear.py checks it against DAIDALUS v2.0.4's output
for H1 to its printed precision, and against sampled violations).

All functions are vectorised over leading axes; SI units (m, m/s, s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.types import BoolArray, FloatArray
from hasim.units import FT, NM

__all__ = [
    "DO365_PHASE_I",
    "WellClearVolume",
    "horizontal_exit_time",
    "horizontal_miss_distance",
    "tau_mod",
    "wcv",
    "wcv_horizontal",
    "wcv_interval",
    "wcv_vertical",
]


@dataclass(frozen=True, slots=True)
class WellClearVolume:
    """The WCV_TAUMOD thresholds (SI).

    Attributes:
        dthr_m: horizontal distance threshold DTHR, m.
        zthr_m: vertical threshold ZTHR, m.
        tthr_s: modified-tau threshold TTHR, s (0: no time criterion).
        tcoa_s: time-to-co-altitude threshold TCOA, s (0: none).
    """

    dthr_m: float = 0.66 * NM
    zthr_m: float = 450.0 * FT
    tthr_s: float = 35.0
    tcoa_s: float = 0.0

    def __post_init__(self) -> None:
        if not (self.dthr_m > 0 and self.zthr_m > 0 and self.tthr_s >= 0 and self.tcoa_s >= 0):
            raise ValueError(f"well clear: need DTHR, ZTHR > 0 and TTHR, TCOA >= 0: {self}")


DO365_PHASE_I = WellClearVolume()
"""DO-365 Phase I (en route) DAA well clear: 0.66 nmi, 450 ft, 35 s, TCOA 0."""


_STILL_MPS = 1e-9
"""Relative speeds (horizontal, vertical) at most this are taken as 0, m/s: 1 mm in
11 days; it keeps the interval's arithmetic finite (DAIDALUS compares with a
tolerance too)."""


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = np.einsum("...k,...k->...", a, b)
    return out


def tau_mod(s_h: FloatArray, v_h: FloatArray, dthr_m: float) -> FloatArray:
    """Modified tau, s: ``(DTHR^2 - |s_h|^2) / (s_h . v_h)`` while closing, else -1.

    Negative inside the DTHR circle (DAIDALUS prints it blank there, as when diverging).
    """
    sdotv = _dot(s_h, v_h)
    closing = sdotv < 0.0
    with np.errstate(over="ignore"):  # a closing rate of ~1e-300 m^2/s: tau is inf
        tm = (dthr_m * dthr_m - _dot(s_h, s_h)) / np.where(closing, sdotv, -1.0)
    out: FloatArray = np.where(closing, tm, -1.0)
    return out


def _tcpa(s_h: FloatArray, v_h: FloatArray) -> FloatArray:
    vv = _dot(v_h, v_h)
    out: FloatArray = np.where(vv > 0.0, -_dot(s_h, v_h) / np.where(vv > 0.0, vv, 1.0), 0.0)
    return out


def horizontal_miss_distance(s_h: FloatArray, v_h: FloatArray, lookahead_s: float) -> FloatArray:
    """Smallest horizontal distance within [0, lookahead], m (at the CPA clamped to it)."""
    t = np.clip(_tcpa(s_h, v_h), 0.0, lookahead_s)
    m = s_h + v_h * t[..., None]
    out: FloatArray = np.sqrt(_dot(m, m))
    return out


def wcv_horizontal(s_h: FloatArray, v_h: FloatArray, vol: WellClearVolume) -> BoolArray:
    """Horizontal well-clear violation now (module doc)."""
    d2 = vol.dthr_m * vol.dthr_m
    t = _tcpa(s_h, v_h)
    m = s_h + v_h * t[..., None]
    tm = tau_mod(s_h, v_h, vol.dthr_m)
    inside = _dot(s_h, s_h) <= d2
    out: BoolArray = inside | ((_dot(m, m) <= d2) & (tm >= 0.0) & (tm <= vol.tthr_s))
    return out


def wcv_vertical(s_z: FloatArray, v_z: FloatArray, vol: WellClearVolume) -> BoolArray:
    """Vertical well-clear violation now: within ZTHR, or co-altitude within TCOA."""
    toward = s_z * v_z < 0.0
    with np.errstate(over="ignore"):  # a closing rate of ~1e-300 m/s: t_coa is inf
        tcoa = np.where(toward, -s_z / np.where(toward, v_z, 1.0), -1.0)
    out: BoolArray = (np.abs(s_z) <= vol.zthr_m) | ((tcoa >= 0.0) & (tcoa <= vol.tcoa_s))
    return out


def wcv(s: FloatArray, v: FloatArray, vol: WellClearVolume) -> BoolArray:
    """Loss of DAA well clear now: horizontal and vertical violation, (...)."""
    out: BoolArray = wcv_horizontal(s[..., :2], v[..., :2], vol) & wcv_vertical(
        s[..., 2], v[..., 2], vol
    )
    return out


def horizontal_exit_time(s_h: FloatArray, v_h: FloatArray, d_m: float) -> FloatArray:
    """When the straight-line motion leaves the circle of radius ``d_m``, s (inf if never
    inside it: NaN-free; -inf when it passes outside)."""
    vv = _dot(v_h, v_h)
    sv = _dot(s_h, v_h)
    cross = s_h[..., 0] * v_h[..., 1] - s_h[..., 1] * v_h[..., 0]
    delta = d_m * d_m * vv - cross * cross
    moving = vv > _STILL_MPS * _STILL_MPS
    root = (-sv + np.sqrt(np.maximum(delta, 0.0))) / np.where(moving, vv, 1.0)
    inside_still = _dot(s_h, s_h) <= d_m * d_m
    out: FloatArray = np.where(
        moving, np.where(delta >= 0.0, root, -np.inf), np.where(inside_still, np.inf, -np.inf)
    )
    return out


def _horizontal_interval(
    s_h: FloatArray, v_h: FloatArray, vol: WellClearVolume
) -> tuple[FloatArray, FloatArray]:
    """[t_in, t_out] (unbounded above) of horizontal violation, t_in > t_out if none.

    Outside DTHR: violation starts when ``tau_mod(t) = TTHR`` on the way in, the smaller
    root of ``|v|^2 t^2 + (2 s.v + TTHR |v|^2) t + (|s|^2 + TTHR s.v - DTHR^2) = 0``
    (``tau_mod(t) <= TTHR`` multiplied out with ``s(t).v < 0``), provided the miss
    distance is at most DTHR; it ends when the motion leaves the DTHR circle.
    """
    d2 = vol.dthr_m * vol.dthr_m
    ss, sv, vv = _dot(s_h, s_h), _dot(s_h, v_h), _dot(v_h, v_h)
    cross = s_h[..., 0] * v_h[..., 1] - s_h[..., 1] * v_h[..., 0]
    exit_t = horizontal_exit_time(s_h, v_h, vol.dthr_m)
    b = 2.0 * sv + vol.tthr_s * vv
    c = ss + vol.tthr_s * sv - d2
    disc = b * b - 4.0 * vv * c
    moving = vv > _STILL_MPS * _STILL_MPS
    ok = (sv < 0.0) & (disc >= 0.0) & (d2 * vv - cross * cross >= 0.0) & moving
    root = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * np.where(moving, vv, 1.0))
    inside = ss <= d2
    t_in = np.where(inside, 0.0, np.where(ok, np.maximum(root, 0.0), np.inf))
    t_out = np.where(inside | ok, exit_t, -np.inf)
    return t_in, t_out


def _vertical_interval(
    s_z: FloatArray, v_z: FloatArray, vol: WellClearVolume
) -> tuple[FloatArray, FloatArray]:
    """[t_in, t_out] (unbounded) of vertical violation, t_in > t_out if none."""
    level = np.abs(v_z) <= _STILL_MPS
    safe = np.where(level, 1.0, v_z)
    tca = -s_z / safe  # time of co-altitude
    half = vol.zthr_m / np.abs(safe)
    t_in = np.where(level, np.where(np.abs(s_z) <= vol.zthr_m, -np.inf, np.inf),
                    tca - np.maximum(half, vol.tcoa_s))  # fmt: skip
    t_out = np.where(level, np.where(np.abs(s_z) <= vol.zthr_m, np.inf, -np.inf), tca + half)
    return t_in, t_out


def wcv_interval(
    s: FloatArray, v: FloatArray, vol: WellClearVolume, lookahead_s: float
) -> tuple[FloatArray, FloatArray]:
    """Interval [t_in, t_out] of loss of well clear within [0, lookahead], s.

    Straight-line motion of the relative state ``s``, ``v`` (..., 3); the horizontal
    and vertical violation intervals intersected and clipped to the look-ahead. Where
    there is none, ``t_in = lookahead`` and ``t_out = 0`` (DAIDALUS's convention): test
    ``t_in < t_out`` (:func:`hasim.saa.alerting` does).
    """
    hi, ho = _horizontal_interval(s[..., :2], v[..., :2], vol)
    vi, vo = _vertical_interval(s[..., 2], v[..., 2], vol)
    t_in = np.maximum(np.maximum(hi, vi), 0.0)
    t_out = np.minimum(np.minimum(ho, vo), lookahead_s)
    none = ~(t_in < t_out)
    out_in: FloatArray = np.where(none, lookahead_s, t_in)
    out_out: FloatArray = np.where(none, 0.0, t_out)
    return out_in, out_out
