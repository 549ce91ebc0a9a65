"""numba kernels of :meth:`hasim.saa.fasano.Fasano.resolve` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. SAA1 measures two angles
with ``arctan2``, whose numba version rounds differently from numpy's
(docs/benchmarks.md, "Kernels"): :func:`fasano_pre` computes their arguments, numpy
the angles, :func:`fasano_post` the rest, each repeating the reference operation by
operation (3-term dot products and norms in einsum order,
:func:`hasim.saa.mvp_kernel.right_unit` for the head-on fallback, sine and cosine,
which agree with numpy's). ``tests/test_saa_compiled.py`` checks the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.cpa import V_EPS
from hasim.kernel_ops import fmax
from hasim.saa.base import PAR_EPS, R_EPS
from hasim.saa.mvp_kernel import right_unit
from hasim.saa.scan_kernel import dot3
from hasim.types import FloatArray

__all__ = ["fasano_post", "fasano_pre"]


@numba.njit(cache=True, nogil=True)
def _frame(
    r: FloatArray, v_own: FloatArray, v_int: FloatArray, p: int
) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """Row p: v_rel (3), |r|, |v_rel|, r^ (3), ``v_rel . r^`` and the norm of the
    part of v_rel across r^."""
    vx, vy, vz = v_own[p, 0] - v_int[p, 0], v_own[p, 1] - v_int[p, 1], v_own[p, 2] - v_int[p, 2]
    rx, ry, rz = r[p, 0], r[p, 1], r[p, 2]
    rn = np.sqrt(dot3(rx, ry, rz, rx, ry, rz))
    vn = np.sqrt(dot3(vx, vy, vz, vx, vy, vz))
    d = rn if rn > R_EPS else 1.0
    hx, hy, hz = rx / d, ry / d, rz / d
    along = dot3(vx, vy, vz, hx, hy, hz)
    px, py, pz = vx - along * hx, vy - along * hy, vz - along * hz
    pn = np.sqrt(dot3(px, py, pz, px, py, pz))
    return vx, vy, vz, rn, vn, hx, hy, hz, along, pn


@numba.njit(cache=True, nogil=True)
def fasano_pre(r: FloatArray, v_own: FloatArray, v_int: FloatArray) -> FloatArray:
    """(3, M): ``|v_rel x r^|`` and ``v_rel . r^`` (the arguments of zeta) and ``|r|``."""
    m = r.shape[0]
    out = np.empty((3, m))
    for p in range(m):
        f = _frame(r, v_own, v_int, p)
        out[0, p], out[1, p], out[2, p] = f[9], f[8], f[3]
    return out


@numba.njit(cache=True, nogil=True)
def fasano_post(
    r: FloatArray,
    v_own: FloatArray,
    v_int: FloatArray,
    zeta: FloatArray,
    eta: FloatArray,
) -> FloatArray:
    """The commanded velocity (M, 3) from the angles zeta (the relative velocity's to
    the line of sight) and eta (the cone's half angle), both from numpy's arctan2."""
    m = r.shape[0]
    out = np.empty((m, 3))
    for p in range(m):
        vx, vy, vz, rn, vn, hx, hy, hz, along, pn = _frame(r, v_own, v_int, p)
        if not (vn > V_EPS and rn > R_EPS and zeta[p] < eta[p]):
            out[p, 0], out[p, 1], out[p, 2] = v_own[p, 0], v_own[p, 1], v_own[p, 2]
            continue
        if pn <= PAR_EPS * vn:
            wx, wy, wz = right_unit(r[p, 0], r[p, 1], r[p, 2], vx, vy, vz)
        else:
            wx, wy, wz = (vx - along * hx) / pn, (vy - along * hy) / pn, (vz - along * hz) / pn
        c = dot3(wx, wy, wz, hx, hy, hz)
        wx, wy, wz = wx - c * hx, wy - c * hy, wz - c * hz
        nw = fmax(np.sqrt(dot3(wx, wy, wz, wx, wy, wz)), 1e-300)
        wx, wy, wz = wx / nw, wy / nw, wz / nw
        ce, se = np.cos(eta[p]), np.sin(eta[p])
        ux, uy, uz = ce * hx + se * wx, ce * hy + se * wy, ce * hz + se * wz
        q = dot3(vx, vy, vz, ux, uy, uz)
        out[p, 0] = q * ux + v_int[p, 0]
        out[p, 1] = q * uy + v_int[p, 1]
        out[p, 2] = q * uz + v_int[p, 2]
    return out
