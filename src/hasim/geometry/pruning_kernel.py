"""numba kernel of :func:`hasim.geometry.pruning.candidate_pairs` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. The reference returns
exactly the active pairs of a world whose inflated swept boxes overlap (closed
intervals) on all three axes (its grid and sweep find them all and keep each once,
module docstring of :mod:`hasim.geometry.pruning`). This kernel builds the same boxes
with the same arithmetic (``_swept_boxes``: the slack uses the largest box coordinate
of the whole batch), finds the same overlaps by a sort-and-sweep per world along that
world's most selective axis, and sorts them by (w, i, j): the same arrays
(``tests/test_pruning.py`` drives both on seeded and hypothesis traffic).
"""

from __future__ import annotations

import numba
import numpy as np

from hasim.geometry.pruning import _MAG_SLACK, _REL_SLACK
from hasim.kernel_ops import fmax, fmin
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "box_overlaps",
    "candidate_pairs",
    "emit",
    "pair_buffer",
    "sorted_pairs",
    "sweep_axis",
    "sweep_order",
]


@numba.njit(cache=True, nogil=True)
def sweep_axis(lo: FloatArray, hi: FloatArray, m: int) -> int:
    """The most selective axis of the first m boxes: smallest mean length over spread."""
    best, best_sel = 0, np.inf
    for ax in range(3):
        length, b_lo, b_hi = 0.0, np.inf, -np.inf
        for a in range(m):
            length += hi[a, ax] - lo[a, ax]
            b_lo = min(b_lo, lo[a, ax])
            b_hi = max(b_hi, hi[a, ax])
        sel = (length / m) / max(b_hi - b_lo, 1e-300)
        if sel < best_sel:
            best, best_sel = ax, sel
    return best


@numba.njit(cache=True, nogil=True)
def sweep_order(lo: FloatArray, hi: FloatArray, m: int) -> tuple[IntArray, FloatArray]:
    """The first m boxes sorted (stably) by their lower bound on the most selective axis
    :func:`sweep_axis`: the order, and the boxes in it as contiguous rows (lo, hi) x
    (sweep axis, next axis, the one after), for a sweep that reads them in sequence."""
    ax = sweep_axis(lo, hi, m)
    b, c = (ax + 1) % 3, (ax + 2) % 3
    order = np.argsort(lo[:m, ax], kind="mergesort")
    sb = np.empty((m, 6))
    for s in range(m):
        q = order[s]
        sb[s, 0], sb[s, 1], sb[s, 2] = lo[q, ax], lo[q, b], lo[q, c]
        sb[s, 3], sb[s, 4], sb[s, 5] = hi[q, ax], hi[q, b], hi[q, c]
    return order, sb


@numba.njit(cache=True, nogil=True)
def _boxes(
    pos: FloatArray, vel: FloatArray, active: BoolArray, half_in: FloatArray, t: float
) -> tuple[FloatArray, FloatArray]:
    """(W, N, 3) inflated boxes of the active aircraft (others untouched)."""
    n_w, n = active.shape
    lo, hi = np.empty((n_w, n, 3)), np.empty((n_w, n, 3))
    mag = 0.0
    for w in range(n_w):
        for a in range(n):
            if not active[w, a]:
                continue
            for q in range(3):
                p1 = pos[w, a, q] + vel[w, a, q] * t
                lo[w, a, q] = fmin(pos[w, a, q], p1)
                hi[w, a, q] = fmax(pos[w, a, q], p1)
                mag = max(mag, abs(lo[w, a, q]), abs(hi[w, a, q]))
    half = np.empty(3)
    for q in range(3):
        half[q] = half_in[q] + _MAG_SLACK * mag
    for w in range(n_w):
        for a in range(n):
            if active[w, a]:
                for q in range(3):
                    lo[w, a, q] -= half[q]
                    hi[w, a, q] += half[q]
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _overlaps_into(sb: FloatArray, order: IntArray, m: int, out: IntArray) -> int:
    """Write the overlapping pairs of :func:`box_overlaps` into ``out`` (3, cap) as
    (0, a, b); their count, or -1 when ``out`` is full."""
    k = 0
    for s in range(m):
        top, l1, l2, h1, h2 = sb[s, 3], sb[s, 1], sb[s, 2], sb[s, 4], sb[s, 5]
        for u in range(s + 1, m):
            if sb[u, 0] > top:
                break
            if l1 <= sb[u, 4] and sb[u, 1] <= h1 and l2 <= sb[u, 5] and sb[u, 2] <= h2:
                k = emit(out, k, 0, order[s], order[u])
                if k < 0:
                    return -1
    return k


@numba.njit(cache=True, nogil=True)
def box_overlaps(lo: FloatArray, hi: FloatArray, m: int) -> tuple[IntArray, IntArray]:
    """The pairs (a, b), a < b, of the first m boxes (rows of ``lo``, ``hi``) whose closed
    intervals overlap on all three axes: a sort-and-sweep along the most selective axis
    (:func:`sweep_order`), the other two tested. Shared by the candidate pairs here and
    the SAA scan (:func:`hasim.saa.scan_kernel.scan`)."""
    order, sb = sweep_order(lo, hi, m)
    out = pair_buffer(m, 0)
    k = _overlaps_into(sb, order, m, out)
    while k < 0:
        out = pair_buffer(m, out.shape[1])
        k = _overlaps_into(sb, order, m, out)
    return out[1, :k], out[2, :k]


@numba.njit(cache=True, nogil=True)
def candidate_pairs(
    pos: FloatArray, vel: FloatArray, active: BoolArray, d: float, h: float, lookahead_s: float
) -> tuple[IntArray, IntArray, IntArray]:
    """(w, i, j) of :func:`hasim.geometry.pruning.candidate_pairs`, i < j, sorted."""
    n = active.shape[1]
    c = 0.5 * (1.0 + _REL_SLACK)
    half = np.array([d * c, d * c, h * c])
    lo, hi = _boxes(pos, vel, active, half, lookahead_s)
    per_world = []
    total = 0
    for w in range(active.shape[0]):
        ids = np.flatnonzero(active[w])
        m = ids.size
        if m < 2:
            continue
        blo, bhi = np.empty((m, 3)), np.empty((m, 3))
        for s in range(m):
            blo[s], bhi[s] = lo[w, ids[s]], hi[w, ids[s]]
        a, b = box_overlaps(blo, bhi, m)
        per_world.append((w, ids[a], ids[b]))  # ids ascend, so i < j
        total += a.size
    out = np.empty((3, total), np.int64)
    k = 0
    for w, i, j in per_world:
        out[0, k : k + i.size] = w
        out[1, k : k + i.size] = i
        out[2, k : k + i.size] = j
        k += i.size
    return sorted_pairs(out, k, n)


@numba.njit(cache=True, nogil=True)
def pair_buffer(n_slots: int, full: int) -> IntArray:
    """Room for the pairs of a sweep over ``n_slots`` aircraft slots: first
    ``max(1024, 8 n_slots)`` columns, then four times the ``full`` one."""
    return np.empty((3, 4 * full if full else max(1024, 8 * n_slots)), np.int64)


@numba.njit(cache=True, nogil=True)
def emit(out: IntArray, k: int, w: int, a: int, b: int) -> int:
    """Write the pair (w, min(a, b), max(a, b)) at column ``k`` of ``out`` (3, cap):
    the next column, or -1 when ``out`` is full."""
    if k == out.shape[1]:
        return -1
    out[0, k], out[1, k], out[2, k] = w, min(a, b), max(a, b)
    return k + 1


@numba.njit(cache=True, nogil=True)
def sorted_pairs(out: IntArray, k: int, n: int) -> tuple[IntArray, IntArray, IntArray]:
    """The first ``k`` pairs (w, i, j) of ``out`` (3, cap), sorted by (w, i, j)."""
    key = (out[0, :k] * n + out[1, :k]) * n + out[2, :k]
    o = np.argsort(key, kind="mergesort")
    return out[0, :k][o], out[1, :k][o], out[2, :k][o]
