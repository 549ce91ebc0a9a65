"""The pilot observation space (paper section III-B, DESIGN section 6).

A pilot observes a sector of a sphere centred on its aircraft: radius the distance
horizon ``d_h``, horizontal and vertical half-angles about its velocity. Frames and
signs (DESIGN 1: x east, y north, z up; heading clockwise from north):

* Own velocity frame: ``f`` = unit velocity (forward), ``s`` = horizontal unit vector
  to the right of the track, ``u = s x f`` (up, perpendicular to ``f``).
* ``phi_H = atan2(r.s, r.f)`` in (-pi, pi]: bearing of the intruder off the nose,
  **positive to the right**. ``phi_V = atan2(r.u, |(r.f, r.s)|)`` in [-pi/2, pi/2]:
  elevation, **positive above**. (For level flight these are the plain bearing
  relative to the heading and the elevation above the horizon.)
* ``beta_H = wrap(psi_v - psi_ideal)``, ``beta_V = theta_v - theta_ideal``: the
  velocity's heading / flight-path angle minus those of the ideal vector
  ``plan.final_target() - pos``. **Positive = velocity right of / above the ideal
  line** (the destination is to the left / below), so a positive beta_H asks for a
  left turn. beta_V lies in [-pi, pi].
* ``range_rate = d|r|/dt = r.v / |r|``, ``r = p_j - p_i``, ``v = v_j - v_i``.

Intruder status 1 (DESIGN 6) when, for some other active aircraft j (manned or UAS),
either (inside the sector: ``|r| < d_h``, ``|phi_H| <= half_h``, ``|phi_V| <= half_v``;
and closing: ``r.v < 0``; and a LoS cylinder conflict within ``[0, window_s]`` under
straight-line motion) or a LoS with j exists now (this bypasses sector and closing).
The attended intruder is the detected one with the earliest predicted LoS entry
(0 when in LoS now), ties broken by smaller range, then smaller index.

Traffic (``traffic`` 1) when any other active aircraft is within the distance horizon in
any direction (the sphere, not only the sector: an intruder just avoided is still known
when it has left the field of view), conflicting or not, or in LoS now. With the
commanded heading and pitch relative to the ideal line (``beta_h_cmd``, ``beta_v_cmd``)
it drives the navigation rule of :mod:`hasim.pilots.levelk` (nobody within the horizon:
fly the plan). Neither is a network input.

Encounter types of the attended intruder: ``dpsi = wrap(psi_j - psi_i)`` of the
horizontal velocities: ``|dpsi| >= enc_head_on_rad`` C#1 head-on (-1);
``|dpsi| <= enc_same_dir_rad`` C#4 same direction / overtaking (+1); otherwise
crossing, ``dpsi > 0`` (the intruder flies from our left to our right) C#2 from the
left (-0.5), ``dpsi < 0`` C#3 from the right (+0.5). Vertical: above when ``dz > 0``
(``dz == 0``: when ``v_z >= 0``); converging when the vertical gap closes faster than
``enc_v_rate_mps``: C#5 above converging (-1), C#6 above not converging (-0.5),
C#7 below converging (+0.5), C#8 below not converging (+1). See ``docs/pilots.md``.

Numerics: the detection and the choice of the attended intruder use only +, -, *, /,
sqrt, comparisons (and a cosine of the fixed half-angles), element-wise; the angles
and codes are then computed on the (W, N) attended pairs by one shared routine. The
all-pairs (dense) path and the pruned path therefore return identical arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.geometry.angles import wrap_pi
from hasim.geometry.cylinder import LOS_H_M, LOS_V_M, T_BIG, conflict_within
from hasim.geometry.pruning import AUTO_ALL_PAIRS_MAX_N, candidate_pairs
from hasim.pilots.actions import STRAIGHT
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray
from hasim.units import FPM, deg_to_rad, nm_to_m

__all__ = ["OBSERVATION_FIELDS", "Observation", "ObservationParams", "observe"]


@dataclass(frozen=True, slots=True)
class ObservationParams:
    """Parameters of the observation space (DESIGN 6; defaults justified in docs/pilots.md).

    Attributes:
        horizon_m: distance horizon d_h, sphere radius, m (paper: 5, 7.5 or 10 nm).
        half_angle_h_rad: horizontal half-angle of the sector about the velocity, rad.
        half_angle_v_rad: vertical half-angle (elevation), rad, in [0, pi/2].
        window_s: LoS prediction window, s (paper: 20 s).
        los_h_m: LoS cylinder radius, m (5 nm).
        los_v_m: LoS cylinder half-height, m (1000 ft).
        beta_deadband_rad: |beta| <= this counts as 0 in the sign encoding, rad.
        enc_head_on_rad: |relative heading| >= this is head-on (C#1), rad.
        enc_same_dir_rad: |relative heading| <= this is same direction (C#4), rad.
        enc_v_rate_mps: vertical closure rate above which the pair converges, m/s.
    """

    horizon_m: float = nm_to_m(10.0)
    half_angle_h_rad: float = deg_to_rad(110.0)
    half_angle_v_rad: float = deg_to_rad(30.0)
    window_s: float = 20.0
    los_h_m: float = LOS_H_M
    los_v_m: float = LOS_V_M
    beta_deadband_rad: float = deg_to_rad(1.0)
    enc_head_on_rad: float = deg_to_rad(135.0)
    enc_same_dir_rad: float = deg_to_rad(45.0)
    enc_v_rate_mps: float = 100.0 * FPM

    def __post_init__(self) -> None:
        ok = (
            self.horizon_m > 0
            and 0 <= self.half_angle_h_rad <= math.pi
            and 0 <= self.half_angle_v_rad <= math.pi / 2
            and self.window_s >= 0
            and self.los_h_m > 0
            and self.los_v_m > 0
            and self.beta_deadband_rad >= 0
            and 0 <= self.enc_same_dir_rad <= self.enc_head_on_rad <= math.pi
            and self.enc_v_rate_mps >= 0
        )
        if not ok:
            raise ValueError(f"invalid observation parameters: {self}")


@dataclass(frozen=True, slots=True)
class Observation:
    """Observations of every aircraft of every world; each field is (W, N).

    Rows of inactive observers, and intruder fields when no intruder is detected, hold
    neutral values (index -1, zeros, ``t_los = T_BIG``). Angles in rad, SI units.

    Attributes:
        intruder: index of the attended intruder in the same world, -1 if none.
        status: 1 when an intruder is detected, else 0.
        n_detected: number of detected intruders.
        phi_h: bearing of the attended intruder, (-pi, pi], positive right.
        phi_v: elevation of the attended intruder, [-pi/2, pi/2], positive above.
        beta_h: velocity heading minus ideal heading, (-pi, pi], positive right.
        beta_v: velocity flight-path angle minus ideal one, [-pi, pi], positive above.
        sgn_beta_h: sign of beta_h with the deadband applied (-1, 0, 1).
        sgn_beta_v: sign of beta_v with the deadband applied.
        dev_angle: 3D angle between velocity and the ideal vector, [0, pi].
        enc_h: horizontal encounter code (-1, -0.5, 0.5, 1; 0 if none).
        enc_v: vertical encounter code (-1, -0.5, 0.5, 1; 0 if none).
        range_m: distance to the attended intruder, m.
        range_rate: d|r|/dt of the attended intruder, m/s (negative = closing).
        t_los: predicted LoS entry time of the attended intruder, s (0 = in LoS now).
        prev_action: previous action code (hasim.pilots.actions).
        traffic: 1 when another active aircraft is within the horizon (or in LoS now).
        beta_h_cmd: commanded heading minus ideal heading, (-pi, pi], positive right.
        beta_v_cmd: commanded pitch minus ideal flight-path angle, positive above.
        pitch_cmd: commanded pitch, rad.
        observer: active aircraft (the rows that carry an observation).
    """

    intruder: IntArray
    status: Int8Array
    n_detected: IntArray
    phi_h: FloatArray
    phi_v: FloatArray
    beta_h: FloatArray
    beta_v: FloatArray
    sgn_beta_h: Int8Array
    sgn_beta_v: Int8Array
    dev_angle: FloatArray
    enc_h: FloatArray
    enc_v: FloatArray
    range_m: FloatArray
    range_rate: FloatArray
    t_los: FloatArray
    prev_action: Int8Array
    traffic: Int8Array
    beta_h_cmd: FloatArray
    beta_v_cmd: FloatArray
    pitch_cmd: FloatArray
    observer: BoolArray


OBSERVATION_FIELDS: tuple[str, ...] = tuple(
    f for f in Observation.__dataclass_fields__ if f != "observer"
)
"""The per-pilot fields of an :class:`Observation` (all but ``observer``)."""


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Element-wise a.b of component-first (3, ...) arrays, in a fixed order."""
    out: FloatArray = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return out


def _soa(x: FloatArray) -> FloatArray:
    """(W, N, 3) -> contiguous component-first (3, W*N) copy (fast element-wise maths)."""
    return np.ascontiguousarray(np.moveaxis(x, -1, 0).reshape(3, -1))


def _aos(x: FloatArray) -> FloatArray:
    """(3, M) component-first -> (M, 3) view for the geometry functions."""
    return np.moveaxis(x, 0, -1)


def _heading_pitch(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Heading (clockwise from north) and elevation (rad) of (3, M) vectors."""
    return np.arctan2(x[0], x[1]), np.arctan2(x[2], np.hypot(x[0], x[1]))


def _frames(psi: FloatArray, th: FloatArray) -> FloatArray:
    """Own velocity frame, (3 vectors f/s/u, 3 components, M)."""
    sp, cp, st, ct = np.sin(psi), np.cos(psi), np.sin(th), np.cos(th)
    fr = np.empty((3, 3, psi.size))
    fr[0, 0], fr[0, 1], fr[0, 2] = sp * ct, cp * ct, st  # f: forward, along the velocity
    fr[1, 0], fr[1, 1], fr[1, 2] = cp, -sp, 0.0  # s: right, horizontal
    fr[2, 0], fr[2, 1], fr[2, 2] = -sp * st, -cp * st, ct  # u = s x f: up
    return fr


def _in_fov(r: FloatArray, fr: FloatArray, p: ObservationParams) -> BoolArray:
    """r inside the sector's angular limits: |phi_H| <= half_h and |phi_V| <= half_v."""
    xf, xs, xu = _dot(r, fr[0]), _dot(r, fr[1]), _dot(r, fr[2])
    rho = np.sqrt(xf * xf + xs * xs)
    out: BoolArray = (xf >= math.cos(p.half_angle_h_rad) * rho) & (
        rho >= math.cos(p.half_angle_v_rad) * np.sqrt(rho * rho + xu * xu)
    )
    return out


def _los_now(r: FloatArray, p: ObservationParams) -> BoolArray:
    out: BoolArray = (r[0] * r[0] + r[1] * r[1] < p.los_h_m * p.los_h_m) & (
        np.abs(r[2]) < p.los_v_m
    )
    return out


def _traffic_terms(r: FloatArray, p: ObservationParams) -> BoolArray:
    """Pairs with r = p_b - p_a: each within the other's horizon, or in LoS now."""
    out: BoolArray = (_dot(r, r) < p.horizon_m * p.horizon_m) | _los_now(r, p)
    return out


def _pair_terms(
    P: FloatArray, V: FloatArray, F: FloatArray, a: IntArray, b: IntArray, p: ObservationParams
) -> tuple[BoolArray, BoolArray, FloatArray, FloatArray, BoolArray]:
    """Pairs a < b (flat indices): (a detects b, b detects a, LoS entry time s, range^2,
    traffic to each other)."""
    r = P[:, b] - P[:, a]
    v = V[:, b] - V[:, a]
    rng2 = _dot(r, r)
    conflict, t_in, _ = conflict_within(_aos(r), _aos(v), p.los_h_m, p.los_v_m, p.window_s)
    los_now = _los_now(r, p)
    pred = (rng2 < p.horizon_m * p.horizon_m) & (_dot(r, v) < 0.0) & conflict
    d_ab = (pred & _in_fov(r, F[:, :, a], p)) | los_now
    d_ba = (pred & _in_fov(-r, F[:, :, b], p)) | los_now
    return d_ab, d_ba, np.where(los_now, 0.0, t_in), rng2, _traffic_terms(r, p)


@lru_cache(maxsize=64)
def _dense_tables(n: int) -> tuple[IntArray, IntArray, IntArray, IntArray, BoolArray]:
    """Pairs i < j (triu order) and, per own i, its n-1 others, their pair, own-is-lower."""
    iu, ju = np.triu_indices(n, 1)
    i = np.arange(n)[:, None]
    k = np.arange(n - 1)[None, :]
    others = k + (k >= i)
    lo, hi = np.minimum(i, others), np.maximum(i, others)
    pidx = lo * n - lo * (lo + 1) // 2 + (hi - lo - 1)
    return iu, ju, others, pidx, others > i


Selection = tuple[IntArray, IntArray, FloatArray, BoolArray]
"""(attended index (W, N), number detected (W, N), LoS entry time of the attended (W, N),
traffic within the horizon (W, N))."""


def _select_dense(
    P: FloatArray, V: FloatArray, F: FloatArray, act: BoolArray, p: ObservationParams
) -> Selection:
    """All pairs; per pilot the earliest (t_los, range, index) by reductions over (W, N, N-1)."""
    w_n, n = act.shape
    if n < 2:
        none = np.zeros((w_n, n), bool)
        return (
            np.full((w_n, n), -1, np.int64),
            np.zeros((w_n, n), np.int64),
            np.zeros((w_n, n)),
            none,
        )
    iu, ju, others, pidx, lower = _dense_tables(n)
    base = (np.arange(w_n) * n)[:, None]
    a, b = (base + iu).ravel(), (base + ju).ravel()
    d_ab, d_ba, tk, rng2, near = _pair_terms(P, V, F, a, b, p)
    ok = act.ravel()[a] & act.ravel()[b]
    m = iu.size
    det = np.where(
        lower, (d_ab & ok).reshape(w_n, m)[:, pidx], (d_ba & ok).reshape(w_n, m)[:, pidx]
    )
    traffic: BoolArray = np.asarray((near & ok).reshape(w_n, m)[:, pidx].any(axis=2))
    tk = np.where(det, tk.reshape(w_n, m)[:, pidx], np.inf)
    t_min = tk.min(axis=2, keepdims=True)
    cand = det & (tk == t_min)
    rk = np.where(cand, rng2.reshape(w_n, m)[:, pidx], np.inf)
    cand &= rk == rk.min(axis=2, keepdims=True)
    att = others[np.arange(n)[None, :], np.argmax(cand, axis=2)]
    has = det.any(axis=2)
    return np.where(has, att, -1), det.sum(axis=2), np.where(has, t_min[..., 0], 0.0), traffic


def _select_pruned(
    state: AircraftState, P: FloatArray, V: FloatArray, F: FloatArray, p: ObservationParams
) -> Selection:
    """Sweep-and-prune candidates (LoS cylinder over the window), lexsort, scatter."""
    w_n, n = state.active.shape
    w0, i0, j0 = candidate_pairs(
        state.pos, state.vel, state.active, p.los_h_m, p.los_v_m, p.window_s
    )
    a, b = w0 * n + i0, w0 * n + j0
    d_ab, d_ba, tk, rng2, _ = _pair_terms(P, V, F, a, b, p)
    own = np.concatenate([a[d_ab], b[d_ba]])
    intr = np.concatenate([j0[d_ab], i0[d_ba]])
    tk = np.concatenate([tk[d_ab], tk[d_ba]])
    rng2 = np.concatenate([rng2[d_ab], rng2[d_ba]])
    order = np.lexsort((intr, rng2, tk, own))
    own_s = own[order]
    first = np.ones(own_s.size, dtype=bool)
    first[1:] = own_s[1:] != own_s[:-1]
    att = np.full(w_n * n, -1, dtype=np.int64)
    att[own_s[first]] = intr[order[first]]
    t_los = np.zeros(w_n * n)
    t_los[own_s[first]] = tk[order[first]]
    count = np.bincount(own, minlength=w_n * n).astype(np.int64)
    # Traffic: the pairs now within the horizon (or the LoS cylinder) of each other.
    reach_h, reach_v = max(p.horizon_m, p.los_h_m), max(p.horizon_m, p.los_v_m)
    w1, i1, j1 = candidate_pairs(state.pos, state.vel, state.active, reach_h, reach_v, 0.0)
    a1, b1 = w1 * n + i1, w1 * n + j1
    near = _traffic_terms(P[:, b1] - P[:, a1], p)
    traffic = np.zeros(w_n * n, bool)
    traffic[a1[near]] = True
    traffic[b1[near]] = True
    return (
        att.reshape(w_n, n),
        count.reshape(w_n, n),
        t_los.reshape(w_n, n),
        traffic.reshape(w_n, n),
    )


def observe(
    state: AircraftState,
    plan: FlightPlan,
    params: ObservationParams | None = None,
    prev_action: Int8Array | None = None,
    *,
    method: Literal["auto", "dense", "pruned"] = "auto",
) -> Observation:
    """Observations of all aircraft of all worlds at once (paper III-B, DESIGN 6).

    Args:
        state: world-batched state; inactive aircraft neither observe nor are observed.
        plan: flight plans; ``plan.final_target()`` defines the ideal trajectory.
        params: observation parameters (defaults: 10 nm, 110/30 deg, 20 s window).
        prev_action: (W, N) previous action codes; default all "straight".
        method: ``"dense"`` tests all pairs of a world, ``"pruned"`` only the
            sweep-and-prune candidates that can meet the LoS cylinder within the
            window (:func:`hasim.geometry.pruning.candidate_pairs`, a proven superset
            of the detectable pairs), ``"auto"`` dense for N <= 64. Identical results.

    Returns:
        The :class:`Observation`, every field (W, N). Signs (heading clockwise from
        north): phi_H > 0 intruder to the right, phi_V > 0 above the flight path,
        beta_H > 0 velocity right of the destination, beta_V > 0 above it,
        range_rate < 0 closing. Details in the module docstring.
    """
    p = ObservationParams() if params is None else params
    act = state.active
    w_n, n = act.shape
    prev = np.full((w_n, n), STRAIGHT, np.int8) if prev_action is None else prev_action
    P, V = _soa(state.pos), _soa(state.vel)
    psi, theta = _heading_pitch(V)
    F = _frames(psi, theta)
    if method == "auto":
        method = "dense" if n <= AUTO_ALL_PAIRS_MAX_N else "pruned"
    if method == "dense":
        att, n_det, t_los, traffic = _select_dense(P, V, F, act, p)
    elif method == "pruned":
        att, n_det, t_los, traffic = _select_pruned(state, P, V, F, p)
    else:
        raise ValueError(f"unknown method {method!r}")

    # Angles, range, codes of the attended pair (one shared routine for both paths).
    has = (att >= 0).ravel()
    me = np.arange(w_n * n)
    jj = np.where(has, (me // n) * n + att.ravel(), me)
    r = P[:, jj] - P
    v = V[:, jj] - V
    xf, xs, xu = _dot(r, F[0]), _dot(r, F[1]), _dot(r, F[2])
    rng = np.sqrt(_dot(r, r))
    rdot = _dot(r, v) / np.where(rng > 0, rng, 1.0)
    dpsi = wrap_pi(psi[jj] - psi)
    enc_h = np.where(np.abs(dpsi) >= p.enc_head_on_rad, -1.0, np.where(dpsi > 0, -0.5, 0.5))
    enc_h = np.where(np.abs(dpsi) <= p.enc_same_dir_rad, 1.0, enc_h)
    above = (r[2] > 0) | ((r[2] == 0) & (v[2] >= 0))
    conv = -np.sign(r[2]) * v[2] > p.enc_v_rate_mps
    enc_v = np.where(above, np.where(conv, -1.0, -0.5), np.where(conv, 0.5, 1.0))

    # Angles to the ideal trajectory (towards the destination).
    on = act.ravel()
    d = _soa(plan.final_target()) - P
    psi_d, th_d = _heading_pitch(d)
    cr = np.stack([V[1] * d[2] - V[2] * d[1], V[2] * d[0] - V[0] * d[2], V[0] * d[1] - V[1] * d[0]])
    beta_h = np.where(on, wrap_pi(psi - psi_d), 0.0)
    beta_v = np.where(on, theta - th_d, 0.0)
    psi_c, th_c = state.psi_cmd.ravel(), state.theta_cmd.ravel()

    def sgn(x: FloatArray) -> Int8Array:
        return (np.sign(x) * (np.abs(x) > p.beta_deadband_rad)).astype(np.int8).reshape(w_n, n)

    def z(x: FloatArray, fill: float = 0.0) -> FloatArray:
        return np.where(has, x, fill).reshape(w_n, n)

    return Observation(
        intruder=att,
        status=has.astype(np.int8).reshape(w_n, n),
        n_detected=n_det,
        phi_h=z(np.arctan2(xs, xf)),
        phi_v=z(np.arctan2(xu, np.sqrt(xf * xf + xs * xs))),
        beta_h=beta_h.reshape(w_n, n),
        beta_v=beta_v.reshape(w_n, n),
        sgn_beta_h=sgn(beta_h),
        sgn_beta_v=sgn(beta_v),
        dev_angle=np.where(on, np.arctan2(np.sqrt(_dot(cr, cr)), _dot(V, d)), 0.0).reshape(w_n, n),
        enc_h=z(enc_h),
        enc_v=z(enc_v),
        range_m=z(rng),
        range_rate=z(rdot),
        t_los=z(t_los.ravel(), T_BIG),
        prev_action=np.where(act, prev, STRAIGHT).astype(np.int8),
        traffic=(traffic & act).astype(np.int8),
        beta_h_cmd=np.where(on, wrap_pi(psi_c - psi_d), 0.0).reshape(w_n, n),
        beta_v_cmd=np.where(on, th_c - th_d, 0.0).reshape(w_n, n),
        pitch_cmd=np.where(on, th_c, 0.0).reshape(w_n, n),
        observer=act.copy(),
    )
