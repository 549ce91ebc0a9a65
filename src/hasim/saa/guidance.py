"""UAS waypoint guidance when no conflict is being resolved (paper II-A, DESIGN 3 and 5).

The UAS flies its pre-programmed plan from waypoint to waypoint; the guidance gives the
velocity command of paper eq 1 whenever SAA is not resolving.

RQ-4 numbers (defaults of the scenario configs; DESIGN 3):

* cruise speed 340 kt (174.9 m/s): the paper, after Dalamagkidis et al. (2009);
* climb and descent limits 3000 ft/min (15.24 m/s) each: *our choice*, not sourced.
  We found no published RQ-4 rate of climb (the cited reference gives the cruise
  speed only; a flight-data analysis of NASA's RQ-4A, Aerospace 5(1):6, 2018, is
  where to refine it). At 340 kt it is a flight-path angle of 5.0 deg, a typical
  en-route jet climb gradient, modest for a high-aspect-ratio aircraft with about
  0.2 thrust-to-weight at take-off weight.
"""

from __future__ import annotations

import numpy as np

from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import fpm_to_mps, kt_to_mps

__all__ = [
    "UAS_CRUISE_SPEED_MPS",
    "UAS_MAX_CLIMB_MPS",
    "UAS_MAX_DESCENT_MPS",
    "advance_waypoints",
    "waypoint_velocity",
]

UAS_CRUISE_SPEED_MPS: float = kt_to_mps(340.0)
"""RQ-4 cruise speed, m/s (340 kt; paper II-A, Dalamagkidis 2009)."""
UAS_MAX_CLIMB_MPS: float = fpm_to_mps(3000.0)
"""Climb-rate limit, m/s (3000 ft/min; our choice, see module doc)."""
UAS_MAX_DESCENT_MPS: float = fpm_to_mps(3000.0)
"""Descent-rate limit, m/s (3000 ft/min; our choice, see module doc)."""


def waypoint_velocity(
    pos: FloatArray,
    target: FloatArray,
    speed: FloatArray,
    max_climb_mps: FloatArray | float,
    max_descent_mps: FloatArray | float,
) -> FloatArray:
    """Velocity of magnitude ``speed`` towards ``target``, vertical rate limited.

    The vertical component of ``speed * unit(target - pos)`` is clipped to
    ``[-max_descent_mps, max_climb_mps]`` and the horizontal component is rescaled to
    ``sqrt(speed^2 - v_z^2)`` so that the speed is kept. A target straight above or
    below (no horizontal offset) is approached heading north at the limited rate;
    a target at the current position gives level flight north.

    Args:
        pos: (W, N, 3) positions, m.
        target: (W, N, 3) current waypoints, m.
        speed: (W, N) speeds, m/s.
        max_climb_mps: climb limit (>= 0), m/s, scalar or (W, N).
        max_descent_mps: descent limit (>= 0), m/s, scalar or (W, N).

    Returns:
        (W, N, 3) velocity, m/s.

    >>> v = waypoint_velocity(np.zeros((1, 1, 3)), np.array([[[1000.0, 0, 1000]]]),
    ...                       np.array([[100.0]]), 10.0, 10.0)
    >>> np.round(v, 4).tolist()
    [[[99.4987, 0.0, 10.0]]]
    """
    d = np.asarray(target, dtype=np.float64) - np.asarray(pos, dtype=np.float64)
    spd = np.asarray(speed, dtype=np.float64)
    dn = np.sqrt(np.einsum("...k,...k->...", d, d))
    dh = np.hypot(d[..., 0], d[..., 1])
    vz = spd * d[..., 2] / np.where(dn > 0.0, dn, 1.0)
    vz = np.clip(vz, -np.asarray(max_descent_mps), np.asarray(max_climb_mps))
    vh = np.sqrt(np.maximum(spd * spd - vz * vz, 0.0))
    has_h = dh > 0.0
    ex = np.where(has_h, d[..., 0] / np.where(has_h, dh, 1.0), 0.0)
    ey = np.where(has_h, d[..., 1] / np.where(has_h, dh, 1.0), 1.0)
    return np.stack([vh * ex, vh * ey, vz], axis=-1)


def advance_waypoints(
    pos: FloatArray,
    prev_pos: FloatArray,
    wp_index: IntArray,
    waypoints: FloatArray,
    n_waypoints: IntArray,
    capture_radius_m: float,
) -> tuple[IntArray, BoolArray]:
    """Sequence waypoints: capture, or passing the waypoint's perpendicular plane.

    The active waypoint ``k = wp_index`` is reached when ``|pos - wp_k| <=
    capture_radius_m``, or when ``pos`` has passed the plane through ``wp_k``
    perpendicular to the leg: the leg is ``wp_k - wp_(k-1)`` for ``k >= 1`` and
    ``wp_0 - prev_pos`` for the first waypoint (the approach direction at the start of
    the step). Passing means ``(pos - wp_k) . leg >= 0``, so a UAS that flies past a
    waypoint between two samples (the step prev_pos -> pos crosses the plane) never
    has to turn back and circle it. At most one waypoint is sequenced per call.

    Args:
        pos: (W, N, 3) positions now, m.
        prev_pos: (W, N, 3) positions at the previous step, m.
        wp_index: (W, N) active waypoint index (``n_waypoints`` means finished).
        waypoints: (W, N, K, 3) waypoints, m.
        n_waypoints: (W, N) number of valid waypoints (>= 1).
        capture_radius_m: capture radius, m.

    Returns:
        ``(wp_index_new, reached_final)``: the new index (W, N) and a (W, N) mask of
        aircraft that have reached their last waypoint (index == n_waypoints),
        whether now or earlier.
    """
    idx = np.asarray(wp_index, dtype=np.int64)
    nwp = np.asarray(n_waypoints, dtype=np.int64)
    wps = np.asarray(waypoints, dtype=np.float64)
    done = idx >= nwp
    k = np.clip(np.minimum(idx, nwp - 1), 0, wps.shape[2] - 1)
    km1 = np.maximum(k - 1, 0)
    w_ix, n_ix = np.arange(k.shape[0])[:, None], np.arange(k.shape[1])[None, :]
    wp = wps[w_ix, n_ix, k]  # gathers (the values of take_along_axis, cheaper)
    wp_prev = wps[w_ix, n_ix, km1]
    p = np.asarray(pos, dtype=np.float64)
    leg = np.where((k >= 1)[..., None], wp - wp_prev, wp - np.asarray(prev_pos, dtype=np.float64))
    rel = p - wp
    captured = np.einsum("...k,...k->...", rel, rel) <= capture_radius_m * capture_radius_m
    passed = np.einsum("...k,...k->...", rel, leg) >= 0.0
    advance = ~done & (captured | passed)
    new = np.where(advance, idx + 1, idx).astype(np.int64)
    return new, np.asarray(new >= nwp)
