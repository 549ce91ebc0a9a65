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

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.pruning import _MAG_SLACK, _REL_SLACK
from hasim.kernel_ops import fmax, fmin
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "box_overlaps",
    "candidate_pairs",
    "pair_slots",
    "room",
    "sorted_pairs",
    "sweep_axis",
    "sweep_order",
    "sweep_overlaps",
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
def pair_slots(m: int) -> tuple[IntArray, IntArray]:
    """Two empty buffers for the pair positions of a sweep over m aircraft."""
    cap = max(1024, 8 * m)
    return np.empty(cap, np.int64), np.empty(cap, np.int64)


@numba.njit(cache=True, nogil=True)
def room(out_s: IntArray, out_u: IntArray, k: int, need: int) -> tuple[IntArray, IntArray]:
    """The two buffers grown (their first ``k`` slots kept) to twice their size, or to
    ``k + need`` if that is more. The sweeps call it when fewer than ``need`` slots
    are left after ``k`` (the check stays in their loop: a call per row costs)."""
    cap = max(2 * out_s.size, k + need)
    a, b = np.empty(cap, np.int64), np.empty(cap, np.int64)
    a[:k], b[:k] = out_s[:k], out_u[:k]
    return a, b


@numba.njit(cache=True, nogil=True)
def sweep_overlaps(sb: FloatArray, m: int) -> tuple[IntArray, IntArray, int]:
    """The sweep positions (s, u), s < u, of the overlapping boxes among the m sorted
    boxes ``sb`` of :func:`sweep_order`, in (s, u) order: ``(s, u, count)``.

    Every candidate within the sweep axis' reach is written and the count advanced by
    the other two axes' test, with no branch on its outcome (docs/benchmarks.md, "Large
    N"). Before each row the buffers are grown, if needed, to hold every box after it.
    """
    out_s, out_u = pair_slots(m)
    k = 0
    for s in range(m):
        if out_s.size - k < m - s:
            out_s, out_u = room(out_s, out_u, k, m - s)
        top, l1, l2, h1, h2 = sb[s, 3], sb[s, 1], sb[s, 2], sb[s, 4], sb[s, 5]
        for u in range(s + 1, m):
            if sb[u, 0] > top:
                break
            out_s[k], out_u[k] = s, u
            k += (l1 <= sb[u, 4]) & (sb[u, 1] <= h1) & (l2 <= sb[u, 5]) & (sb[u, 2] <= h2)
    return out_s, out_u, k


@numba.njit(cache=True, nogil=True)
def box_overlaps(lo: FloatArray, hi: FloatArray, m: int) -> tuple[IntArray, IntArray]:
    """The pairs (a, b), a < b, of the first m boxes (rows of ``lo``, ``hi``) whose closed
    intervals overlap on all three axes: a sort-and-sweep along the most selective axis
    (:func:`sweep_order`), the other two tested (:func:`sweep_overlaps`), in the sweep's
    order. Shared by the candidate pairs here and the SAA scan
    (:func:`hasim.saa.scan_kernel.scan`)."""
    order, sb = sweep_order(lo, hi, m)
    ss, uu, k = sweep_overlaps(sb, m)
    a, b = np.empty(k, np.int64), np.empty(k, np.int64)
    for q in range(k):
        x, y = order[ss[q]], order[uu[q]]
        a[q], b[q] = min(x, y), max(x, y)
    return a, b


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
def sorted_pairs(out: IntArray, k: int, n: int) -> tuple[IntArray, IntArray, IntArray]:
    """The first ``k`` pairs (w, i, j) of ``out`` (3, cap), sorted by (w, i, j)."""
    key = (out[0, :k] * n + out[1, :k]) * n + out[2, :k]
    o = np.argsort(key, kind="mergesort")
    return out[0, :k][o], out[1, :k][o], out[2, :k][o]
