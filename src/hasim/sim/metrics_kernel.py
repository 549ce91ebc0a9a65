"""numba kernels of the per-step metrics (``kernels = "compiled"``; needs numba).

Imported only through :func:`hasim.kernels.import_kernels` when the compiled
path is asked for. The reference path is :mod:`hasim.sim.metrics` (numpy, cKDTree);
``tests/test_metrics_compiled.py`` checks that both give the same pairs and offsets.

* :func:`pairs_within` is :func:`hasim.geometry.pruning.pairs_within`: the active
  pairs (i < j) now horizontally closer than D and vertically closer than H (strict),
  by a sweep along the axis where the threshold (D, or H for z) is the smallest share
  of the spread (a pair in proximity is closer than D in x and in y, and than H in
  z), then the exact test of :func:`hasim.geometry.cylinder.los` with its arithmetic
  (``dx dx + dy dy < D D``); sorted by (w, i, j).
* :func:`track_distance_height` is the distance and height of
  :func:`hasim.sim.metrics.polyline_offsets`, with its arithmetic (2-term dot
  products, which numpy's einsum sums in the same order), the first closest segment
  on ties as ``argmin``.
"""

from __future__ import annotations

import numba
import numpy as np

from hasim.geometry.pruning_kernel import emit, pair_buffer, sorted_pairs
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["foot_distance_height", "pairs_within", "track_distance_height"]


@numba.njit(cache=True, nogil=True)
def _sweep(pos: FloatArray, active: BoolArray, d: float, h: float, out: IntArray) -> int:
    """Write the pairs of :func:`pairs_within` into ``out`` (3, cap); their count, or
    -1 when they do not fit (the caller retries with more room)."""
    n_w = active.shape[0]
    k = 0
    dd = d * d
    for w in range(n_w):
        ids = np.flatnonzero(active[w])
        m = ids.size
        if m < 2:
            continue
        xyz = np.empty((m, 3))
        for a in range(m):
            xyz[a] = pos[w, ids[a]]
        # sweep along the axis whose threshold is the smallest share of its spread
        ax, best = 0, np.inf
        for q in range(3):
            spread = xyz[:, q].max() - xyz[:, q].min()
            share = (h if q == 2 else d) / max(spread, 1e-300)
            if share < best:
                ax, best = q, share
        thr = h if ax == 2 else d
        order = np.argsort(xyz[:, ax], kind="mergesort")
        key_c = xyz[order, ax].copy()
        x, y, z = xyz[order, 0].copy(), xyz[order, 1].copy(), xyz[order, 2].copy()
        sid = ids[order]
        for s in range(m):
            cs, xs, ys, zs = key_c[s], x[s], y[s], z[s]
            for u in range(s + 1, m):
                if key_c[u] - cs >= thr:
                    break
                # the test is symmetric: (-r)^2 == r^2 and |-dz| == |dz| exactly
                rx, ry, rz = x[u] - xs, y[u] - ys, z[u] - zs
                if rx * rx + ry * ry < dd and abs(rz) < h:
                    k = emit(out, k, w, sid[s], sid[u])
                    if k < 0:
                        return -1
    return k


@numba.njit(cache=True, nogil=True)
def pairs_within(
    pos: FloatArray, active: BoolArray, d: float, h: float
) -> tuple[IntArray, IntArray, IntArray]:
    """(w, i, j) of the active pairs with ``dx^2 + dy^2 < d^2`` and ``|dz| < h``, sorted."""
    n = active.shape[1]
    out = pair_buffer(active.size, 0)
    k = _sweep(pos, active, d, h, out)
    while k < 0:
        out = pair_buffer(active.size, out.shape[1])
        k = _sweep(pos, active, d, h, out)
    return sorted_pairs(out, k, n)


@numba.njit(cache=True, nogil=True)
def foot_distance_height(px: float, py: float, verts: FloatArray) -> tuple[float, float]:
    """Horizontal distance (m) from (px, py) to the polyline ``verts`` (K+1, 3) and the
    height of its foot (m), with :func:`hasim.geometry.track.track_offsets`' arithmetic."""
    best, z_best = np.inf, 0.0
    for s in range(verts.shape[0] - 1):
        ax, ay, az = verts[s, 0], verts[s, 1], verts[s, 2]
        bx, by, bz = verts[s + 1, 0], verts[s + 1, 1], verts[s + 1, 2]
        abx, aby = bx - ax, by - ay
        len2 = abx * abx + aby * aby
        apx, apy = px - ax, py - ay
        u = (apx * abx + apy * aby) / (len2 if len2 > 0 else 1.0)
        if not len2 > 0:
            u = 0.0
        u = min(max(u, 0.0), 1.0)
        fx, fy = ax + abx * u, ay + aby * u
        dx, dy = px - fx, py - fy
        dseg = np.sqrt(dx * dx + dy * dy)
        if dseg < best or s == 0:
            best = dseg
            z_best = az + u * (bz - az)
    return best, z_best


@numba.njit(cache=True, nogil=True)
def track_distance_height(p: FloatArray, verts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(W, N) horizontal distance (m) to the polyline and height above its foot (m).

    ``p`` (W, N, 3), ``verts`` (W, N, K+1, 3).
    """
    n_w, n = p.shape[0], p.shape[1]
    dist = np.empty((n_w, n))
    height = np.empty((n_w, n))
    for w in range(n_w):
        for a in range(n):
            best, z_best = foot_distance_height(p[w, a, 0], p[w, a, 1], verts[w, a])
            dist[w, a] = best
            height[w, a] = p[w, a, 2] - z_best
    return dist, height
