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

The return to the clearance (:mod:`hasim.pilots.clearance`) reads the planned-track
fields (:func:`hasim.geometry.track.track_offsets`): ``cross_track_m``,
``alt_offset_m``, ``course_err`` (and its commanded counterpart), ``pitch``,
``plan_slope``, ``speed``; and ``return_conflict``: 1 while flying back is not yet
safe, because a return probe (straight lines for ``return_probe_s``, the LoS
cylinder enlarged by ``return_margin``) meets another aircraft within the horizon.
None of these is a network input either.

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
and codes are then computed on the (W, N) attended pairs by one shared routine (numpy,
or its numba twin on the compiled path, around the same numpy arctan2). The all-pairs
(dense) path and the pruned path therefore return identical arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.geometry.angles import wrap_pi
from hasim.geometry.cylinder import T_BIG
from hasim.geometry.pruning import AUTO_ALL_PAIRS_MAX_N
from hasim.geometry.track import TrackOffsets, track_offsets
from hasim.kernels import as_contiguous, import_kernels
from hasim.pilots.actions import STRAIGHT
from hasim.pilots.observation_pairs import (
    ReturnPaths,
    Selection,
    dot,
    frames,
    heading_pitch,
    on_track,
    select_dense,
    select_pruned,
    soa,
)
from hasim.pilots.observation_params import ObservationParams
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = ["OBSERVATION_FIELDS", "Observation", "ObservationParams", "observe"]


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
        return_conflict: 1 when flying back is not yet safe: another active aircraft
            within the horizon is in LoS now, or would enter the LoS cylinder within
            ``return_probe_s`` under straight-line motion, with this aircraft on its
            current velocity or back on its planned track (its foot, at its speed along
            the track's course and slope), and the other on its current velocity or
            back on its own planned track; or, while another is horizontally within the
            LoS radius, the heights the two would sweep flying back come within
            ``los_v_m`` (:func:`_return_terms`).
        cross_track_m: signed horizontal distance to the planned track, m, positive
            right of it (:func:`hasim.geometry.track.track_offsets`).
        alt_offset_m: height above the planned track at the foot, m.
        course_err: velocity heading minus the track's course, (-pi, pi], positive right.
        course_err_cmd: commanded heading minus the track's course, (-pi, pi].
        pitch: velocity flight-path angle, rad.
        plan_slope: flight-path angle of the planned track, rad.
        speed: airspeed, m/s.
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
    return_conflict: Int8Array
    cross_track_m: FloatArray
    alt_offset_m: FloatArray
    course_err: FloatArray
    course_err_cmd: FloatArray
    pitch: FloatArray
    plan_slope: FloatArray
    speed: FloatArray
    observer: BoolArray


OBSERVATION_FIELDS: tuple[str, ...] = tuple(
    f for f in Observation.__dataclass_fields__ if f != "observer"
)
"""The per-pilot fields of an :class:`Observation` (all but ``observer``)."""


def _select_compiled(
    state: AircraftState, P: FloatArray, V: FloatArray, back: ReturnPaths, F: FloatArray,
    p: ObservationParams,
) -> Selection:  # fmt: skip
    """:func:`select_pruned` by :func:`hasim.pilots.observation_kernel.select_pruned`."""
    w_n, n = state.active.shape
    pos, vel = as_contiguous(np.float64, state.pos, state.vel)
    (active,) = as_contiguous(bool, state.active)
    prm = np.array([
        p.los_h_m, p.los_v_m, p.window_s, p.horizon_m, math.cos(p.half_angle_h_rad),
        math.cos(p.half_angle_v_rad), p.return_margin, p.return_probe_s,
    ])  # fmt: skip
    paths = as_contiguous(np.float64, back.vp, back.rejoin, back.t1, back.u)
    out = import_kernels("hasim.pilots.observation_kernel").select_pruned(
        pos, vel, active, *as_contiguous(np.float64, P, V, F, back.foot), tuple(paths), prm
    )
    att, count, t_los, traffic, close = (x.reshape(w_n, n) for x in out)
    return att, count, t_los, traffic, close


def _fields_compiled(
    state: AircraftState, plan: FlightPlan, p: ObservationParams, prev: Int8Array,
    P: FloatArray, V: FloatArray, F: FloatArray, psi: FloatArray, theta: FloatArray,
    trk: TrackOffsets, sel: Selection,
) -> Observation:  # fmt: skip
    """The :class:`Observation` from the selection, by the kernels of
    :mod:`hasim.pilots.observation_tail_kernel` around numpy's arctan2 (same bits)."""
    att, n_det, t_los, traffic, close = sel
    act = state.active
    w_n, n = act.shape
    kern = import_kernels("hasim.pilots.observation_tail_kernel")
    (a_flat,) = as_contiguous(np.int64, att.ravel())
    target = soa(plan.final_target())
    xf, xs, xu, rho, rng, rdot, enc_h, enc_v, d, crn, vd = kern.attended_terms(
        P, V, F, psi, a_flat, n, target, p.enc_head_on_rad, p.enc_same_dir_rad,
        p.enc_v_rate_mps,
    )  # fmt: skip
    psi_d, th_d = heading_pitch(d)
    out = kern.observation_fields(
        *as_contiguous(np.bool_, act.ravel()), a_flat, V, psi, theta, psi_d, th_d,
        *as_contiguous(np.float64, state.psi_cmd.ravel(), state.theta_cmd.ravel(),
                       trk.course.ravel()),
        np.arctan2(xs, xf), np.arctan2(xu, rho), np.arctan2(crn, vd), rng, rdot, enc_h,
        enc_v, *as_contiguous(np.float64, t_los.ravel()), p.beta_deadband_rad,
    )  # fmt: skip
    names = (
        "status", "phi_h", "phi_v", "beta_h", "beta_v", "sgn_beta_h", "sgn_beta_v",
        "dev_angle", "enc_h", "enc_v", "range_m", "range_rate", "t_los", "beta_h_cmd",
        "beta_v_cmd", "pitch_cmd", "course_err", "course_err_cmd", "pitch", "speed",
    )  # fmt: skip
    fields = {k: x.reshape(w_n, n) for k, x in zip(names, out, strict=True)}
    return Observation(
        intruder=att,
        n_detected=n_det,
        prev_action=np.where(act, prev, STRAIGHT).astype(np.int8),
        traffic=(traffic & act).astype(np.int8),
        return_conflict=(close & act).astype(np.int8),
        cross_track_m=np.where(act, trk.cross, 0.0),
        alt_offset_m=np.where(act, trk.height, 0.0),
        plan_slope=np.where(act, trk.slope, 0.0),
        observer=act.copy(),
        **fields,
    )


def observe(
    state: AircraftState,
    plan: FlightPlan,
    params: ObservationParams | None = None,
    prev_action: Int8Array | None = None,
    *,
    method: Literal["auto", "dense", "pruned"] = "auto",
    kernels: Literal["numpy", "compiled"] = "numpy",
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
        kernels: the pruned path's pair terms, the offsets from the planned track, the
            frames and return paths and the per-pilot fields by numpy (the reference)
            or by numba (:func:`hasim.pilots.observation_kernel.select_pruned`,
            :func:`hasim.geometry.track_kernel.track_parts`,
            :func:`hasim.pilots.observation_prep_kernel.frames_and_paths`,
            :mod:`hasim.pilots.observation_tail_kernel`): the same bits.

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
    P, V = soa(state.pos), soa(state.vel)
    psi, theta = heading_pitch(V)
    trk = track_offsets(state.pos, plan.polyline(), compiled=kernels == "compiled")
    if kernels == "compiled":  # frames and on_track in one pass, the same bits
        F, *paths = import_kernels("hasim.pilots.observation_prep_kernel").frames_and_paths(
            P, V, psi, theta,
            *as_contiguous(np.float64, *(x.ravel() for x in (trk.course, trk.cross,
                                                            trk.height, trk.slope))),
            np.tan(trk.slope.ravel()),
        )  # fmt: skip
        back = ReturnPaths(*paths)
    else:
        F = frames(psi, theta)
        back = on_track(P, V, trk)
    if method == "auto":
        method = "dense" if n <= AUTO_ALL_PAIRS_MAX_N else "pruned"
    if method == "dense":
        att, n_det, t_los, traffic, close = select_dense(P, V, back, F, act, p)
    elif method == "pruned":
        select = select_pruned if kernels == "numpy" else _select_compiled
        att, n_det, t_los, traffic, close = select(state, P, V, back, F, p)
    else:
        raise ValueError(f"unknown method {method!r}")
    sel = (att, n_det, t_los, traffic, close)

    if kernels == "compiled":
        return _fields_compiled(state, plan, p, prev, P, V, F, psi, theta, trk, sel)
    # Angles, range, codes of the attended pair (one shared routine for both paths).
    has = (att >= 0).ravel()
    me = np.arange(w_n * n)
    jj = np.where(has, (me // n) * n + att.ravel(), me)
    r = P[:, jj] - P
    v = V[:, jj] - V
    xf, xs, xu = dot(r, F[0]), dot(r, F[1]), dot(r, F[2])
    rng = np.sqrt(dot(r, r))
    rdot = dot(r, v) / np.where(rng > 0, rng, 1.0)
    dpsi = wrap_pi(psi[jj] - psi)
    enc_h = np.where(np.abs(dpsi) >= p.enc_head_on_rad, -1.0, np.where(dpsi > 0, -0.5, 0.5))
    enc_h = np.where(np.abs(dpsi) <= p.enc_same_dir_rad, 1.0, enc_h)
    above = (r[2] > 0) | ((r[2] == 0) & (v[2] >= 0))
    conv = -np.sign(r[2]) * v[2] > p.enc_v_rate_mps
    enc_v = np.where(above, np.where(conv, -1.0, -0.5), np.where(conv, 0.5, 1.0))

    # Angles to the ideal trajectory (towards the destination).
    on = act.ravel()
    d = soa(plan.final_target()) - P
    psi_d, th_d = heading_pitch(d)
    cr = np.stack([V[1] * d[2] - V[2] * d[1], V[2] * d[0] - V[0] * d[2], V[0] * d[1] - V[1] * d[0]])
    beta_h = np.where(on, wrap_pi(psi - psi_d), 0.0)
    beta_v = np.where(on, theta - th_d, 0.0)
    psi_c, th_c = state.psi_cmd.ravel(), state.theta_cmd.ravel()
    course = trk.course.ravel()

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
        dev_angle=np.where(on, np.arctan2(np.sqrt(dot(cr, cr)), dot(V, d)), 0.0).reshape(w_n, n),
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
        return_conflict=(close & act).astype(np.int8),
        cross_track_m=np.where(act, trk.cross, 0.0),
        alt_offset_m=np.where(act, trk.height, 0.0),
        course_err=np.where(on, wrap_pi(psi - course), 0.0).reshape(w_n, n),
        course_err_cmd=np.where(on, wrap_pi(psi_c - course), 0.0).reshape(w_n, n),
        pitch=np.where(on, theta, 0.0).reshape(w_n, n),
        plan_slope=np.where(act, trk.slope, 0.0),
        speed=np.where(act, np.sqrt(dot(V, V)).reshape(w_n, n), 0.0),
        observer=act.copy(),
    )
