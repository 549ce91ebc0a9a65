"""Exact integration of the manned and UAS dynamics over one step (DESIGN section 3).

Manned (paper eqs 3-7): heading and pitch follow first-order lags towards their
commands, ``x(t) = x_d + (x0 - x_d) exp(-t / tau)``, with the heading error wrapped
to (-pi, pi]; the speed is constant. These angle paths are exact. The position is
the integral of ``v(psi(t), theta(t))``, which has no closed form; it is taken with
Simpson's rule on the exact angle path (error O(dt^5 / tau^4) per step, bounded in
the tests against a fine-step reference).

UAS (paper eq 1): the velocity vector follows its command with tau = 1 s,
``v(t) = v_d + (v0 - v_d) exp(-t / tau)``; its integral is closed form, so the
position is exact: ``p + v_d dt + (v0 - v_d) tau (1 - exp(-dt / tau))``.

Altitude box: an aircraft that would end the step outside [floor, ceiling] is
put on the bound and levelled off (manned: pitch and pitch command 0; UAS: the
vertical components of velocity and command 0). Each such step counts as a clip.
"""

from __future__ import annotations

import functools

import numpy as np

from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import (
    MANNED,
    UAS,
    AircraftState,
    heading_pitch_on_rows,
    heading_pitch_to_velocity,
    velocity_to_heading_pitch,
)
from hasim.geometry.angles import wrap_pi
from hasim.types import BoolArray, FloatArray

__all__ = ["clip_uas_command", "lag", "lag_factors", "step_dynamics"]


def lag(x0: FloatArray | float, x_cmd: FloatArray | float, t: float, tau: float) -> FloatArray:
    """Exact first-order lag response after ``t`` s: ``x_cmd + (x0 - x_cmd) e^(-t/tau)``."""
    return np.asarray(x_cmd + (x0 - x_cmd) * np.exp(-t / tau), dtype=np.float64)


def clip_uas_command(v_cmd: FloatArray, params: DynamicsParams) -> FloatArray:
    """Limit a UAS velocity command (m/s) to the climb/descent limits and the speed envelope.

    The vertical component is clipped first; the speed is then brought into
    ``[uas_min_speed_mps, uas_max_speed_mps]`` by scaling the horizontal component
    (keeping the clipped vertical rate), or the whole vector when the vertical part
    alone exceeds the bound. A zero command becomes the minimum speed due north.
    """
    vz = np.clip(v_cmd[..., 2], -params.uas_max_descent_mps, params.uas_max_climb_mps)
    vh = v_cmd[..., :2]
    h = np.hypot(vh[..., 0], vh[..., 1])
    s = np.hypot(h, vz)
    s_target = np.clip(s, params.uas_min_speed_mps, params.uas_max_speed_mps)
    h_target = np.sqrt(np.maximum(s_target * s_target - vz * vz, 0.0))
    safe_h = np.where(h > 1e-12, h, 1.0)
    scale = np.where(h > 1e-12, h_target / safe_h, 0.0)
    out = np.empty_like(v_cmd)
    out[..., 0] = vh[..., 0] * scale
    out[..., 1] = np.where(h > 1e-12, vh[..., 1] * scale, h_target)
    out[..., 2] = vz
    return out


def _manned_step(
    state: AircraftState, psi_cmd: FloatArray, theta_cmd: FloatArray, dt: float, tau: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Heading, pitch, velocity and displacement of manned aircraft over ``dt``."""
    e_psi = wrap_pi(state.psi - psi_cmd)
    e_th = state.theta - theta_cmd

    def angles(t: float) -> tuple[FloatArray, FloatArray]:
        k = np.exp(-t / tau)
        return psi_cmd + e_psi * k, theta_cmd + e_th * k

    psi_m, th_m = angles(0.5 * dt)
    psi_1, th_1 = angles(dt)
    v0 = heading_pitch_to_velocity(state.speed, state.psi, state.theta)
    vm = heading_pitch_to_velocity(state.speed, psi_m, th_m)
    v1 = heading_pitch_to_velocity(state.speed, psi_1, th_1)
    disp = (dt / 6.0) * (v0 + 4.0 * vm + v1)
    return wrap_pi(psi_1), th_1, v1, disp


def _uas_step(
    state: AircraftState, v_cmd: FloatArray, dt: float, tau: float
) -> tuple[FloatArray, FloatArray]:
    """Velocity and exact displacement of UAS over ``dt`` (paper eq 1)."""
    k = np.exp(-dt / tau)
    dv = state.vel - v_cmd
    v1 = v_cmd + dv * k
    disp = v_cmd * dt + dv * (tau * (1.0 - k))
    return v1, disp


def step_dynamics(
    state: AircraftState,
    dt: float,
    params: DynamicsParams,
    psi_cmd: FloatArray | None = None,
    theta_cmd: FloatArray | None = None,
    vel_cmd: FloatArray | None = None,
    compiled: bool = False,
) -> tuple[AircraftState, BoolArray]:
    """Advance every active aircraft by ``dt`` seconds.

    Args:
        state: state at time t.
        dt: step, s.
        params: dynamics parameters.
        psi_cmd, theta_cmd: (W, N) effective manned commands for this step, rad
            (default: the state's own commands).
        vel_cmd: (W, N, 3) UAS velocity command, m/s, already limited with
            :func:`clip_uas_command` (default: the state's ``vel_cmd``).
        compiled: one numba kernel (:mod:`hasim.dynamics.dynamics_kernel`; the same
            bits; needs numba) instead of the numpy steps.

    Returns:
        The state at t + dt (commands kept as given for UAS, as in the state for
        manned unless clipped at the box) and a (W, N) mask of altitude clips.
        Inactive aircraft do not move.
    """
    psi_c = state.psi_cmd if psi_cmd is None else psi_cmd
    th_c = state.theta_cmd if theta_cmd is None else theta_cmd
    v_c = state.vel_cmd if vel_cmd is None else vel_cmd
    if compiled:
        return _step_compiled(state, dt, params, psi_c, th_c, v_c)

    psi_m, th_m, v_m, d_m = _manned_step(state, psi_c, th_c, dt, params.manned_tau_s)
    v_u, d_u = _uas_step(state, v_c, dt, params.uas_tau_s)

    manned = (state.kind == MANNED) & state.active
    uas = (state.kind == UAS) & state.active
    m3 = manned[..., None]
    u3 = uas[..., None]
    disp = np.where(m3, d_m, np.where(u3, d_u, 0.0))
    vel = np.where(m3, v_m, np.where(u3, v_u, state.vel))
    pos = state.pos + disp

    _, psi_u, th_u = velocity_to_heading_pitch(v_u)
    psi = np.where(manned, psi_m, np.where(uas, psi_u, state.psi))
    theta = np.where(manned, th_m, np.where(uas, th_u, state.theta))
    theta_cmd_out = state.theta_cmd
    vel_cmd_out = np.where(u3, v_c, state.vel_cmd)

    z = pos[..., 2]
    clipped = state.active & ((z > params.ceiling_m) | (z < params.floor_m))
    if clipped.any():
        pos = pos.copy()
        pos[..., 2] = np.clip(z, params.floor_m, params.ceiling_m)
        cm = clipped & manned
        cu = clipped & uas
        theta = np.where(cm, 0.0, theta)
        theta_cmd_out = np.where(cm, 0.0, theta_cmd_out)
        vel = vel.copy()
        vel_cmd_out = vel_cmd_out.copy()
        vel[..., 2] = np.where(clipped, 0.0, vel[..., 2])
        vel_cmd_out[..., 2] = np.where(cu, 0.0, vel_cmd_out[..., 2])
        # keep the manned speed constant after levelling off (paper II-B)
        vel = np.where(cm[..., None], heading_pitch_to_velocity(state.speed, psi, theta), vel)

    new = state.replace(
        t=state.t + dt,
        pos=pos,
        vel=vel,
        psi=psi,
        theta=theta,
        theta_cmd=theta_cmd_out,
        vel_cmd=vel_cmd_out,
    )
    return new, clipped


@functools.lru_cache(maxsize=64)
def lag_factors(dt: float, tau: float, tau_u: float) -> tuple[float, float, float]:
    """The lags' factors over half a step and a step, numpy's exp (numba's rounds
    differently): ``exp(-(dt / 2) / tau)``, ``exp(-dt / tau)``, ``exp(-dt / tau_u)``."""
    return (
        float(np.exp(-(0.5 * dt) / tau)),
        float(np.exp(-dt / tau)),
        float(np.exp(-dt / tau_u)),
    )


def _step_compiled(
    state: AircraftState,
    dt: float,
    params: DynamicsParams,
    psi_c: FloatArray,
    th_c: FloatArray,
    v_c: FloatArray,
) -> tuple[AircraftState, BoolArray]:
    """:func:`step_dynamics` through the compiled kernel (bit for bit the same)."""
    from hasim.kernels import as_contiguous, import_kernels

    kern = import_kernels("hasim.dynamics.dynamics_kernel")
    tau_u = params.uas_tau_s
    k_half, k_full, k_u = lag_factors(float(dt), params.manned_tau_s, tau_u)
    s = state
    pos, vel, psi, theta, theta_cmd, vel_cmd, v_u, clipped = kern.step(
        *as_contiguous(np.float64, s.pos, s.vel, s.speed, s.psi, s.theta),
        *as_contiguous(np.int8, s.kind), *as_contiguous(np.bool_, s.active),
        *as_contiguous(np.float64, psi_c, th_c, v_c, s.theta_cmd, s.vel_cmd),
        k_half, k_full, float(dt), k_u, float(tau_u), float(params.floor_m),
        float(params.ceiling_m),
    )  # fmt: skip
    uas = (state.kind == UAS) & state.active
    if uas.any():
        psi, theta = heading_pitch_on_rows(v_u, uas, psi, theta)
    new = state.replace(
        t=state.t + dt, pos=pos, vel=vel, psi=psi, theta=theta, theta_cmd=theta_cmd,
        vel_cmd=vel_cmd,
    )  # fmt: skip
    return new, clipped
