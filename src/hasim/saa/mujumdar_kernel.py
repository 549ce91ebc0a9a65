"""numba kernel of :meth:`hasim.saa.mujumdar.Mujumdar.resolve` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. SAA2 needs no
transcendental function, so one loop does a row's aim direction and its speed rule
("relative": the larger root of the speed condition, written without cancellation;
"absolute": the own speed along the aim), repeating the reference operation by
operation (3-term dot products and norms in einsum order, the metric
``(1, 1, 1 / z_scale)`` applied as the reference multiplies by it,
:func:`hasim.saa.mvp_kernel.right_unit` for the head-on fallback). IEEE division
(``error_model="numpy"``) as in numpy. ``tests/test_saa_compiled.py`` checks the same
bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.cpa import V_EPS
from hasim.kernel_ops import fmax
from hasim.saa.base import PAR_EPS
from hasim.saa.mvp_kernel import right_unit
from hasim.saa.scan_kernel import dot3
from hasim.types import FloatArray

__all__ = ["mujumdar"]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def mujumdar(
    r: FloatArray,
    v_own: FloatArray,
    v_int: FloatArray,
    radius: float,
    speed: FloatArray,
    inv_z: float,
    absolute: bool,
) -> FloatArray:
    """The commanded velocity (M, 3), sphere space; ``inv_z`` = ``1 / z_scale``."""
    m = r.shape[0]
    out = np.empty((m, 3))
    for p in range(m):
        rx, ry, rz = r[p, 0], r[p, 1], r[p, 2]
        wx, wy, wz = v_int[p, 0], v_int[p, 1], v_int[p, 2]
        vx, vy, vz = v_own[p, 0] - wx, v_own[p, 1] - wy, v_own[p, 2] - wz
        vn = np.sqrt(dot3(vx, vy, vz, vx, vy, vz))
        moving = vn > V_EPS
        d = vn if moving else 1.0
        hx, hy, hz = vx / d, vy / d, vz / d
        s = dot3(rx, ry, rz, hx, hy, hz)
        mx, my, mz = rx - s * hx, ry - s * hy, rz - s * hz
        rm_n = np.sqrt(dot3(mx, my, mz, mx, my, mz))
        head_on = rm_n <= PAR_EPS * (np.sqrt(dot3(rx, ry, rz, rx, ry, rz)) + radius)
        if head_on:
            ux, uy, uz = right_unit(rx, ry, rz, vx, vy, vz)
            ux, uy, uz, miss = -ux, -uy, -uz, 0.0
        else:
            ux, uy, uz, miss = mx / rm_n, my / rm_n, mz / rm_n, rm_n
        k = radius - miss
        ax, ay, az = s * hx - k * ux, s * hy - k * uy, s * hz - k * uz
        an = np.sqrt(dot3(ax, ay, az, ax, ay, az))
        ok = an > 0.0
        if ok:
            gx, gy, gz = ax / an, ay / an, az / an
        elif moving:
            gx, gy, gz = hx, hy, hz
        else:
            gx, gy, gz = 1.0, 0.0, 0.0
        if not (moving and s > 0.0 and miss < radius and ok):
            out[p, 0], out[p, 1], out[p, 2] = v_own[p, 0], v_own[p, 1], v_own[p, 2]
            continue
        sp = speed[p]
        mgx, mgy, mgz = gx * 1.0, gy * 1.0, gz * inv_z
        if absolute:
            n = np.sqrt(dot3(mgx, mgy, mgz, mgx, mgy, mgz))
            out[p, 0], out[p, 1], out[p, 2] = sp * gx / n, sp * gy / n, sp * gz / n
            continue
        mwx, mwy, mwz = wx * 1.0, wy * 1.0, wz * inv_z
        a = dot3(mgx, mgy, mgz, mgx, mgy, mgz)
        b = dot3(mwx, mwy, mwz, mgx, mgy, mgz)
        c = dot3(mwx, mwy, mwz, mwx, mwy, mwz) - sp * sp
        disc = b * b - a * c
        sq = np.sqrt(fmax(disc, 0.0))
        big = -c / (b + sq) if (b > 0.0 and disc >= 0.0) else (sq - b) / a
        lam = big if (disc >= 0.0 and big >= 0.0) else fmax(0.0, -b / a)
        out[p, 0], out[p, 1], out[p, 2] = wx + lam * gx, wy + lam * gy, wz + lam * gz
    return out
