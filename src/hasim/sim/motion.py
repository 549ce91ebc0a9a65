"""What each aircraft flies without a conflict, and when it is done (the step loop's
motion helpers; :mod:`hasim.sim.stepper`).

:func:`plan_velocity` (UAS waypoint guidance, manned commanded heading and pitch),
:func:`uas_command` (the UAS command clipped to its envelope), :func:`sequence_waypoints`,
and the retirement tests :func:`finished_manned` and :func:`outside_box`. With
``kernels`` (the compiled path) all but :func:`outside_box` run as numba kernels of
:mod:`hasim.saa.guidance_kernel` and :mod:`hasim.dynamics.dynamics_kernel`, with the
same bits.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.dynamics.integrate import clip_uas_command, lag_factors
from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import (
    MANNED,
    UAS,
    AircraftState,
    FlightPlan,
    heading_pitch_on_rows,
    heading_pitch_to_velocity,
)
from hasim.kernels import as_contiguous
from hasim.saa.guidance import advance_waypoints, waypoint_velocity
from hasim.sim.params import BoxParams, SimParams
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "Finish",
    "finished_manned",
    "fly_and_retire",
    "outside_box",
    "plan_velocity",
    "sequence_waypoints",
    "uas_command",
]


@dataclass(frozen=True)
class Finish:
    """What :func:`finished_manned` needs of the (fixed) plan, computed once per run."""

    start: FloatArray
    leg: FloatArray
    length2: FloatArray

    @classmethod
    def of(cls, plan: FlightPlan) -> Finish:
        """From the run's plans."""
        dest = plan.final_target()[..., :2]
        start = np.ascontiguousarray(plan.start[..., :2])
        leg = dest - start
        return cls(start, leg, np.einsum("...k,...k->...", leg, leg))


def finished_manned(state: AircraftState, fin: Finish, kernels: Any = None) -> BoolArray:
    """Manned aircraft whose horizontal progress passed the destination's plane.
    ``kernels``: :mod:`hasim.saa.guidance_kernel` (the same bits), or None: numpy."""
    if kernels is not None:
        done_k: BoolArray = kernels.finished_manned(
            *as_contiguous(np.float64, state.pos), *as_contiguous(np.int8, state.kind),
            fin.start, fin.leg, fin.length2,
        )  # fmt: skip
        return done_k
    along = np.einsum("...k,...k->...", state.pos[..., :2] - fin.start, fin.leg)
    done: BoolArray = (state.kind == MANNED) & (fin.length2 > 0) & (along >= fin.length2)
    return done


def outside_box(state: AircraftState, params: SimParams) -> BoolArray:
    """Aircraft horizontally outside the simulation box."""
    b = params.box
    x, y = state.pos[..., 0], state.pos[..., 1]
    out: BoolArray = (x < b.x_min_m) | (x > b.x_max_m) | (y < b.y_min_m) | (y > b.y_max_m)
    return out


def uas_command(
    v_cmd: FloatArray,
    state: AircraftState,
    uas: BoolArray,
    dyn: DynamicsParams,
    kernels: Any = None,
) -> FloatArray:
    """(W, N, 3) commanded velocity: ``v_cmd`` clipped to the UAS envelope
    (:func:`hasim.dynamics.integrate.clip_uas_command`) where ``uas``, the state's
    command elsewhere. ``kernels``: :mod:`hasim.dynamics.dynamics_kernel`, or None."""
    if kernels is None:
        out: FloatArray = np.where(uas[..., None], clip_uas_command(v_cmd, dyn), state.vel_cmd)
        return out
    out_k: FloatArray = kernels.uas_command(
        *as_contiguous(np.float64, v_cmd), *as_contiguous(bool, uas),
        *as_contiguous(np.float64, state.vel_cmd), _uas_limits(dyn),
    )  # fmt: skip
    return out_k


@functools.lru_cache(maxsize=16)
def _uas_limits(dyn: DynamicsParams) -> FloatArray:
    """(max descent, max climb, min speed, max speed) of the UAS, m/s (read-only)."""
    out = np.array([dyn.uas_max_descent_mps, dyn.uas_max_climb_mps, dyn.uas_min_speed_mps,
                    dyn.uas_max_speed_mps])  # fmt: skip
    out.flags.writeable = False
    return out


def sequence_waypoints(
    state: AircraftState, prev: AircraftState, plan: FlightPlan, params: SimParams,
    kernels: Any = None,
) -> tuple[IntArray, BoolArray]:  # fmt: skip
    """:func:`hasim.saa.guidance.advance_waypoints` from ``prev`` to ``state``: the new
    waypoint index and who reached the last. ``kernels``:
    :mod:`hasim.saa.guidance_kernel`, or None."""
    advance: Any = advance_waypoints if kernels is None else kernels.advance_waypoints
    out: tuple[IntArray, BoolArray] = advance(
        *as_contiguous(np.float64, state.pos, prev.pos),
        *as_contiguous(np.int64, state.wp_index),
        *as_contiguous(np.float64, plan.waypoints),
        *as_contiguous(np.int64, plan.n_waypoints),
        float(params.uas_capture_radius_m),
    )
    return out


def plan_velocity(
    state: AircraftState, plan: FlightPlan, params: SimParams, kernels: Any = None
) -> FloatArray:
    """What each aircraft would fly without a conflict (m/s).

    UAS: waypoint guidance at cruise speed. Manned: the velocity of the pilot's
    commanded heading and pitch at its constant speed. ``kernels``:
    :mod:`hasim.saa.guidance_kernel` (the same bits in one loop), or None.
    """
    dyn = params.dynamics
    if kernels is not None:
        out_k: FloatArray = kernels.plan_velocity(
            *as_contiguous(np.float64, state.pos, plan.waypoints),
            *as_contiguous(np.int64, state.wp_index, plan.n_waypoints),
            *as_contiguous(np.float64, state.speed, state.psi_cmd, state.theta_cmd),
            *as_contiguous(np.int64, state.kind),
            float(dyn.uas_max_climb_mps), float(dyn.uas_max_descent_mps),
        )  # fmt: skip
        return out_k
    target = plan.current_target(state.wp_index)
    v_uas = waypoint_velocity(
        state.pos, target, state.speed, dyn.uas_max_climb_mps, dyn.uas_max_descent_mps
    )
    v_man = heading_pitch_to_velocity(state.speed, state.psi_cmd, state.theta_cmd)
    out: FloatArray = np.where((state.kind == UAS)[..., None], v_uas, v_man)
    return out


def fly_and_retire(
    state: AircraftState,
    psi_cmd: FloatArray,
    theta_cmd: FloatArray,
    v_cmd: FloatArray,
    uas: BoolArray,
    waypoints: FloatArray,
    n_waypoints: IntArray,
    params: SimParams,
    fin: Finish,
    tracked: BoolArray,
    latched: IntArray,
    kernels: Any,
    has_uas: bool = True,
) -> tuple[AircraftState, BoolArray, BoolArray, IntArray]:
    """The step loop's steps 3-4 in one compiled call (:func:`hasim.sim.tail_kernel.tail`):
    :func:`uas_command`, :func:`hasim.dynamics.integrate.step_dynamics`,
    :func:`sequence_waypoints`, :func:`finished_manned`, :func:`outside_box` and the
    retirements, with their bits; then the UAS heading and pitch by numpy, as
    ``step_dynamics`` does. Not for runs with recorded tracks (they are applied between
    the dynamics and the sequencing).

    The arrays go to the kernel as they are (no conversion per call: at N = 191 the
    conversions cost more than the kernel's arithmetic), so they must be C-contiguous in
    the kernel's dtypes: the state canonical (:meth:`AircraftState.canonical`), the
    others float64, bool and int64 as annotated. The step loop's are
    (``tests/test_tail_kernel.py`` checks that its state stays canonical).

    Args:
        state: the state at t; ``psi_cmd``, ``theta_cmd`` the effective manned commands
            (rad); ``v_cmd`` (W, N, 3) the SAA's command (m/s); ``uas`` the UAS slots.
        waypoints, n_waypoints: the plans' waypoints (W, N, K, 3), m, and their counts.
        params, fin: the run's parameters and :class:`Finish`.
        tracked: (W, N) aircraft flown from recorded tracks (none here: all False).
        latched: (W, N) the latched intruders.
        kernels: :mod:`hasim.sim.tail_kernel`.
        has_uas: whether ``uas`` has any slot (False skips the UAS heading and pitch).

    Returns:
        The state at t + dt (waypoint indices and retirements applied), the altitude
        clips, the UAS that reached their last waypoint, and the latches (-1 for the
        retired).
    """
    dyn, s = params.dynamics, state
    lags, box = _tail_constants(float(params.dt_s), dyn, params.box)
    pos, vel, psi, theta, th_cmd, vel_cmd, v_u, clipped, wp, active, done, lat = kernels.tail(
        s.pos, s.vel, s.speed, s.psi, s.theta, s.kind, s.active, psi_cmd, theta_cmd, v_cmd,
        uas, s.theta_cmd, s.vel_cmd, _uas_limits(dyn), lags, float(dyn.floor_m),
        float(dyn.ceiling_m), s.wp_index, waypoints, n_waypoints,
        float(params.uas_capture_radius_m), fin.start, fin.leg, fin.length2, tracked, box,
        latched,
    )  # fmt: skip
    if has_uas:
        flying_uas = uas & s.active
        if flying_uas.any():
            psi, theta = heading_pitch_on_rows(v_u, flying_uas, psi, theta)
    new = s.replace(
        t=s.t + params.dt_s, pos=pos, vel=vel, psi=psi, theta=theta, theta_cmd=th_cmd,
        vel_cmd=vel_cmd, wp_index=wp, active=active,
    )  # fmt: skip
    return new, clipped, done, lat


@functools.lru_cache(maxsize=16)
def _tail_constants(dt: float, dyn: DynamicsParams, b: BoxParams) -> tuple[FloatArray, FloatArray]:
    """(k_half, k_full, dt, k_u, tau_u) of the lags and (x_min, x_max, y_min, y_max) of
    the box, m, for :func:`fly_and_retire` (read-only)."""
    k_half, k_full, k_u = lag_factors(dt, dyn.manned_tau_s, dyn.uas_tau_s)
    lags = np.array([k_half, k_full, dt, k_u, float(dyn.uas_tau_s)])
    box = np.array([b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m], dtype=np.float64)
    lags.flags.writeable = box.flags.writeable = False
    return lags, box
