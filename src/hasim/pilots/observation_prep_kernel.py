"""numba kernel of the observation's own-aircraft terms (``kernels = "compiled"``).

:func:`frames_and_paths` is :func:`hasim.pilots.observation_pairs.frames` and
:func:`hasim.pilots.observation_pairs.on_track` in one pass over the aircraft: each
one's velocity frame and its way back to the planned track. The same operations in
the same order, so the same bits (``tests/test_observation.py``); the sines, cosines and
square roots are numba's, which agree with numpy's (``benchmarks/kernel_functions.py``),
and an exact zero pitch or slope skips them. The heading and pitch (numpy's
``arctan2``) and the slope's tangent come in from numpy, whose AVX-512 versions numba
does not repeat.
Imported only through :func:`hasim.kernels.import_kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.kernel_ops import fmax
from hasim.pilots.actions import PITCH_STEP_RAD, TURN_RAD
from hasim.types import FloatArray

__all__ = ["frames_and_paths"]

_TAN_TURN: float = math.tan(TURN_RAD)
_TAN_PITCH: float = math.tan(PITCH_STEP_RAD)


@numba.njit(cache=True, nogil=True)
def _sin_cos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)``; at an exact zero (level flight, a level track) without the
    calls: sin(+-0) is +-0 and cos(+-0) is 1, the bits libm gives."""
    if x == 0.0:
        return x, 1.0
    return np.sin(x), np.cos(x)


@numba.njit(cache=True, nogil=True)
def frames_and_paths(
    P: FloatArray, V: FloatArray, psi: FloatArray, theta: FloatArray,
    course: FloatArray, cross: FloatArray, height: FloatArray, slope: FloatArray,
    tan_slope: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """Frames and return paths of M aircraft.

    Args:
        P, V: (3, M) positions (m) and velocities (m/s), component first.
        psi, theta: (M,) heading and pitch of the velocity, rad.
        course, cross, height, slope: (M,) the planned track's course (rad), the
            cross-track and height offsets from it (m) and its slope (rad)
            (:class:`hasim.geometry.track.TrackOffsets`, raveled).
        tan_slope: (M,) numpy's ``tan(slope)`` (numpy's tangent is SVML's on AVX-512
            machines, which numba's libm does not repeat).

    Returns:
        ``F`` (3, 3, M) as :func:`~hasim.pilots.observation_pairs.frames`, then
        ``foot, vp, rejoin, t1, u`` as :class:`~hasim.pilots.observation_pairs.ReturnPaths`.
    """
    m = psi.size
    fr = np.empty((3, 3, m))
    foot, vp, rejoin, u = np.empty((3, m)), np.empty((3, m)), np.empty((3, m)), np.empty((3, m))
    t1 = np.empty(m)
    for i in range(m):
        sp, cp = np.sin(psi[i]), np.cos(psi[i])
        st, ct = _sin_cos(theta[i])
        fr[0, 0, i], fr[0, 1, i], fr[0, 2, i] = sp * ct, cp * ct, st
        fr[1, 0, i], fr[1, 1, i], fr[1, 2, i] = cp, -sp, 0.0
        fr[2, 0, i], fr[2, 1, i], fr[2, 2, i] = -sp * st, -cp * st, ct
        sc, cc = np.sin(course[i]), np.cos(course[i])
        e, h, sl = cross[i], height[i], slope[i]
        f0, f1, f2 = P[0, i] - e * cc, P[1, i] + e * sc, P[2, i] - h
        foot[0, i], foot[1, i], foot[2, i] = f0, f1, f2
        speed = np.sqrt(V[0, i] * V[0, i] + V[1, i] * V[1, i] + V[2, i] * V[2, i])
        ss, cs = _sin_cos(sl)
        vp[0, i], vp[1, i], vp[2, i] = speed * sc * cs, speed * cc * cs, speed * ss
        ahead = fmax(abs(e) / _TAN_TURN, abs(h) / _TAN_PITCH)
        r0, r1, r2 = f0 + sc * ahead, f1 + cc * ahead, f2 + tan_slope[i] * ahead
        rejoin[0, i], rejoin[1, i], rejoin[2, i] = r0, r1, r2
        l0, l1, l2 = r0 - P[0, i], r1 - P[1, i], r2 - P[2, i]
        t = np.sqrt(l0 * l0 + l1 * l1 + l2 * l2) / fmax(speed, 1e-9)
        t1[i] = t
        den = fmax(t, 1e-9)
        u[0, i], u[1, i], u[2, i] = l0 / den, l1 / den, l2 / den
    return fr, foot, vp, rejoin, t1, u
