"""Who a pilot sees, and whether it may fly back: the pair terms of the observation.

The element-wise geometry behind :func:`hasim.pilots.observation.observe` (its module
docstring gives the definitions): the own velocity frames, the sector and LoS tests,
the detection of every pair with the choice of the attended intruder, the traffic
within the horizon and the return probe, all-pairs (:func:`select_dense`) or over
sweep-and-prune candidates (:func:`select_pruned`), which give identical arrays.
Arrays are component-first ``(3, M)`` over the flattened (world, aircraft) index.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from hasim.dynamics.state import AircraftState, heading_pitch_to_velocity
from hasim.geometry.cylinder import conflict_within
from hasim.geometry.pruning import candidate_pairs
from hasim.geometry.track import TrackOffsets
from hasim.pilots.actions import PITCH_STEP_RAD, TURN_RAD
from hasim.pilots.observation_params import ObservationParams
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "ReturnPaths",
    "Selection",
    "aos",
    "dot",
    "frames",
    "heading_pitch",
    "on_track",
    "select_dense",
    "select_pruned",
    "soa",
]


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Element-wise a.b of component-first (3, ...) arrays, in a fixed order."""
    out: FloatArray = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return out


def soa(x: FloatArray) -> FloatArray:
    """(W, N, 3) -> contiguous component-first (3, W*N) copy (fast element-wise maths)."""
    return np.ascontiguousarray(np.moveaxis(x, -1, 0).reshape(3, -1))


def aos(x: FloatArray) -> FloatArray:
    """(3, M) component-first -> (M, 3) view for the geometry functions."""
    return np.moveaxis(x, 0, -1)


def heading_pitch(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Heading (clockwise from north) and elevation (rad) of (3, M) vectors."""
    return np.arctan2(x[0], x[1]), np.arctan2(x[2], np.hypot(x[0], x[1]))


def frames(psi: FloatArray, th: FloatArray) -> FloatArray:
    """Own velocity frame, (3 vectors f/s/u, 3 components, M)."""
    sp, cp, st, ct = np.sin(psi), np.cos(psi), np.sin(th), np.cos(th)
    fr = np.empty((3, 3, psi.size))
    fr[0, 0], fr[0, 1], fr[0, 2] = sp * ct, cp * ct, st  # f: forward, along the velocity
    fr[1, 0], fr[1, 1], fr[1, 2] = cp, -sp, 0.0  # s: right, horizontal
    fr[2, 0], fr[2, 1], fr[2, 2] = -sp * st, -cp * st, ct  # u = s x f: up
    return fr


def _in_fov(r: FloatArray, fr: FloatArray, p: ObservationParams) -> BoolArray:
    """r inside the sector's angular limits: |phi_H| <= half_h and |phi_V| <= half_v."""
    xf, xs, xu = dot(r, fr[0]), dot(r, fr[1]), dot(r, fr[2])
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
    out: BoolArray = (dot(r, r) < p.horizon_m * p.horizon_m) | _los_now(r, p)
    return out


class ReturnPaths(NamedTuple):
    """(3, M) component-first arrays of each aircraft's way back to its planned track.

    Attributes:
        foot: the foot on the planned track, m.
        vp: the velocity along the track (course and slope at the current speed), m/s.
        rejoin: where a 45 deg intercept and a 10 deg climb or descent both reach the
            track: the foot moved along the track by ``max(|cross|, |height| / tan 10)``.
        t1: (M,) time of the straight leg from the position to ``rejoin``, s.
        u: velocity of that leg, m/s.
    """

    foot: FloatArray
    vp: FloatArray
    rejoin: FloatArray
    t1: FloatArray
    u: FloatArray


def _return_terms(
    P: FloatArray,
    V: FloatArray,
    back: ReturnPaths,
    a: IntArray,
    b: IntArray,
    near: BoolArray,
    p: ObservationParams,
) -> tuple[BoolArray, BoolArray]:
    """Pairs a, b: does a's return probe meet b (and b's a)? False where not ``near``.

    Only the ``near`` pairs (within each other's horizon, both active) are probed.

    A probe flies straight lines for ``return_probe_s`` and fails on a conflict with
    the LoS cylinder enlarged by ``return_margin`` in any of: both aircraft on their
    current velocities; both back on their planned tracks (from their feet, at the
    tracks' velocities); the pilot on its way
    back (the straight leg to its rejoin point, then along its track) against the
    other on its current velocity. And while the two are horizontally inside the LoS
    radius, the heights each would sweep on its way back (from its altitude to its
    track's) must stay ``los_v_m`` apart: two returns must not cross each other."""

    def hit(rel: FloatArray, vel: FloatArray, horizon: FloatArray | float) -> BoolArray:
        c, _, _ = conflict_within(aos(rel), aos(vel), d, h, horizon)
        return c

    def way_back(me: IntArray, other: IntArray) -> BoolArray:
        t1 = back.t1[me]
        leg = hit(P[:, other] - P[:, me], V[:, other] - back.u[:, me], np.minimum(t1, probe))
        later = P[:, other] + V[:, other] * t1 - back.rejoin[:, me]
        on = hit(later, V[:, other] - back.vp[:, me], np.maximum(probe - t1, 0.0))
        return leg | (on & (t1 < probe))

    probe = p.return_probe_s
    d, h = p.return_margin * p.los_h_m, p.return_margin * p.los_v_m
    FP, VP = back.foot, back.vp
    sel = np.flatnonzero(near)
    out_ab, out_ba = np.zeros(near.shape, bool), np.zeros(near.shape, bool)
    if sel.size == 0:
        return out_ab, out_ba
    a, b = a[sel], b[sel]
    r = P[:, b] - P[:, a]
    lo_a, hi_a = np.minimum(P[2, a], FP[2, a]), np.maximum(P[2, a], FP[2, a])
    lo_b, hi_b = np.minimum(P[2, b], FP[2, b]), np.maximum(P[2, b], FP[2, b])
    sweep = (r[0] * r[0] + r[1] * r[1] < p.los_h_m * p.los_h_m) & (
        (lo_b - hi_a < p.los_v_m) & (lo_a - hi_b < p.los_v_m)
    )
    now = (
        sweep
        | hit(r, V[:, b] - V[:, a], probe)
        | hit(FP[:, b] - FP[:, a], VP[:, b] - VP[:, a], probe)
    )
    out_ab[sel], out_ba[sel] = now | way_back(a, b), now | way_back(b, a)
    return out_ab, out_ba


def _pair_terms(
    P: FloatArray, V: FloatArray, F: FloatArray, a: IntArray, b: IntArray, p: ObservationParams
) -> tuple[BoolArray, BoolArray, FloatArray, FloatArray, BoolArray]:
    """Pairs a < b (flat indices): (a detects b, b detects a, LoS entry time s, range^2,
    traffic to each other)."""
    r = P[:, b] - P[:, a]
    v = V[:, b] - V[:, a]
    rng2 = dot(r, r)
    conflict, t_in, _ = conflict_within(aos(r), aos(v), p.los_h_m, p.los_v_m, p.window_s)
    los_now = _los_now(r, p)
    pred = (rng2 < p.horizon_m * p.horizon_m) & (dot(r, v) < 0.0) & conflict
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


Selection = tuple[IntArray, IntArray, FloatArray, BoolArray, BoolArray]
"""(attended index (W, N), number detected (W, N), LoS entry time of the attended (W, N),
traffic within the horizon (W, N), return conflict (W, N))."""


def select_dense(
    P: FloatArray,
    V: FloatArray,
    back: ReturnPaths,
    F: FloatArray,
    act: BoolArray,
    p: ObservationParams,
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
            none,
        )
    iu, ju, others, pidx, lower = _dense_tables(n)
    base = (np.arange(w_n) * n)[:, None]
    a, b = (base + iu).ravel(), (base + ju).ravel()
    d_ab, d_ba, tk, rng2, near = _pair_terms(P, V, F, a, b, p)
    ok = act.ravel()[a] & act.ravel()[b]
    ret_ab, ret_ba = _return_terms(P, V, back, a, b, near & ok, p)
    m = iu.size
    det = np.where(
        lower, (d_ab & ok).reshape(w_n, m)[:, pidx], (d_ba & ok).reshape(w_n, m)[:, pidx]
    )
    traffic: BoolArray = np.asarray((near & ok).reshape(w_n, m)[:, pidx].any(axis=2))
    ret = np.where(
        lower, (ret_ab & ok).reshape(w_n, m)[:, pidx], (ret_ba & ok).reshape(w_n, m)[:, pidx]
    )
    close: BoolArray = np.asarray(ret.any(axis=2))
    tk = np.where(det, tk.reshape(w_n, m)[:, pidx], np.inf)
    t_min = tk.min(axis=2, keepdims=True)
    cand = det & (tk == t_min)
    rk = np.where(cand, rng2.reshape(w_n, m)[:, pidx], np.inf)
    cand &= rk == rk.min(axis=2, keepdims=True)
    att = others[np.arange(n)[None, :], np.argmax(cand, axis=2)]
    has = det.any(axis=2)
    t_att = np.where(has, t_min[..., 0], 0.0)
    return np.where(has, att, -1), det.sum(axis=2), t_att, traffic, close


def select_pruned(
    state: AircraftState,
    P: FloatArray,
    V: FloatArray,
    back: ReturnPaths,
    F: FloatArray,
    p: ObservationParams,
) -> Selection:
    """Sweep-and-prune candidates (LoS cylinder over the window), lexsort, scatter
    (compiled: :func:`hasim.pilots.observation_kernel.select_pruned`, the same arrays)."""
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
    ret_ab, ret_ba = _return_terms(P, V, back, a1, b1, near, p)
    traffic, close = np.zeros(w_n * n, bool), np.zeros(w_n * n, bool)
    traffic[a1[near]] = traffic[b1[near]] = True
    close[a1[ret_ab]] = close[b1[ret_ba]] = True
    return (
        att.reshape(w_n, n),
        count.reshape(w_n, n),
        t_los.reshape(w_n, n),
        traffic.reshape(w_n, n),
        close.reshape(w_n, n),
    )


def on_track(P: FloatArray, V: FloatArray, trk: TrackOffsets) -> ReturnPaths:
    """Each aircraft's way back to its planned track (:class:`ReturnPaths`)."""
    course, cross, height = trk.course.ravel(), trk.cross.ravel(), trk.height.ravel()
    slope = trk.slope.ravel()
    foot = np.stack([P[0] - cross * np.cos(course), P[1] + cross * np.sin(course), P[2] - height])
    speed = np.sqrt(dot(V, V))
    vp = soa(heading_pitch_to_velocity(speed, course, slope)[None])
    ahead = np.maximum(
        np.abs(cross) / math.tan(TURN_RAD), np.abs(height) / math.tan(PITCH_STEP_RAD)
    )
    step = np.stack([np.sin(course), np.cos(course), np.tan(slope)]) * ahead
    rejoin = foot + step
    leg = rejoin - P
    t1 = np.sqrt(dot(leg, leg)) / np.maximum(speed, 1e-9)
    u = leg / np.maximum(t1, 1e-9)
    return ReturnPaths(foot, vp, rejoin, t1, u)
