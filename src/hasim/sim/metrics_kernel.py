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
* :func:`foot_distance_height` is one aircraft's distance and height of
  :func:`hasim.sim.metrics.polyline_offsets`, with its arithmetic (2-term dot
  products, which numpy's einsum sums in the same order), the first closest segment
  on ties as ``argmin``; :func:`fold_aircraft` folds it into the deviation integrals.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.pruning_kernel import pair_slots, room, sorted_pairs
from hasim.kernel_ops import fclip, fmin
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "fold_aircraft",
    "fold_pairs",
    "fold_step",
    "foot_distance_height",
    "pairs_within",
]


@numba.njit(cache=True, nogil=True)
def _world_pairs(xyz: FloatArray, ax: int, d: float, h: float) -> tuple[IntArray, IntArray, int]:
    """The sweep positions (s, u), s < u, of :func:`pairs_within`'s pairs among one
    world's m positions ``xyz`` (m, 3) sorted on the sweep axis ``ax``: ``(s, u,
    count)``. As :func:`hasim.geometry.pruning_kernel.sweep_overlaps`, every candidate
    within reach is written and the count advanced by the test."""
    m = xyz.shape[0]
    thr = h if ax == 2 else d
    dd = d * d
    out_s, out_u = pair_slots(m)
    k = 0
    for s in range(m):
        if out_s.size - k < m - s:
            out_s, out_u = room(out_s, out_u, k, m - s)
        cs, xs, ys, zs = xyz[s, ax], xyz[s, 0], xyz[s, 1], xyz[s, 2]
        for u in range(s + 1, m):
            if xyz[u, ax] - cs >= thr:
                break
            # the test is symmetric: (-r)^2 == r^2 and |-dz| == |dz| exactly
            rx, ry, rz = xyz[u, 0] - xs, xyz[u, 1] - ys, xyz[u, 2] - zs
            out_s[k], out_u[k] = s, u
            k += (rx * rx + ry * ry < dd) & (abs(rz) < h)
    return out_s, out_u, k


@numba.njit(cache=True, nogil=True)
def _sweep_axis(xyz: FloatArray, d: float, h: float) -> int:
    """The axis whose threshold (d, or h for z) is the smallest share of its spread."""
    ax, best = 0, np.inf
    for q in range(3):
        spread = xyz[:, q].max() - xyz[:, q].min()
        share = (h if q == 2 else d) / max(spread, 1e-300)
        if share < best:
            ax, best = q, share
    return ax


@numba.njit(cache=True, nogil=True)
def pairs_within(
    pos: FloatArray, active: BoolArray, d: float, h: float
) -> tuple[IntArray, IntArray, IntArray]:
    """(w, i, j) of the active pairs with ``dx^2 + dy^2 < d^2`` and ``|dz| < h``, sorted."""
    n_w, n = active.shape
    per_world = []
    total = 0
    for w in range(n_w):
        ids = np.flatnonzero(active[w])
        m = ids.size
        if m < 2:
            continue
        xyz = np.empty((m, 3))
        for a in range(m):
            xyz[a] = pos[w, ids[a]]
        ax = _sweep_axis(xyz, d, h)
        order = np.argsort(xyz[:, ax], kind="mergesort")
        sid = ids[order]
        ss, uu, k = _world_pairs(xyz[order], ax, d, h)
        per_world.append((w, sid, ss[:k], uu[:k]))
        total += k
    out = np.empty((3, total), np.int64)
    k = 0
    for w, sid, ss, uu in per_world:
        for q in range(ss.size):
            i, j = sid[ss[q]], sid[uu[q]]
            out[0, k], out[1, k], out[2, k] = w, min(i, j), max(i, j)
            k += 1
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
        u = fclip(u, 0.0, 1.0)
        fx, fy = ax + abx * u, ay + aby * u
        dx, dy = px - fx, py - fy
        dseg = np.sqrt(dx * dx + dy * dy)
        if dseg < best or s == 0:
            best = dseg
            z_best = az + u * (bz - az)
    return best, z_best


@numba.njit(cache=True, nogil=True)
def fold_aircraft(
    prev_pos: FloatArray,
    pos: FloatArray,
    moved: BoolArray,
    verts: FloatArray,
    dt: float,
    flown: FloatArray,
    active_time: FloatArray,
    dev_sum: FloatArray,
    vdev_sum: FloatArray,
) -> None:
    """The per-aircraft part of :meth:`hasim.sim.metrics.MetricsAccumulator.update`, in
    place: distance flown (``np.linalg.norm``'s ``(x + y) + z``), time active, and the
    time integrals of the horizontal and vertical distance to the plan
    (:func:`foot_distance_height`), for the aircraft that were active (``moved``)."""
    n_w, n = moved.shape
    for w in range(n_w):
        for a in range(n):
            if not moved[w, a]:
                continue
            dx = pos[w, a, 0] - prev_pos[w, a, 0]
            dy = pos[w, a, 1] - prev_pos[w, a, 1]
            dz = pos[w, a, 2] - prev_pos[w, a, 2]
            flown[w, a] += np.sqrt((dx * dx + dy * dy) + dz * dz)
            active_time[w, a] += dt
            dist, z_foot = foot_distance_height(pos[w, a, 0], pos[w, a, 1], verts[w, a])
            dev_sum[w, a] += dist * dt
            vdev_sum[w, a] += abs(pos[w, a, 2] - z_foot) * dt


@numba.njit(cache=True, nogil=True)
def _merge_table(
    keys: IntArray, table: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray]
) -> tuple[tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray], IntArray]:
    """The pair table (keys, min_h, min_v, los, nmac) with the sorted ``keys`` it lacks
    inserted in order (minima inf, counts 0), and the slot of every key in it."""
    t_keys, t_h, t_v, t_los, t_nmac = table
    t, m = t_keys.size, keys.size
    n_new, q = 0, 0
    for p in range(m):
        while q < t and t_keys[q] < keys[p]:
            q += 1
        if q == t or t_keys[q] != keys[p]:
            n_new += 1
    if n_new:
        size = t + n_new
        nk, nh, nv = np.empty(size, np.int64), np.empty(size), np.empty(size)
        nl, nn = np.empty(size, np.int64), np.empty(size, np.int64)
        q, o = 0, 0
        for p in range(m + 1):
            while q < t and (p == m or t_keys[q] < keys[p]):
                nk[o], nh[o], nv[o], nl[o], nn[o] = t_keys[q], t_h[q], t_v[q], t_los[q], t_nmac[q]
                q += 1
                o += 1
            if p < m and not (q < t and t_keys[q] == keys[p]):
                nk[o], nh[o], nv[o], nl[o], nn[o] = keys[p], np.inf, np.inf, 0, 0
                o += 1
        t_keys, t_h, t_v, t_los, t_nmac = nk, nh, nv, nl, nn
    slot = np.empty(m, np.int64)
    q = 0
    for p in range(m):
        while t_keys[q] < keys[p]:
            q += 1
        slot[p] = q
    return (t_keys, t_h, t_v, t_los, t_nmac), slot


@numba.njit(cache=True, nogil=True)
def _contains(sorted_keys: IntArray, q: int, key: int) -> tuple[bool, int]:
    """Whether ``key`` is in ``sorted_keys``, scanning on from ``q`` (keys ascend)."""
    while q < sorted_keys.size and sorted_keys[q] < key:
        q += 1
    return q < sorted_keys.size and sorted_keys[q] == key, q


@numba.njit(cache=True, nogil=True)
def fold_pairs(
    pos: FloatArray,
    active: BoolArray,
    kind: IntArray,
    lim: FloatArray,
    dt: float,
    table: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray],
    prev_los: IntArray,
    prev_nmac: IntArray,
    los_events: IntArray,
    nmac_events: IntArray,
    time_in_los: FloatArray,
) -> tuple[
    tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray], IntArray, IntArray, BoolArray
]:
    """:meth:`hasim.sim.metrics.MetricsAccumulator.update_pairs` of large worlds.

    The pairs within ``lim[0:2]`` (twice the LoS minima, :func:`pairs_within`) update
    the sorted pair table's minima; the pairs in LoS (``lim[2:4]``) and NMAC
    (``lim[4:6]``) count an event where they were not so at the previous instant
    (``prev_los``, ``prev_nmac``), by world and pair type (``kind_i + kind_j``), and
    add ``dt`` to the time in LoS in pair order (``np.add.at``'s order). Returns the
    table, this instant's LoS and NMAC keys and the (W, N) aircraft in LoS; the
    event arrays are updated in place.
    """
    n_w, n = active.shape
    pw, pi, pj = pairs_within(pos, active, lim[0], lim[1])
    m = pw.size
    keys = (pw * n + pi) * n + pj
    hh, vv = np.empty(m), np.empty(m)
    for p in range(m):
        w, i, j = pw[p], pi[p], pj[p]
        hh[p] = np.hypot(pos[w, j, 0] - pos[w, i, 0], pos[w, j, 1] - pos[w, i, 1])
        vv[p] = abs(pos[w, j, 2] - pos[w, i, 2])
    table, slot = _merge_table(keys, table)
    t_h, t_v, t_los, t_nmac = table[1], table[2], table[3], table[4]
    for p in range(m):
        t_h[slot[p]] = fmin(t_h[slot[p]], hh[p])
        t_v[slot[p]] = fmin(t_v[slot[p]], vv[p])
    los_keys, nmac_keys = np.empty(m, np.int64), np.empty(m, np.int64)
    n_los, n_nmac, ql, qn = 0, 0, 0, 0
    in_los = np.zeros((n_w, n), np.bool_)
    for p in range(m):
        if not (hh[p] < lim[2] and vv[p] < lim[3]):
            continue
        w, k = pw[p], keys[p]
        pt = kind[w, pi[p]] + kind[w, pj[p]]
        was, ql = _contains(prev_los, ql, k)
        if not was:
            los_events[w, pt] += 1
            t_los[slot[p]] += 1
        time_in_los[w, pt] += dt
        if hh[p] < lim[4] and vv[p] < lim[5]:
            was, qn = _contains(prev_nmac, qn, k)
            if not was:
                nmac_events[w, pt] += 1
                t_nmac[slot[p]] += 1
            nmac_keys[n_nmac] = k
            n_nmac += 1
        los_keys[n_los] = k
        n_los += 1
        in_los[w, pi[p]] = True
        in_los[w, pj[p]] = True
    return table, los_keys[:n_los], nmac_keys[:n_nmac], in_los


@numba.njit(cache=True, nogil=True)
def fold_step(
    prev_pos: FloatArray,
    pos: FloatArray,
    moved: BoolArray,
    verts: FloatArray,
    dt: float,
    t: float,
    per_aircraft: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray],
    clipped: BoolArray,
    uas_done: BoolArray,
    active: BoolArray,
    kind: IntArray,
    lim: FloatArray,
    table: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray],
    prev_los: IntArray,
    prev_nmac: IntArray,
    events: tuple[IntArray, IntArray, FloatArray],
) -> tuple[
    tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray], IntArray, IntArray, BoolArray
]:
    """:meth:`hasim.sim.metrics.MetricsAccumulator.update` of large worlds in one call:
    :func:`fold_aircraft`, the altitude clips and the UAS arrival times (in place:
    ``per_aircraft`` = (flown, active_time, dev_sum, vdev_sum, uas_time, clips); an
    arrival is the first instant ``t`` a UAS reached its last waypoint), then
    :func:`fold_pairs` (``events`` = its los_events, nmac_events, time_in_los), whose
    returns these are."""
    flown, active_time, dev_sum, vdev_sum, uas_time, clips = per_aircraft
    fold_aircraft(prev_pos, pos, moved, verts, dt, flown, active_time, dev_sum, vdev_sum)
    n_w, n = moved.shape
    for w in range(n_w):
        for a in range(n):
            clips[w, a] += clipped[w, a]
            if uas_done[w, a] and np.isnan(uas_time[w, a]):
                uas_time[w, a] = t
    los_events, nmac_events, time_in_los = events
    return fold_pairs(
        pos, active, kind, lim, dt, table, prev_los, prev_nmac, los_events, nmac_events,
        time_in_los,
    )  # fmt: skip
