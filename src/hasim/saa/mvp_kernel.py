"""numba kernels of :meth:`hasim.saa.mvp.MVP.resolve` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. MVP's arithmetic is
split where it calls ``arcsin``, whose numba version rounds differently from numpy's
on about 9% of arguments (docs/benchmarks.md, "Kernels"): :func:`mvp_pre` computes
everything up to the two arcsin arguments of the tangent correction, numpy takes the
arcsines, :func:`mvp_post` the rest. Each repeats :meth:`hasim.saa.mvp.MVP.delta_v`
operation by operation (the sphere entry of :func:`hasim.saa.scan_kernel.sphere1`,
2-term horizontal dot products, ``np.cross`` with ``z = (0, 0, 1)`` written out with
its multiplications by 0 and 1, 3-term dot products in einsum order, ``v_own + 0.0``
where not in conflict), so ``tests/test_saa_compiled.py`` finds the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.cpa import V_EPS
from hasim.kernel_ops import fmax
from hasim.saa.base import PAR_EPS
from hasim.saa.scan_kernel import dot3, sphere1
from hasim.types import FloatArray

__all__ = ["mvp_post", "mvp_pre", "right_unit"]

_V_EPS2: float = V_EPS * V_EPS


@numba.njit(cache=True, nogil=True)
def right_unit(
    rx: float, ry: float, rz: float, wx: float, wy: float, wz: float
) -> tuple[float, float, float]:
    """:func:`hasim.saa.base._right_unit` of one row (``np.cross`` with ``z^`` written
    out, its multiplications by 0 and 1 included)."""
    ax, ay, az = ry * 1.0 - rz * 0.0, rz * 0.0 - rx * 1.0, rx * 0.0 - ry * 0.0
    bx, by, bz = wy * 1.0 - wz * 0.0, wz * 0.0 - wx * 1.0, wx * 0.0 - wy * 0.0
    na = np.sqrt(dot3(ax, ay, az, ax, ay, az))
    nb = np.sqrt(dot3(bx, by, bz, bx, by, bz))
    if na > PAR_EPS * np.sqrt(dot3(rx, ry, rz, rx, ry, rz)):
        return ax / na, ay / na, az / na
    if nb > PAR_EPS * np.sqrt(dot3(wx, wy, wz, wx, wy, wz)):
        return bx / nb, by / nb, bz / nb
    return 1.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def mvp_pre(
    r: FloatArray, v_own: FloatArray, v_int: FloatArray, radius: float, min_miss: float
) -> tuple[FloatArray, FloatArray]:
    """Per row: ``pre`` (M, 10) = (t_in, t_out, hit, t_h, d_x, d_y, d_z, d_hx, d_hy,
    dh) and ``args`` (2, M), the arcsin arguments ``R / |r_h|`` and ``|d_h| / |r_h|``
    where the tangent correction applies (``graze``), else 0."""
    m = r.shape[0]
    pre = np.empty((m, 10))
    args = np.empty((2, m))
    for p in range(m):
        rx, ry, rz = r[p, 0], r[p, 1], r[p, 2]
        vx = v_int[p, 0] - v_own[p, 0]
        vy = v_int[p, 1] - v_own[p, 1]
        vz = v_int[p, 2] - v_own[p, 2]
        _, hit, t_in, t_out, _ = sphere1(rx, ry, rz, vx, vy, vz, radius)
        vv = vx * vx + vy * vy
        rv = rx * vx + ry * vy
        t_h = -rv / vv if vv > _V_EPS2 else 0.0
        dx, dy, dz = rx + vx * t_h, ry + vy * t_h, rz + vz * t_h
        dh = np.hypot(dx, dy)
        dist_h = np.hypot(rx, ry)
        dhx, dhy = dx, dy
        if dh <= min_miss:
            ux, uy, _ = right_unit(rx, ry, rz, -vx, -vy, -vz)
            dhx, dhy, dh = min_miss * -ux, min_miss * -uy, min_miss  # left of r
        graze = radius < dist_h and dh < dist_h
        safe = dist_h if graze else 1.0
        args[0, p] = radius / safe if graze else 0.0
        args[1, p] = dh / safe if graze else 0.0
        pre[p, 0], pre[p, 1], pre[p, 2], pre[p, 3] = t_in, t_out, 1.0 if hit else 0.0, t_h
        pre[p, 4], pre[p, 5], pre[p, 6] = dx, dy, dz
        pre[p, 7], pre[p, 8], pre[p, 9] = dhx, dhy, dh
    return pre, args


@numba.njit(cache=True, nogil=True)
def mvp_post(
    r: FloatArray,
    v_own: FloatArray,
    v_int: FloatArray,
    radius: float,
    pre: FloatArray,
    graze_ang: FloatArray,
    lookahead_s: float,
    t_min_s: float,
    vertical: bool,
) -> FloatArray:
    """The commanded velocity ``v_own + dv`` (M, 3) from :func:`mvp_pre`'s rows and
    the arcsin difference ``graze_ang`` (M,)."""
    m = r.shape[0]
    out = np.empty((m, 3))
    for p in range(m):
        t_in, t_out, hit, t_h = pre[p, 0], pre[p, 1], pre[p, 2] > 0.0, pre[p, 3]
        dhx, dhy, dh = pre[p, 7], pre[p, 8], pre[p, 9]
        dist_h = np.hypot(r[p, 0], r[p, 1])
        graze = radius < dist_h and dh < dist_h
        i_h = radius - np.hypot(pre[p, 4], pre[p, 5])  # the uncorrected |d_h|
        erratum = np.cos(graze_ang[p])
        mag_h = radius / (erratum if graze else 1.0) - dh if graze else i_h
        tt = fmax(abs(t_h), t_min_s)
        q = -(mag_h / (tt * dh))
        dvx, dvy = q * dhx, q * dhy
        dvz = 0.0
        if vertical:
            dz = r[p, 2]
            vz = v_int[p, 2] - v_own[p, 2]
            t_los = fmax(t_in, 0.0)
            movz = abs(vz) > V_EPS
            i_v = radius if movz else radius - abs(dz)
            t_sol = abs(dz) / abs(vz) if movz else t_los
            late = t_sol > lookahead_s
            t_sol = fmax(t_los if late else t_sol, t_min_s)
            if late:
                i_v = radius
            size = i_v / t_sol
            blue = np.sign(vz) if movz else -1.0
            away_now = -np.sign(dz) if dz != 0.0 else blue
            sgn = -np.sign(pre[p, 6]) if pre[p, 6] != 0.0 else away_now
            dvz = size * sgn
        if not (hit and t_out > 0.0):
            dvx, dvy, dvz = 0.0, 0.0, 0.0
        out[p, 0] = v_own[p, 0] + dvx
        out[p, 1] = v_own[p, 1] + dvy
        out[p, 2] = v_own[p, 2] + dvz
    return out
