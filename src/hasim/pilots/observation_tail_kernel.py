"""numba kernels of the observation's per-pilot fields (``kernels = "compiled"``).

What :func:`hasim.pilots.observation.observe` computes with numpy once the attended
intruders are chosen, in two passes around numpy's ``arctan2`` and ``hypot`` (numba's
round differently: ``benchmarks/kernel_functions.py``):

1. :func:`attended_terms`: the attended pair's vectors in the own velocity frame,
   range, range rate, encounter codes; the vector to the destination, its cross
   product with the velocity and their dot product;
2. numpy: the bearing, elevation and deviation angles, the heading and flight-path
   angle of the ideal vector;
3. :func:`observation_fields`: every field with its neutral value where there is no
   intruder or no active observer, the angles to the ideal line wrapped.

Same operations in the same order as the reference, so the same bits
(``tests/test_observation.py`` compares every field). :func:`wrap_pi` repeats
:func:`hasim.geometry.angles.wrap_pi`, numpy's ``mod`` included (fmod, then the sign
of the divisor). Imported only through :func:`hasim.kernels.import_kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.cylinder import T_BIG
from hasim.pilots.actions import STRAIGHT
from hasim.types import FloatArray

__all__ = ["attended_terms", "npmod", "observation_fields", "wrap_pi"]

_TWO_PI: float = 2.0 * math.pi
_STRAIGHT: int = STRAIGHT
_T_BIG: float = T_BIG


@numba.njit(cache=True, nogil=True)
def npmod(a: float, b: float) -> float:
    """``np.mod(a, b)`` of floats (numpy's ``npy_divmod``: fmod, then b's sign)."""
    mod: float = np.fmod(a, b)
    if b == 0.0:
        return mod
    if mod != 0.0:
        if (b < 0.0) != (mod < 0.0):
            mod += b
    else:
        mod = math.copysign(0.0, b)
    return mod


@numba.njit(cache=True, nogil=True)
def wrap_pi(x: float) -> float:
    """:func:`hasim.geometry.angles.wrap_pi` of one angle, rad (in range: ``x`` itself)."""
    if x > -math.pi and x <= math.pi:
        return x
    w = math.pi - npmod(math.pi - x, _TWO_PI)
    if w <= -math.pi:
        w = w + _TWO_PI
    return w


@numba.njit(cache=True, nogil=True)
def _sign(x: float) -> float:
    """``np.sign`` of a float (0.0 for either zero, NaN for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x


@numba.njit(cache=True, nogil=True)
def attended_terms(
    p: FloatArray, v: FloatArray, fr: FloatArray, psi: FloatArray, att: np.ndarray,
    n: int, target: FloatArray, head_on: float, same_dir: float, v_rate: float,
) -> tuple[FloatArray, ...]:  # fmt: skip
    """Pass 1 for M = W N pilots.

    Args:
        p, v: (3, M) positions and velocities; fr: (3, 3, M) velocity frames;
        psi: (M,) velocity headings; att: (M,) attended intruder within the world
            (-1: none); n: aircraft per world; target: (3, M) final targets;
        head_on, same_dir, v_rate: the encounter-code limits (rad, rad, m/s).

    Returns:
        ``(xf, xs, xu, rho, rng, rdot, enc_h, enc_v, d, crn, vd)``: the intruder's
        position in the own frame, ``rho = |(xf, xs)|``, range, range rate, codes
        (before the no-intruder fill), ``d = target - p`` (3, M), ``|v x d|``, ``v.d``.
    """
    m_all = psi.size
    xf, xs, xu = np.empty(m_all), np.empty(m_all), np.empty(m_all)
    rho, rng, rdot = np.empty(m_all), np.empty(m_all), np.empty(m_all)
    enc_h, enc_v = np.empty(m_all), np.empty(m_all)
    d = np.empty((3, m_all))
    crn, vd = np.empty(m_all), np.empty(m_all)
    for m in range(m_all):
        a = att[m]
        j = (m // n) * n + a if a >= 0 else m
        r0, r1, r2 = p[0, j] - p[0, m], p[1, j] - p[1, m], p[2, j] - p[2, m]
        w0, w1, w2 = v[0, j] - v[0, m], v[1, j] - v[1, m], v[2, j] - v[2, m]
        f = r0 * fr[0, 0, m] + r1 * fr[0, 1, m] + r2 * fr[0, 2, m]
        s = r0 * fr[1, 0, m] + r1 * fr[1, 1, m] + r2 * fr[1, 2, m]
        u = r0 * fr[2, 0, m] + r1 * fr[2, 1, m] + r2 * fr[2, 2, m]
        xf[m], xs[m], xu[m] = f, s, u
        rho[m] = np.sqrt(f * f + s * s)
        g = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        rng[m] = g
        rdot[m] = (r0 * w0 + r1 * w1 + r2 * w2) / (g if g > 0.0 else 1.0)
        dpsi = wrap_pi(psi[j] - psi[m])
        eh = -1.0 if abs(dpsi) >= head_on else (-0.5 if dpsi > 0.0 else 0.5)
        enc_h[m] = 1.0 if abs(dpsi) <= same_dir else eh
        above = r2 > 0.0 or (r2 == 0.0 and w2 >= 0.0)
        conv = -_sign(r2) * w2 > v_rate
        if above:
            enc_v[m] = -1.0 if conv else -0.5
        else:
            enc_v[m] = 0.5 if conv else 1.0
        d0, d1, d2 = target[0, m] - p[0, m], target[1, m] - p[1, m], target[2, m] - p[2, m]
        d[0, m], d[1, m], d[2, m] = d0, d1, d2
        c0 = v[1, m] * d2 - v[2, m] * d1
        c1 = v[2, m] * d0 - v[0, m] * d2
        c2 = v[0, m] * d1 - v[1, m] * d0
        crn[m] = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        vd[m] = v[0, m] * d0 + v[1, m] * d1 + v[2, m] * d2
    return xf, xs, xu, rho, rng, rdot, enc_h, enc_v, d, crn, vd


@numba.njit(cache=True, nogil=True)
def observation_fields(
    act: np.ndarray, att: np.ndarray, v: FloatArray, psi: FloatArray, theta: FloatArray,
    psi_d: FloatArray, th_d: FloatArray, psi_c: FloatArray, th_c: FloatArray,
    course: FloatArray, phi_h: FloatArray, phi_v: FloatArray, dev: FloatArray,
    rng: FloatArray, rdot: FloatArray, enc_h: FloatArray, enc_v: FloatArray,
    t_los: FloatArray, deadband: float,
) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Pass 3: the (M,) fields of :class:`hasim.pilots.observation.Observation`.

    Returns, in this order: status, phi_h, phi_v, beta_h, beta_v, sgn_beta_h,
    sgn_beta_v, dev_angle, enc_h, enc_v, range_m, range_rate, t_los, beta_h_cmd,
    beta_v_cmd, pitch_cmd, course_err, course_err_cmd, pitch, speed.
    """
    m_all = psi.size
    f64 = [np.zeros(m_all) for _ in range(17)]
    status = np.zeros(m_all, np.int8)
    sgn_h, sgn_v = np.zeros(m_all, np.int8), np.zeros(m_all, np.int8)
    (o_phi_h, o_phi_v, beta_h, beta_v, o_dev, o_enc_h, o_enc_v, o_rng, o_rdot, o_t_los,
     bh_cmd, bv_cmd, p_cmd, c_err, c_err_cmd, pitch, speed) = f64  # fmt: skip
    for m in range(m_all):
        has = att[m] >= 0
        on = act[m]
        if has:
            status[m] = 1
            o_phi_h[m], o_phi_v[m] = phi_h[m], phi_v[m]
            o_enc_h[m], o_enc_v[m] = enc_h[m], enc_v[m]
            o_rng[m], o_rdot[m], o_t_los[m] = rng[m], rdot[m], t_los[m]
        else:
            o_t_los[m] = _T_BIG
        if on:
            bh = wrap_pi(psi[m] - psi_d[m])
            bv = theta[m] - th_d[m]
            beta_h[m], beta_v[m] = bh, bv
            sgn_h[m] = np.int8(_sign(bh) * (1.0 if abs(bh) > deadband else 0.0))
            sgn_v[m] = np.int8(_sign(bv) * (1.0 if abs(bv) > deadband else 0.0))
            o_dev[m] = dev[m]
            bh_cmd[m] = wrap_pi(psi_c[m] - psi_d[m])
            bv_cmd[m] = th_c[m] - th_d[m]
            p_cmd[m] = th_c[m]
            c_err[m] = wrap_pi(psi[m] - course[m])
            c_err_cmd[m] = wrap_pi(psi_c[m] - course[m])
            pitch[m] = theta[m]
            speed[m] = np.sqrt(v[0, m] * v[0, m] + v[1, m] * v[1, m] + v[2, m] * v[2, m])
    return (
        status, o_phi_h, o_phi_v, beta_h, beta_v, sgn_h, sgn_v, o_dev, o_enc_h, o_enc_v,
        o_rng, o_rdot, o_t_los, bh_cmd, bv_cmd, p_cmd, c_err, c_err_cmd, pitch, speed,
    )  # fmt: skip
