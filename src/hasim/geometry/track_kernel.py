"""numba kernel of :func:`hasim.geometry.track.track_offsets` (``compiled=True``).

Imported only through :func:`hasim.kernels.import_kernels`. :func:`track_parts` does,
per point, what the reference does with (..., K) arrays: every segment's foot (2-term
dot products, numpy's einsum order for two terms), the first closest segment
(``argmin``), the along-path distance (``cumsum``'s sequential sums) and the
segment's direction; the two ``arctan2`` of the course and the slope are left to
numpy, whose arctan2 rounds differently from numba's (docs/benchmarks.md,
"Kernels"). ``tests/test_observation.py`` checks the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.kernel_ops import fclip
from hasim.types import BoolArray, FloatArray

__all__ = ["track_parts"]


@numba.njit(cache=True, nogil=True)
def track_parts(p: FloatArray, verts: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Points ``p`` (M, 3), polylines ``verts`` (M, K+1, 3): ``out`` (8, M) = (distance,
    progress, height, cross, e_x, e_y, segment climb, safe length) of the foot segment
    and ``real`` (M,), whether that segment has a horizontal length."""
    m, n_seg = p.shape[0], verts.shape[1] - 1
    out = np.empty((8, m))
    real = np.empty(m, np.bool_)
    for q in range(m):
        px, py = p[q, 0], p[q, 1]
        best, k, u_k, cum, cum_k = np.inf, 0, 0.0, 0.0, 0.0
        for s in range(n_seg):
            abx = verts[q, s + 1, 0] - verts[q, s, 0]
            aby = verts[q, s + 1, 1] - verts[q, s, 1]
            len2 = abx * abx + aby * aby
            apx, apy = px - verts[q, s, 0], py - verts[q, s, 1]
            u = (apx * abx + apy * aby) / (len2 if len2 > 0 else 1.0)
            if not len2 > 0:
                u = 0.0
            u = fclip(u, 0.0, 1.0)
            dx = px - (verts[q, s, 0] + abx * u)
            dy = py - (verts[q, s, 1] + aby * u)
            d = np.sqrt(dx * dx + dy * dy)
            if d < best or s == 0:
                best, k, u_k, cum_k = d, s, u, cum
            cum = cum + np.sqrt(len2)
        abx = verts[q, k + 1, 0] - verts[q, k, 0]
        aby = verts[q, k + 1, 1] - verts[q, k, 1]
        length = np.sqrt(abx * abx + aby * aby)
        is_real = length > 0
        safe = length if is_real else 1.0
        ex, ey = abx / safe, aby / safe
        apx, apy = px - verts[q, k, 0], py - verts[q, k, 1]
        za, zb = verts[q, k, 2], verts[q, k + 1, 2]
        out[0, q] = best
        out[1, q] = cum_k + u_k * length
        out[2, q] = p[q, 2] - (za + u_k * (zb - za))
        out[3, q] = apx * ey - apy * ex if is_real else best
        out[4, q], out[5, q], out[6, q], out[7, q] = ex, ey, zb - za, safe
        real[q] = is_real
    return out, real
