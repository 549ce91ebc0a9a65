"""numba kernel of :func:`hasim.dynamics.integrate.step_dynamics` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. It repeats the reference's
arithmetic operation by operation. The lags' factors ``exp(-t / tau)`` are computed by
the caller with numpy, and the UAS heading and pitch are left to numpy: numba's exp and
arctan2 differ from numpy's in the last bit for some arguments, while sine, cosine and
``np.mod`` give the same bits in both (``benchmarks/kernel_functions.py``).
``tests/test_dynamics_compiled.py`` checks that both paths give the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.kernel_ops import fclip, fmax, wrap_pi
from hasim.types import BoolArray, FloatArray, Int8Array

__all__ = ["step", "uas_command"]

_MANNED: int = 0
_UAS: int = 1


@numba.njit(cache=True, nogil=True)
def step(
    pos: FloatArray,
    vel: FloatArray,
    speed: FloatArray,
    psi: FloatArray,
    theta: FloatArray,
    kind: Int8Array,
    active: BoolArray,
    psi_c: FloatArray,
    th_c: FloatArray,
    v_c: FloatArray,
    theta_cmd: FloatArray,
    vel_cmd: FloatArray,
    k_half: float,
    k_full: float,
    dt: float,
    k_u: float,
    tau_u: float,
    floor: float,
    ceiling: float,
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, BoolArray
]:
    """One step of every aircraft: ``(pos, vel, psi, theta, theta_cmd, vel_cmd, v_uas,
    clipped)``; ``psi`` and ``theta`` are final except on active UAS, whose heading and
    pitch the caller takes from ``v_uas`` (numpy's ``velocity_to_heading_pitch``)."""
    n_w, n = speed.shape
    pos_o = np.empty_like(pos)
    vel_o = np.empty_like(vel)
    psi_o = np.empty_like(psi)
    th_o = np.empty_like(theta)
    thc_o = theta_cmd.copy()
    vc_o = vel_cmd.copy()
    v_u = np.empty_like(vel)
    clipped = np.zeros((n_w, n), np.bool_)
    any_clip = False
    sixth = dt / 6.0
    kdt = tau_u * (1.0 - k_u)
    for w in range(n_w):
        for a in range(n):
            s = speed[w, a]
            # UAS velocity lag, for every aircraft (as the reference's _uas_step)
            for c in range(3):
                dv = vel[w, a, c] - v_c[w, a, c]
                v_u[w, a, c] = v_c[w, a, c] + dv * k_u
            is_m = kind[w, a] == _MANNED and active[w, a]
            is_u = kind[w, a] == _UAS and active[w, a]
            if is_m:
                e_psi = wrap_pi(psi[w, a] - psi_c[w, a])
                e_th = theta[w, a] - th_c[w, a]
                psi_m = psi_c[w, a] + e_psi * k_half
                th_m = th_c[w, a] + e_th * k_half
                psi_1 = psi_c[w, a] + e_psi * k_full
                th_1 = th_c[w, a] + e_th * k_full
                ct0, ctm, ct1 = np.cos(theta[w, a]), np.cos(th_m), np.cos(th_1)
                v0 = (s * np.sin(psi[w, a]) * ct0, s * np.cos(psi[w, a]) * ct0,
                      s * np.sin(theta[w, a]))  # fmt: skip
                vm = (s * np.sin(psi_m) * ctm, s * np.cos(psi_m) * ctm, s * np.sin(th_m))
                v1 = (s * np.sin(psi_1) * ct1, s * np.cos(psi_1) * ct1, s * np.sin(th_1))
                for c in range(3):
                    d = sixth * (v0[c] + 4.0 * vm[c] + v1[c])
                    pos_o[w, a, c] = pos[w, a, c] + d
                    vel_o[w, a, c] = v1[c]
                psi_o[w, a] = wrap_pi(psi_1)
                th_o[w, a] = th_1
            elif is_u:
                for c in range(3):
                    d = v_c[w, a, c] * dt + (vel[w, a, c] - v_c[w, a, c]) * kdt
                    pos_o[w, a, c] = pos[w, a, c] + d
                    vel_o[w, a, c] = v_u[w, a, c]
                    vc_o[w, a, c] = v_c[w, a, c]
                psi_o[w, a] = psi[w, a]  # replaced by the caller
                th_o[w, a] = theta[w, a]
            else:
                for c in range(3):
                    pos_o[w, a, c] = pos[w, a, c] + 0.0
                    vel_o[w, a, c] = vel[w, a, c]
                psi_o[w, a] = psi[w, a]
                th_o[w, a] = theta[w, a]
            z = pos_o[w, a, 2]
            if active[w, a] and (z > ceiling or z < floor):
                clipped[w, a] = True
                any_clip = True
    if any_clip:  # the reference clips every altitude (all worlds) once any is clipped
        for w in range(n_w):
            for a in range(n):
                pos_o[w, a, 2] = fclip(pos_o[w, a, 2], floor, ceiling)
                if not clipped[w, a]:
                    continue
                vel_o[w, a, 2] = 0.0
                if kind[w, a] == _MANNED:
                    th_o[w, a] = 0.0
                    thc_o[w, a] = 0.0
                    s = speed[w, a]
                    ct = np.cos(0.0)
                    vel_o[w, a, 0] = s * np.sin(psi_o[w, a]) * ct
                    vel_o[w, a, 1] = s * np.cos(psi_o[w, a]) * ct
                    vel_o[w, a, 2] = s * np.sin(0.0)
                else:
                    vc_o[w, a, 2] = 0.0
    return pos_o, vel_o, psi_o, th_o, thc_o, vc_o, v_u, clipped


@numba.njit(cache=True, nogil=True)
def uas_command(v_cmd: FloatArray, uas: BoolArray, held: FloatArray, lim: FloatArray) -> FloatArray:
    """(W, N, 3) :func:`hasim.dynamics.integrate.clip_uas_command` of ``v_cmd`` where
    ``uas``, ``held`` elsewhere; ``lim`` = (max descent, max climb, min speed, max
    speed), m/s."""
    n_w, n = uas.shape
    out = np.empty((n_w, n, 3))
    for w in range(n_w):
        for a in range(n):
            if not uas[w, a]:
                out[w, a, 0], out[w, a, 1], out[w, a, 2] = (
                    held[w, a, 0],
                    held[w, a, 1],
                    held[w, a, 2],
                )
                continue
            vx, vy = v_cmd[w, a, 0], v_cmd[w, a, 1]
            vz = fclip(v_cmd[w, a, 2], -lim[0], lim[1])
            h = np.hypot(vx, vy)
            s_t = fclip(np.hypot(h, vz), lim[2], lim[3])
            h_t = np.sqrt(fmax(s_t * s_t - vz * vz, 0.0))
            scale = h_t / h if h > 1e-12 else 0.0
            out[w, a, 0] = vx * scale
            out[w, a, 1] = vy * scale if h > 1e-12 else h_t
            out[w, a, 2] = vz
    return out
