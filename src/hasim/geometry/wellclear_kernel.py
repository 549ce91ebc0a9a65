"""numba kernels of :func:`hasim.geometry.wellclear.wcv_interval` and
:func:`~hasim.geometry.wellclear.wcv` (``compiled=True``).

Imported only through :func:`hasim.kernels.import_kernels`. Well clear needs square
roots and divisions only, so each pair is one loop iteration repeating the
reference's arithmetic in its order (2-term dot products as numpy's einsum sums
them, ``np.where`` branches as ``if``, IEEE division as numpy's:
``error_model="numpy"``). ``tests/test_wellclear.py`` checks the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.wellclear import _STILL_MPS
from hasim.kernel_ops import fmax, fmin
from hasim.types import BoolArray, FloatArray

__all__ = ["wcv_intervals", "wcv_now"]

_STILL: float = _STILL_MPS
_STILL2: float = _STILL_MPS * _STILL_MPS  # as the reference squares it


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _interval(
    sx: float, sy: float, sz: float, vx: float, vy: float, vz: float,
    dthr: float, zthr: float, tthr: float, tcoa: float, la: float,
) -> tuple[float, float]:  # fmt: skip
    """One pair's :func:`hasim.geometry.wellclear.wcv_interval`."""
    d2 = dthr * dthr
    ss, sv, vv = sx * sx + sy * sy, sx * vx + sy * vy, vx * vx + vy * vy
    cross = sx * vy - sy * vx
    moving = vv > _STILL2
    # horizontal_exit_time
    delta = dthr * dthr * vv - cross * cross
    if moving:
        exit_t = (-sv + np.sqrt(fmax(delta, 0.0))) / vv if delta >= 0.0 else -np.inf
    else:
        exit_t = np.inf if ss <= dthr * dthr else -np.inf
    b = 2.0 * sv + tthr * vv
    c = ss + tthr * sv - d2
    disc = b * b - 4.0 * vv * c
    ok = sv < 0.0 and disc >= 0.0 and d2 * vv - cross * cross >= 0.0 and moving
    root = (-b - np.sqrt(fmax(disc, 0.0))) / (2.0 * (vv if moving else 1.0))
    inside = ss <= d2
    hi = 0.0 if inside else (fmax(root, 0.0) if ok else np.inf)
    ho = exit_t if (inside or ok) else -np.inf
    # _vertical_interval
    if abs(vz) <= _STILL:
        near = abs(sz) <= zthr
        vi, vo = (-np.inf, np.inf) if near else (np.inf, -np.inf)
    else:
        tca = -sz / vz
        half = zthr / abs(vz)
        vi, vo = tca - fmax(half, tcoa), tca + half
    t_in = fmax(fmax(hi, vi), 0.0)
    t_out = fmin(fmin(ho, vo), la)
    if not t_in < t_out:
        return la, 0.0
    return t_in, t_out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def wcv_intervals(s: FloatArray, v: FloatArray, vols: FloatArray, la: float) -> FloatArray:
    """(L, 2, P) (t_in, t_out) of every pair (s, v (P, 3)) for every volume ``vols``
    (L, 4) = (DTHR, ZTHR, TTHR, TCOA) within the look-ahead ``la``."""
    n_l, m = vols.shape[0], s.shape[0]
    out = np.empty((n_l, 2, m))
    for k in range(n_l):
        dthr, zthr, tthr, tcoa = vols[k, 0], vols[k, 1], vols[k, 2], vols[k, 3]
        for p in range(m):
            out[k, 0, p], out[k, 1, p] = _interval(
                s[p, 0], s[p, 1], s[p, 2], v[p, 0], v[p, 1], v[p, 2],
                dthr, zthr, tthr, tcoa, la,
            )  # fmt: skip
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def wcv_now(s: FloatArray, v: FloatArray, vol: FloatArray) -> BoolArray:
    """(P,) :func:`hasim.geometry.wellclear.wcv` of every pair; ``vol`` = (DTHR, ZTHR,
    TTHR, TCOA)."""
    dthr, zthr, tthr, tcoa = vol[0], vol[1], vol[2], vol[3]
    d2 = dthr * dthr
    m = s.shape[0]
    out = np.empty(m, np.bool_)
    for p in range(m):
        sx, sy, sz, vx, vy, vz = s[p, 0], s[p, 1], s[p, 2], v[p, 0], v[p, 1], v[p, 2]
        vv, sv, ss = vx * vx + vy * vy, sx * vx + sy * vy, sx * sx + sy * sy
        t = -sv / vv if vv > 0.0 else 0.0
        mx, my = sx + vx * t, sy + vy * t
        tm = (dthr * dthr - ss) / sv if sv < 0.0 else -1.0
        horiz = ss <= d2 or (mx * mx + my * my <= d2 and tm >= 0.0 and tm <= tthr)
        t_coa = -sz / vz if sz * vz < 0.0 else -1.0
        vert = abs(sz) <= zthr or (t_coa >= 0.0 and t_coa <= tcoa)
        out[p] = horiz and vert
    return out
