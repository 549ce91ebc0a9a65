"""numba kernel of :func:`hasim.pilots.observation_pairs.select_pruned` (``kernels = "compiled"``).

Imported only through :func:`hasim.kernels.import_kernels`. For the sweep-and-prune
candidates (:func:`hasim.geometry.pruning_kernel.candidate_pairs`, the reference's
pairs) it does what the reference does with pair arrays: the detection terms of
``_pair_terms`` (the LoS cylinder over the window, :func:`cylinder_conflict`, the
sectors of both aircraft, LoS now), the choice of each pilot's attended intruder
(lexsort by (LoS time, range^2, intruder) is the lexicographic minimum, kept here as
a running one), the count of detections, then the traffic within the horizon and the
return probes of ``_return_terms``. Arithmetic in the reference's order (the
observation's 3-term ``dot`` sums ``(x + y) + z``; :func:`cylinder_conflict` is
:func:`hasim.geometry.cylinder.conflict_within` line by line); no transcendental
function is needed (the frames come in from numpy). ``tests/test_observation.py``
checks the same bits.
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.geometry.cpa import V_EPS
from hasim.geometry.cylinder import T_BIG
from hasim.geometry.pruning_kernel import candidate_pairs
from hasim.kernel_ops import fclip, fmax, fmin
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["cylinder_conflict", "select_pruned"]

_V_EPS2: float = V_EPS * V_EPS


@numba.njit(cache=True, nogil=True)
def cylinder_conflict(
    rx: float, ry: float, rz: float, vx: float, vy: float, vz: float,
    d: float, h: float, la: float,
) -> tuple[bool, float]:  # fmt: skip
    """One row of :func:`hasim.geometry.cylinder.conflict_within`: (conflict, entry
    time clipped at 0)."""
    a = vx * vx + vy * vy
    moving_h = a > _V_EPS2
    a_safe = a if moving_h else 1.0
    t_c = -(rx * vx + ry * vy) / a_safe if moving_h else 0.0
    mx, my = rx + vx * t_c, ry + vy * t_c
    d2 = mx * mx + my * my
    dd = d * d
    half = np.sqrt(fmax(dd - d2, 0.0) / a_safe)
    h_in, h_out = (t_c - half, t_c + half) if moving_h else (-T_BIG, T_BIG)
    moving_v = abs(vz) > V_EPS
    vz_safe = vz if moving_v else 1.0
    ta, tb = (-h - rz) / vz_safe, (h - rz) / vz_safe
    v_in, v_out = (fmin(ta, tb), fmax(ta, tb)) if moving_v else (-T_BIG, T_BIG)
    t_in, t_out = fmax(h_in, v_in), fmin(h_out, v_out)
    hit = d2 < dd and (moving_v or abs(rz) < h) and t_in < t_out
    if not hit:
        return False, T_BIG
    t_in = fclip(t_in, -T_BIG, T_BIG)
    t_out = fclip(t_out, -T_BIG, T_BIG)
    return t_in < la and t_out > 0.0, fmax(t_in, 0.0)


@numba.njit(cache=True, nogil=True)
def _dot(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """:func:`hasim.pilots.observation_pairs.dot` of one row."""
    out: float = ax * bx + ay * by + az * bz
    return out


@numba.njit(cache=True, nogil=True)
def _in_fov(
    rx: float, ry: float, rz: float, fr: FloatArray, k: int, cos_h: float, cos_v: float
) -> bool:
    """``_in_fov`` of one row: r in the sector of aircraft k (frames ``fr`` (3, 3, M))."""
    xf = _dot(rx, ry, rz, fr[0, 0, k], fr[0, 1, k], fr[0, 2, k])
    xs = _dot(rx, ry, rz, fr[1, 0, k], fr[1, 1, k], fr[1, 2, k])
    xu = _dot(rx, ry, rz, fr[2, 0, k], fr[2, 1, k], fr[2, 2, k])
    rho = np.sqrt(xf * xf + xs * xs)
    inside: bool = xf >= cos_h * rho and rho >= cos_v * np.sqrt(rho * rho + xu * xu)
    return inside


@numba.njit(cache=True, nogil=True)
def _rel(x: FloatArray, b: int, y: FloatArray, a: int) -> tuple[float, float, float]:
    """``x[:, b] - y[:, a]`` of component-first (3, M) arrays."""
    return x[0, b] - y[0, a], x[1, b] - y[1, a], x[2, b] - y[2, a]


@numba.njit(cache=True, nogil=True)
def _way_back(
    p: FloatArray, v: FloatArray, back: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    me: int, other: int, d: float, h: float, probe: float,
) -> bool:  # fmt: skip
    """``_return_terms``'s ``way_back``: the pilot ``me`` flying back meets ``other``."""
    vp, rejoin, t1s, u = back
    t1 = t1s[me]
    rx, ry, rz = _rel(p, other, p, me)
    wx, wy, wz = _rel(v, other, u, me)
    leg, _ = cylinder_conflict(rx, ry, rz, wx, wy, wz, d, h, fmin(t1, probe))
    if leg:
        return True
    lx = p[0, other] + v[0, other] * t1 - rejoin[0, me]
    ly = p[1, other] + v[1, other] * t1 - rejoin[1, me]
    lz = p[2, other] + v[2, other] * t1 - rejoin[2, me]
    wx, wy, wz = _rel(v, other, vp, me)
    on, _ = cylinder_conflict(lx, ly, lz, wx, wy, wz, d, h, fmax(probe - t1, 0.0))
    return on and t1 < probe


@numba.njit(cache=True, nogil=True)
def select_pruned(
    pos: FloatArray,
    vel: FloatArray,
    active: BoolArray,
    p: FloatArray,
    v: FloatArray,
    fr: FloatArray,
    foot: FloatArray,
    back: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    prm: FloatArray,
) -> tuple[IntArray, IntArray, FloatArray, BoolArray, BoolArray]:
    """The :data:`hasim.pilots.observation_pairs.Selection` of every pilot, flat (W N,).

    ``pos``, ``vel`` (W, N, 3) and ``active`` for the candidate pairs; ``p``, ``v``
    (3, W N) the same component-first; ``fr`` (3, 3, W N) the velocity frames;
    ``foot`` (3, W N) and ``back`` = (vp, rejoin, t1, u) the return paths
    (:class:`hasim.pilots.observation_pairs.ReturnPaths`); ``prm`` = (LoS D, LoS H,
    window, horizon, cos of the half angles h and v, return margin, return probe).
    """
    los_h, los_v, window, horizon = prm[0], prm[1], prm[2], prm[3]
    cos_h, cos_v, margin, probe = prm[4], prm[5], prm[6], prm[7]
    n = active.shape[1]
    m_all = active.size
    att = np.full(m_all, -1, np.int64)
    count = np.zeros(m_all, np.int64)
    t_los = np.zeros(m_all)
    best_r2 = np.zeros(m_all)
    h2, l2 = horizon * horizon, los_h * los_h
    w0, i0, j0 = candidate_pairs(pos, vel, active, los_h, los_v, window)
    for q in range(w0.size):
        a, b = w0[q] * n + i0[q], w0[q] * n + j0[q]
        rx, ry, rz = _rel(p, b, p, a)
        vx, vy, vz = _rel(v, b, v, a)
        rng2 = _dot(rx, ry, rz, rx, ry, rz)
        conflict, t_in = cylinder_conflict(rx, ry, rz, vx, vy, vz, los_h, los_v, window)
        los_now = rx * rx + ry * ry < l2 and abs(rz) < los_v
        pred = rng2 < h2 and _dot(rx, ry, rz, vx, vy, vz) < 0.0 and conflict
        tk = 0.0 if los_now else t_in
        for own, intr, seen in (
            (a, j0[q], (pred and _in_fov(rx, ry, rz, fr, a, cos_h, cos_v)) or los_now),
            (b, i0[q], (pred and _in_fov(-rx, -ry, -rz, fr, b, cos_h, cos_v)) or los_now),
        ):
            if not seen:
                continue
            count[own] += 1
            k = att[own]
            if k < 0 or (tk, rng2, intr) < (t_los[own], best_r2[own], k):
                att[own], t_los[own], best_r2[own] = intr, tk, rng2
    traffic = np.zeros(m_all, np.bool_)
    close = np.zeros(m_all, np.bool_)
    d, h = margin * los_h, margin * los_v
    reach_h, reach_v = max(horizon, los_h), max(horizon, los_v)
    w1, i1, j1 = candidate_pairs(pos, vel, active, reach_h, reach_v, 0.0)
    for q in range(w1.size):
        a, b = w1[q] * n + i1[q], w1[q] * n + j1[q]
        rx, ry, rz = _rel(p, b, p, a)
        if not (_dot(rx, ry, rz, rx, ry, rz) < h2 or (rx * rx + ry * ry < l2 and abs(rz) < los_v)):
            continue
        traffic[a] = traffic[b] = True
        lo_a, hi_a = fmin(p[2, a], foot[2, a]), fmax(p[2, a], foot[2, a])
        lo_b, hi_b = fmin(p[2, b], foot[2, b]), fmax(p[2, b], foot[2, b])
        now = rx * rx + ry * ry < l2 and (lo_b - hi_a < los_v and lo_a - hi_b < los_v)
        if not now:
            vx, vy, vz = _rel(v, b, v, a)
            now, _ = cylinder_conflict(rx, ry, rz, vx, vy, vz, d, h, probe)
        if not now:
            fx, fy, fz = _rel(foot, b, foot, a)
            vx, vy, vz = _rel(back[0], b, back[0], a)
            now, _ = cylinder_conflict(fx, fy, fz, vx, vy, vz, d, h, probe)
        if now or _way_back(p, v, back, a, b, d, h, probe):
            close[a] = True
        if now or _way_back(p, v, back, b, a, d, h, probe):
            close[b] = True
    return att, count, t_los, traffic, close
