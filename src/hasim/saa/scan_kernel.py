"""numba kernels of :mod:`hasim.saa.compiled` (imported only when the compiled path is used).

Module-level functions so that numba's on-disk cache (``cache=True``) holds them
across processes; the arithmetic and its order are documented in
:mod:`hasim.saa.compiled`. Importing this module needs numba.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.cpa import V_EPS
from hasim.geometry.pruning_kernel import sweep_order, sweep_overlaps
from hasim.kernel_ops import fclip, fmax, fmin
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["clip_check", "detect1", "dot3", "grid_pick", "scan", "scan_rows", "sphere1"]

_V_EPS2: float = V_EPS * V_EPS
_REL_SLACK: float = 1e-6
"""Relative slack of the swept boxes (as :mod:`hasim.geometry.pruning`)."""
_MAG_SLACK: float = 1e-12
"""Slack per unit of coordinate magnitude."""


@numba.njit(cache=True, nogil=True)
def dot3(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """``np.einsum("...k,...k->...", a, b)`` of one row, in numpy's order.

    numpy 2.4's einsum sums a contiguous 3-term dot product as ``(x + z) + y``
    (``benchmarks/kernel_functions.py`` measures it; ``tests/test_saa_compiled.py``
    checks it against numpy).
    """
    out: float = (ax * bx + az * bz) + ay * by
    return out


@numba.njit(cache=True, nogil=True)
def sphere1(
    rx: float, ry: float, rz: float, vx: float, vy: float, vz: float, radius: float
) -> tuple[float, bool, float, float, bool]:
    """One row of ``sphere_entry_exit(r, v, radius)``: (t_cpa, hit, t_in, t_out, |r| < R)."""
    vv = dot3(vx, vy, vz, vx, vy, vz)
    rv = dot3(rx, ry, rz, vx, vy, vz)
    moving = vv > _V_EPS2
    t = -rv / vv if moving else 0.0
    mx, my, mz = rx + vx * t, ry + vy * t, rz + vz * t
    d = np.sqrt(dot3(mx, my, mz, mx, my, mz))
    hit = d < radius
    half = np.sqrt(fmax(radius * radius - d * d, 0.0) / (vv if moving else 1.0))
    if not moving:
        half = 1e12
    if not hit:
        half = 0.0
    inside = np.sqrt(dot3(rx, ry, rz, rx, ry, rz)) < radius  # _norm: einsum
    return t, hit, t - half, t + half, inside


@numba.njit(cache=True, nogil=True)
def detect1(
    rx: float, ry: float, rz: float, vx: float, vy: float, vz: float, radius: float, la: float
) -> tuple[bool, float]:
    """One row of ``detect(r, v_rel)`` with ``v = -v_rel``: (conflict, entry time)."""
    _, hit, t_in, _, inside = sphere1(rx, ry, rz, vx, vy, vz, radius)
    if inside:
        return True, 0.0
    if hit and t_in >= 0.0 and t_in <= la:
        return True, t_in
    return False, np.inf


@numba.njit(cache=True, nogil=True)
def pair_test(
    p: FloatArray,
    v_own: FloatArray,
    v: FloatArray,
    w: int,
    i: int,
    j: int,
    radius: float,
    la: float,
) -> tuple[bool, float]:
    """Own i (velocity ``v_own[w, i]``: current or plan), intruder j (``v[w, j]``).

    ``r = p_j - p_i``, ``v_rel = v_own_i - v_j``, the path ``r - v_rel t`` (``detect``).
    """
    rx = p[w, j, 0] - p[w, i, 0]
    ry = p[w, j, 1] - p[w, i, 1]
    rz = p[w, j, 2] - p[w, i, 2]
    vx = -(v_own[w, i, 0] - v[w, j, 0])
    vy = -(v_own[w, i, 1] - v[w, j, 1])
    vz = -(v_own[w, i, 2] - v[w, j, 2])
    return detect1(rx, ry, rz, vx, vy, vz, radius, la)


@numba.njit(cache=True, nogil=True)
def offer(best_t: FloatArray, best_j: IntArray, w: int, i: int, j: int, t: float) -> None:
    if t < best_t[w, i] or (t == best_t[w, i] and j < best_j[w, i]):
        best_t[w, i] = t
        best_j[w, i] = j


@numba.njit(cache=True, nogil=True)
def scan(
    p: FloatArray,
    v: FloatArray,
    plan: FloatArray,
    equipped: BoolArray,
    active: BoolArray,
    latched: IntArray,
    radius: float,
    hold: float,
    la: float,
) -> tuple[IntArray, BoolArray, IntArray, IntArray]:
    n_w, n = equipped.shape
    best_t = np.full((n_w, n), np.inf)
    best_j = np.full((n_w, n), -1, np.int64)
    n_conf = np.zeros(n_w, np.int64)
    half = 0.5 * radius
    lo = np.empty((n, 3))
    hi = np.empty((n, 3))
    for w in range(n_w):
        ids = np.flatnonzero(active[w])
        m = ids.size
        for a in range(m):
            k = ids[a]
            for ax in range(3):
                x0 = p[w, k, ax]
                x1 = x0 + v[w, k, ax] * la
                a0, a1 = min(x0, x1), max(x0, x1)
                slack = half * _REL_SLACK + _MAG_SLACK * max(abs(a0), abs(a1))
                lo[a, ax] = a0 - half - slack
                hi[a, ax] = a1 + half + slack
        if m < 2:
            continue
        order, sb = sweep_order(lo, hi, m)
        ss, uu, n_pairs = sweep_overlaps(sb, m)
        # the aircraft in sweep order, so that the pairs (near in it) read near rows
        ix = ids[order]
        ps, vs = np.empty((m, 3)), np.empty((m, 3))
        for s in range(m):
            for ax in range(3):
                ps[s, ax], vs[s, ax] = p[w, ix[s], ax], v[w, ix[s], ax]
        for q in range(n_pairs):
            a, b = ss[q], uu[q]
            if ix[a] > ix[b]:
                a, b = b, a
            i, j = ix[a], ix[b]  # i < j: the pair as the reference lists it
            if not (equipped[w, i] or equipped[w, j]):
                continue
            # one test serves both directions: seen from j, r and v_rel are exactly
            # negated (IEEE subtraction is antisymmetric) and every product, sum and
            # root of the test then rounds to the same value; the earliest conflict
            # (offer: by time, then index) does not depend on the pairs' order;
            # pair_test's arithmetic, on the sweep-ordered copies
            c, t = detect1(
                ps[b, 0] - ps[a, 0],
                ps[b, 1] - ps[a, 1],
                ps[b, 2] - ps[a, 2],
                -(vs[a, 0] - vs[b, 0]),
                -(vs[a, 1] - vs[b, 1]),
                -(vs[a, 2] - vs[b, 2]),
                radius,
                la,
            )
            if not c:
                continue
            if equipped[w, i]:
                n_conf[w] += 1
                offer(best_t, best_j, w, i, j, t)
            if equipped[w, j]:
                n_conf[w] += 1
                offer(best_t, best_j, w, j, i, t)
    chosen = np.full((n_w, n), -1, np.int64)
    chosen_plan = np.zeros((n_w, n), np.bool_)
    new_lat = np.full((n_w, n), -1, np.int64)
    for w in range(n_w):
        for i in range(n):
            if not equipped[w, i]:
                continue
            lj = latched[w, i]
            has_lat = lj >= 0 and lj != i and active[w, lj]
            keep, t_lat, c_lat = False, np.inf, False
            if has_lat:
                c_lat, t_l = pair_test(p, plan, v, w, i, lj, hold, la)
                keep = c_lat
                t_lat = t_l
            cj = best_j[w, i]
            lat = lj if has_lat else -1
            new = -1
            if cj >= 0 and ((not keep) or best_t[w, i] < t_lat):
                new = cj
            elif keep:
                new = lat
            new_lat[w, i] = new
            if new < 0:
                continue
            chosen[w, i] = new
            if new == lat:
                chosen_plan[w, i] = c_lat
            else:
                chosen_plan[w, i] = pair_test(p, plan, v, w, i, new, hold, la)[0]
    return chosen, chosen_plan, new_lat, n_conf


@numba.njit(cache=True, nogil=True)
def _sphere(x: FloatArray, z_scale: float) -> FloatArray:
    """:func:`hasim.saa.base.to_sphere_space` of a (W, N, 3) array (z times ``z_scale``)."""
    out = x.copy()
    for w in range(x.shape[0]):
        for a in range(x.shape[1]):
            out[w, a, 2] *= z_scale
    return out


@numba.njit(cache=True, nogil=True)
def scan_rows(
    pos: FloatArray,
    vel: FloatArray,
    v_plan: FloatArray,
    speed: FloatArray,
    equipped: BoolArray,
    active: BoolArray,
    latched: IntArray,
    z_scale: float,
    radius: float,
    hold: float,
    la: float,
) -> tuple[
    IntArray, IntArray, IntArray, IntArray, IntArray, FloatArray, FloatArray, FloatArray,
    FloatArray,
]:  # fmt: skip
    """:func:`hasim.saa.compiled.scan_chosen_rows` (documented there): :func:`scan` on the
    real-space arrays taken to sphere space here, then the chosen rows gathered."""
    p, v, pl = _sphere(pos, z_scale), _sphere(vel, z_scale), _sphere(v_plan, z_scale)
    chosen, chosen_plan, new_lat, n_conf = scan(
        p, v, pl, equipped, active, latched, radius, hold, la
    )
    n_w, n = chosen.shape
    m = 0
    for w in range(n_w):
        for i in range(n):
            m += chosen[w, i] >= 0
    cw, ci, cj = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64)
    r, v_int, base, spd = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3)), np.empty(m)
    q = 0
    for w in range(n_w):  # np.nonzero's order
        for i in range(n):
            j = chosen[w, i]
            if j < 0:
                continue
            cw[q], ci[q], cj[q], spd[q] = w, i, j, speed[w, i]
            for ax in range(3):
                r[q, ax] = p[w, j, ax] - p[w, i, ax]
                v_int[q, ax] = v[w, j, ax]
                base[q, ax] = pl[w, i, ax] if chosen_plan[w, i] else v[w, i, ax]
            q += 1
    return new_lat, n_conf, cw, ci, cj, r, v_int, base, spd


@numba.njit(cache=True, nogil=True)
def clip_check(
    v: FloatArray,
    env: FloatArray,
    r_s: FloatArray,
    v_int_s: FloatArray,
    z_scale: float,
    radius: float,
    la: float,
) -> tuple[FloatArray, BoolArray]:
    """Steps 1-2 of :func:`hasim.saa.envelope.feasible_command`: each (M, 3) command
    clipped into its envelope ``env`` (4, M) = (speed_min, speed_max, vz_min, vz_max)
    (:func:`hasim.saa.envelope.clip_to_envelope`), and whether the clipped command
    still conflicts (the envelope's ``_conflict``, :func:`detect1`)."""
    m = v.shape[0]
    out = np.empty((m, 3))
    bad = np.empty(m, np.bool_)
    for p in range(m):
        vx, vy = v[p, 0], v[p, 1]
        vz = fclip(v[p, 2], env[2, p], env[3, p])
        h = np.hypot(vx, vy)
        s = fclip(np.hypot(h, vz), env[0, p], env[1, p])
        vz = fclip(vz, -s, s)
        h_new = np.sqrt(fmax(s * s - vz * vz, 0.0))
        scale = h_new / h if h > 1e-9 else 0.0
        ox, oy = vx * scale, (vy * scale if h > 1e-9 else h_new)
        out[p, 0], out[p, 1], out[p, 2] = ox, oy, vz
        bad[p], _ = detect1(
            r_s[p, 0], r_s[p, 1], r_s[p, 2], v_int_s[p, 0] - ox, v_int_s[p, 1] - oy,
            v_int_s[p, 2] - vz * z_scale, radius, la,
        )  # fmt: skip
    return out, bad


@numba.njit(cache=True, nogil=True)
def grid_pick(
    v_clip: FloatArray,
    env: FloatArray,
    sin_h: FloatArray,
    cos_h: FloatArray,
    n_speeds: int,
    z_scale: float,
    v_ideal: FloatArray,
    r_s: FloatArray,
    v_int_s: FloatArray,
    radius: float,
    la: float,
) -> FloatArray:
    """:func:`hasim.saa.compiled.grid_pick` (arguments and result documented there).

    Each row's candidates are made one at a time, in the reference grid's order
    (speed, vertical rate, heading) and with its arithmetic
    (:func:`hasim.saa.envelope._grid`), and judged as the reference's ``_pick`` does;
    none is stored.
    """
    m, n_h = v_clip.shape[0], sin_h.size
    frac = (0.0, 0.25, 0.5, 0.75, 1.0)
    out = np.empty((m, 3))
    for a in range(m):
        rx, ry, rz = r_s[a, 0], r_s[a, 1], r_s[a, 2]
        row_inside = np.sqrt((rx * rx + ry * ry) + rz * rz) < radius  # linalg.norm order
        cx0, cy0, cz0 = v_clip[a, 0], v_clip[a, 1], v_clip[a, 2]
        s_clip = np.sqrt((cx0 * cx0 + cy0 * cy0) + cz0 * cz0)  # linalg.norm order
        have_free, best_d, best_score = False, np.inf, -np.inf
        free = (0.0, 0.0, 0.0)
        fallback = (0.0, 0.0, 0.0)
        first = True
        for q in range(n_speeds):
            s = s_clip if n_speeds == 1 else (env[0, a], s_clip, env[1, a])[q]
            for f in frac:
                vz = env[2, a] + (env[3, a] - env[2, a]) * f
                z = fmin(abs(vz), s) * np.sign(vz)
                hor = np.sqrt(fmax(s * s - z * z, 0.0))
                for h in range(n_h):
                    cx, cy = hor * sin_h[h], hor * cos_h[h]
                    vx, vy, vzs = (
                        v_int_s[a, 0] - cx,
                        v_int_s[a, 1] - cy,
                        v_int_s[a, 2] - z * z_scale,
                    )
                    t, hit, t_in, t_out, inside = sphere1(rx, ry, rz, vx, vy, vzs, radius)
                    if not (inside or (hit and t_in >= 0.0 and t_in <= la)):
                        dx, dy, dz = cx - v_ideal[a, 0], cy - v_ideal[a, 1], z - v_ideal[a, 2]
                        dist = np.sqrt((dx * dx + dy * dy) + dz * dz)  # linalg.norm order
                        if dist < best_d or not have_free:  # argmin: the first on ties
                            have_free, best_d, free = True, dist, (cx, cy, z)
                    if row_inside:
                        score = -t_out
                    else:
                        ts = fclip(t, 0.0, la)
                        qx, qy, qz = rx + vx * ts, ry + vy * ts, rz + vzs * ts
                        score = np.sqrt(dot3(qx, qy, qz, qx, qy, qz))  # einsum
                    if score > best_score or first:  # argmax: the first on ties
                        best_score, fallback, first = score, (cx, cy, z), False
        out[a, 0], out[a, 1], out[a, 2] = free if have_free else fallback
    return out
