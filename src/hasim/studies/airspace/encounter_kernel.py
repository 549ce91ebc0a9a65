"""numba kernels of the manned-UAS encounter recorders (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels` when the run's kernel path
is compiled. The reference path is the numpy code of
:meth:`hasim.studies.airspace.reference.ReferenceScan.record` and
:meth:`hasim.studies.airspace.interaction.EncounterTracker.record`; each kernel
repeats its arithmetic (``x ** 2`` is numpy's ``x * x``, ``np.hypot`` agrees with
numpy's on every argument, docs/benchmarks.md "Kernels"; the distance to a reference
track is :func:`hasim.sim.metrics_kernel.foot_distance_height`), and
``tests/test_interaction.py`` checks that both paths give the same bits. They update
the recorders' arrays in place, one loop over the pairs instead of a dozen numpy
passes over the dense (world, manned, UAS) block.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.kernel_ops import fclip, fmax, fmin
from hasim.sim.metrics_kernel import foot_distance_height
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["scan_reference", "simplify_keep", "track_encounters"]


@numba.njit(cache=True, nogil=True)
def scan_reference(
    pos: FloatArray,
    active: BoolArray,
    t: float,
    uas_cols: IntArray,
    valid: BoolArray,
    vol: FloatArray,
    t_in: FloatArray,
    t_out: FloatArray,
    min_sep: FloatArray,
) -> None:
    """Fold one instant into the reference's (W, N, U) ``t_in``, ``t_out``, ``min_sep``.

    ``vol`` = (horizon, zone_h, zone_v, los_h, los_v), m.

    A pair is skipped without its two hypot calls when it can change nothing: its
    vertical term alone is not below its ``min_sep`` (then neither is the maximum), or
    its squared horizontal distance exceeds, with a relative margin of 1e-9 (far
    beyond rounding), the squares of the distance that would lower ``min_sep``, of the
    horizon and of the zone's semi-axis. A pair that is that far but may lower its
    minimum skips the inside test and its second hypot (it is outside the horizon
    and the zone: ``hypot(h, v) >= h``). Every other pair is computed exactly as the
    reference does, so the results are the same bits. The loops run in the (W, N, U)
    arrays' memory order.
    """
    horizon, zone_h, zone_v, los_h, los_v = vol[0], vol[1], vol[2], vol[3], vol[4]
    n_w, n, n_u = valid.shape
    slack = 1.0 + 1e-9
    far2 = max(horizon, zone_h) ** 2 * slack
    for w in range(n_w):
        for a in range(n):  # (w, a, c): the (W, N, U) arrays in memory order
            if not active[w, a]:
                continue
            ax, ay, az = pos[w, a, 0], pos[w, a, 1], pos[w, a, 2]
            for c in range(n_u):
                col = uas_cols[c]
                if not (valid[w, a, c] and active[w, col]):
                    continue
                dx, dy = pos[w, col, 0] - ax, pos[w, col, 1] - ay
                v = abs(pos[w, col, 2] - az)
                m = min_sep[w, a, c]
                d2 = dx * dx + dy * dy
                far_pair = d2 > far2
                if far_pair and (v / los_v >= m or d2 > (m * los_h) ** 2 * slack):
                    continue
                h = np.hypot(dx, dy)
                qh, qv = h / zone_h, v / zone_v
                if not far_pair and (np.hypot(h, v) <= horizon or qh * qh + qv * qv <= 1.0):
                    if np.isnan(t_in[w, a, c]):
                        t_in[w, a, c] = t
                    t_out[w, a, c] = t
                sep = fmax(h / los_h, v / los_v)
                if sep < min_sep[w, a, c]:
                    min_sep[w, a, c] = sep


@numba.njit(cache=True, nogil=True)
def track_encounters(
    pos: FloatArray,
    active: BoolArray,
    t: float,
    dt: float,
    pairs: IntArray,
    window: FloatArray,
    tracks_m: FloatArray,
    tracks_u: FloatArray,
    vol: FloatArray,
    mins: FloatArray,
    flags: BoolArray,
    times: FloatArray,
    dev: FloatArray,
) -> None:
    """Fold one instant into the figures of the encounters ``pairs`` (3, E) = (w, m, u).

    ``window`` (2, E) = (lo, hi), s; ``tracks_m``, ``tracks_u`` (E, K, 3) reference
    polylines; ``vol`` = (zone_h, zone_v, los_h, los_v, nmac_h, nmac_v, off_h, off_v),
    m. Updated in place: ``mins`` (3, E) = (min_h, min_v, min_sep); ``flags`` (2, E) =
    (los, nmac); ``times`` (2, E) = (time in LoS, time in zone), s; ``dev`` (3, 2E) =
    (largest horizontal and vertical distance from the track, time off it), manned
    rows first, then the UAS rows.
    """
    zone_h, zone_v, los_h, los_v = vol[0], vol[1], vol[2], vol[3]
    nmac_h, nmac_v, off_h, off_v = vol[4], vol[5], vol[6], vol[7]
    n_e = pairs.shape[1]
    for e in range(n_e):
        w, m, u = pairs[0, e], pairs[1, e], pairs[2, e]
        if active[w, m] and active[w, u]:
            h = np.hypot(pos[w, u, 0] - pos[w, m, 0], pos[w, u, 1] - pos[w, m, 1])
            v = abs(pos[w, u, 2] - pos[w, m, 2])
            mins[0, e] = fmin(mins[0, e], h)
            mins[1, e] = fmin(mins[1, e], v)
            mins[2, e] = fmin(mins[2, e], fmax(h / los_h, v / los_v))
            if h < los_h and v < los_v:
                flags[0, e] = True
                times[0, e] += dt
            if h < nmac_h and v < nmac_v:
                flags[1, e] = True
            qh, qv = h / zone_h, v / zone_v
            if qh * qh + qv * qv < 1.0:
                times[1, e] += dt
        if not (window[0, e] <= t and t <= window[1, e]):
            continue
        for g in range(2):
            a = m if g == 0 else u
            if not active[w, a]:
                continue
            tracks = tracks_m if g == 0 else tracks_u
            dist, z_foot = foot_distance_height(pos[w, a, 0], pos[w, a, 1], tracks[e])
            dz = abs(pos[w, a, 2] - z_foot)
            at = e + g * n_e
            dev[0, at] = fmax(dev[0, at], dist)
            dev[1, at] = fmax(dev[1, at], dz)
            if dist > off_h or dz > off_v:
                dev[2, at] += dt


@numba.njit(cache=True, nogil=True)
def simplify_keep(line: FloatArray, tol: float) -> BoolArray:
    """The vertices of ``line`` (n >= 3, 3) that
    :func:`hasim.studies.airspace.reference.simplify` keeps (its arithmetic, term by
    term; the first of equal largest distances splits, as ``np.argmax`` picks)."""
    n = line.shape[0]
    keep = np.zeros(n, np.bool_)
    keep[0] = True
    keep[n - 1] = True
    stack = np.empty((n, 2), np.int64)
    stack[0, 0], stack[0, 1] = 0, n - 1
    top = 1
    while top > 0:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        if b - a < 2:
            continue
        s0, s1, s2 = line[b, 0] - line[a, 0], line[b, 1] - line[a, 1], line[b, 2] - line[a, 2]
        length2 = s0 * s0 + s1 * s1 + s2 * s2
        best, k = -1.0, a + 1
        for i in range(a + 1, b):
            r0, r1, r2 = line[i, 0] - line[a, 0], line[i, 1] - line[a, 1], line[i, 2] - line[a, 2]
            u = fclip((r0 * s0 + r1 * s1 + r2 * s2) / length2, 0.0, 1.0) if length2 > 0 else 0.0
            q0, q1, q2 = r0 - u * s0, r1 - u * s1, r2 - u * s2
            d = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
            if d > best or (d != d and best == best):
                best, k = d, i
        if best > tol:
            keep[k] = True
            stack[top, 0], stack[top, 1] = a, k
            stack[top + 1, 0], stack[top + 1, 1] = k, b
            top += 2
    return keep
