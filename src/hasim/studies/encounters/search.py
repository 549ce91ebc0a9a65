"""The exact search of the difficult-to-resolve oracle: nodes, stepping, sound bounds.

The arithmetic behind :func:`hasim.studies.encounters.difficult.label_difficult` (its
module docstring and ``docs/difficult.md`` give the argument): a :class:`Nodes` set is
the state of (world, node) pairs at a decision instant, stepped exactly as the
simulator steps manned aircraft (:func:`step_nodes`); :func:`far_safe` certifies that a
hold continuation never loses separation, :func:`evaluate_nodes` finds safe and dead
nodes (the dead test's deviation bound is :func:`deviation_table`), :func:`children`
expands the next joint action and :func:`joint_scores` orders them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import AircraftState
from hasim.geometry.angles import wrap_pi
from hasim.geometry.cylinder import LOS_H_M, LOS_V_M
from hasim.pilots.actions import N_ACTIONS, PITCH_STEP_RAD, TURN_RAD, apply_actions
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = [
    "N_JOINT",
    "Nodes",
    "SearchContext",
    "SearchParams",
    "children",
    "counts",
    "deviation_table",
    "evaluate_nodes",
    "far_safe",
    "joint_scores",
    "los_now",
    "step_nodes",
]

N_JOINT = N_ACTIONS * N_ACTIONS
"""Joint actions of the two pilots per decision (25)."""


@dataclass(frozen=True, slots=True)
class SearchParams:
    """Limits and minima of the search (SI units).

    Attributes:
        los_h_m, los_v_m: separation minima, m (5 nm, 1000 ft).
        dt_s: integration step, s (the simulator's 1 s).
        decision_period_s: pilots decide every this many seconds (5 s).
        max_depth: decisions searched after ``t_d``; worlds still open are UNDECIDED.
        max_time_s: longest straight or hold propagation, s; beyond it: not safe.
        t_end_s: LoS counts only at state times <= this, s (None: for ever).
        margin_m: margin of every bound against rounding, m.
        stages: rank cut-offs of the children tried per world before the rest.
    """

    los_h_m: float = LOS_H_M
    los_v_m: float = LOS_V_M
    dt_s: float = 1.0
    decision_period_s: float = 5.0
    max_depth: int = 12
    max_time_s: float = 600.0
    t_end_s: float | None = None
    margin_m: float = 1e-3
    stages: tuple[int, ...] = (2, 8)


@dataclass(slots=True)
class Nodes:
    """Search nodes: world, step since the start, action history (B, depth, 2), and per
    aircraft (2, B): position, heading, pitch, commands, speed, start-of-step velocity,
    and whether the pilot may manoeuvre (``free``: it responds and has detected)."""

    w: IntArray
    k: IntArray
    hist: Int8Array
    x: FloatArray
    y: FloatArray
    z: FloatArray
    psi: FloatArray
    th: FloatArray
    pc: FloatArray
    tc: FloatArray
    v: FloatArray
    vx: FloatArray
    vy: FloatArray
    vz: FloatArray
    free: BoolArray

    @staticmethod
    def from_state(s: AircraftState) -> Nodes:
        """One node per world at the state's time."""
        w = s.n_worlds
        a = [s.pos[..., i].T.copy() for i in range(3)]
        a += [f.T.copy() for f in (s.psi, s.theta, s.psi_cmd, s.theta_cmd, s.speed)]
        a += list(_vel(a[7], a[3], a[4]))  # as the step recomputes it from heading, pitch
        fields = dict(zip(_ARRAYS, [*a, np.ones((2, w), bool)], strict=True))
        return Nodes(np.arange(w), np.zeros(w, np.int64), np.zeros((w, 0, 2), np.int8), **fields)

    def take(self, i: IntArray) -> Nodes:
        """Nodes ``i`` (a copy; indices may repeat)."""
        a = [getattr(self, f)[:, i] for f in _ARRAYS]
        return Nodes(self.w[i], self.k[i], self.hist[i], *a)

    @staticmethod
    def cat(parts: list[Nodes]) -> Nodes:
        """Concatenation of node sets."""
        a = [np.concatenate([getattr(p, f) for p in parts], axis=1) for f in _ARRAYS]
        w, k = np.concatenate([p.w for p in parts]), np.concatenate([p.k for p in parts])
        return Nodes(w, k, np.concatenate([p.hist for p in parts]), *a)

    @property
    def size(self) -> int:
        """Number of nodes B."""
        return int(self.w.size)


_ARRAYS = ("x", "y", "z", "psi", "th", "pc", "tc", "v", "vx", "vy", "vz", "free")


def _wrap(a: FloatArray) -> FloatArray:
    """``wrap_pi`` computed only where needed (identical result: it keeps in-range values)."""
    out = (a > math.pi) | (a <= -math.pi)
    if np.any(out):
        a = a.copy()
        a[out] = wrap_pi(a[out])
    return a


def _vel(v: FloatArray, psi: FloatArray, th: FloatArray) -> tuple[FloatArray, ...]:
    """``heading_pitch_to_velocity`` component-wise (same arithmetic)."""
    ct = np.cos(th)
    return v * np.sin(psi) * ct, v * np.cos(psi) * ct, v * np.sin(th)


@dataclass(frozen=True)
class SearchContext:
    """Everything the search steps need."""

    sp: SearchParams
    dyn: DynamicsParams
    km: float
    k1: float
    t0: float
    dhat: FloatArray
    th_max: float


def step_nodes(n: Nodes, c: SearchContext) -> None:
    """One exact step of every node in place (``integrate._manned_step`` arithmetic)."""
    e_psi, e_th = _wrap(n.psi - n.pc), n.th - n.tc
    vm = _vel(n.v, n.pc + e_psi * c.km, n.tc + e_th * c.km)
    psi_1, th_1 = n.pc + e_psi * c.k1, n.tc + e_th * c.k1
    v1 = _vel(n.v, psi_1, th_1)
    h = c.sp.dt_s / 6.0
    n.x = n.x + h * (n.vx + 4.0 * vm[0] + v1[0])
    n.y = n.y + h * (n.vy + 4.0 * vm[1] + v1[1])
    n.z = n.z + h * (n.vz + 4.0 * vm[2] + v1[2])
    n.psi, n.th, n.k = _wrap(psi_1), th_1, n.k + 1
    n.vx, n.vy, n.vz = v1
    fix = n.psi != psi_1  # the next step starts from the wrapped heading
    clip = (n.z > c.dyn.ceiling_m) | (n.z < c.dyn.floor_m)
    if np.any(clip):
        n.z = np.clip(n.z, c.dyn.floor_m, c.dyn.ceiling_m)
        n.th, n.tc = np.where(clip, 0.0, n.th), np.where(clip, 0.0, n.tc)
        fix |= clip
    if np.any(fix):
        v0 = _vel(n.v, n.psi, n.th)
        n.vx, n.vy, n.vz = (np.where(fix, a, b) for a, b in zip(v0, v1, strict=True))


def counts(n: Nodes, c: SearchContext) -> BoolArray:
    """Steps whose state time is within ``t_end_s``."""
    if c.sp.t_end_s is None:
        return np.ones(n.size, bool)
    out: BoolArray = c.t0 + n.k * c.sp.dt_s <= c.sp.t_end_s + 1e-9
    return out


def los_now(n: Nodes, c: SearchContext) -> BoolArray:
    """LoS now (the metrics' test, squared distances) within ``t_end_s``."""
    dx, dy = n.x[1] - n.x[0], n.y[1] - n.y[0]
    out: BoolArray = (dx * dx + dy * dy < c.sp.los_h_m**2) & (
        np.abs(n.z[1] - n.z[0]) < c.sp.los_v_m
    )
    return out & counts(n, c)


def _window(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The interval of s >= 0 with ``a s < b`` (empty when lo >= hi)."""
    sa = np.where(a == 0.0, 1.0, a)
    lo = np.where(a < 0.0, b / sa, 0.0)
    hi = np.where(a > 0.0, b / sa, np.where(b > 0.0, np.inf, -np.inf))
    return np.maximum(lo, 0.0), np.where(a < 0.0, np.inf, hi)


def far_safe(n: Nodes, c: SearchContext) -> BoolArray:
    """Certificate that the hold continuation never loses separation after now.

    Under hold each heading moves monotonically from ``psi`` to ``psi_cmd`` and the
    pitch stays between ``theta`` and ``theta_cmd`` (or 0 after a box clip). So each
    future horizontal velocity lies in a disk ``(c_i, rho_i)`` (headings on that arc,
    speeds ``V cos(pitch)``), the relative one in ``(C, rho)``, and ``s`` s later the
    relative position in the disk ``(r + s C, s rho)`` (Simpson displacements are
    convex combinations of velocities): it meets the 5 nm disk only between the roots
    of ``|r + s C| = R + s rho``. Vertically ``dz + s [w_lo, w_hi]``. No s in both.
    """
    sp = c.sp
    e = _wrap(n.psi - n.pc)
    mid, ch = n.pc + 0.5 * e, np.cos(0.5 * e)
    m1, m0 = n.v, n.v * np.cos(np.maximum(np.abs(n.th), np.abs(n.tc)))
    mc = 0.5 * (m0 + m1)
    rho2 = np.maximum(m1 * m1 + mc * mc - 2 * m1 * mc * ch, m0 * m0 + mc * mc - 2 * m0 * mc * ch)
    rho = np.sqrt(np.maximum(rho2, 0.0))
    cx, cy = mc * np.sin(mid), mc * np.cos(mid)
    kx, ky, rr = cx[1] - cx[0], cy[1] - cy[0], rho[0] + rho[1] + 1e-9
    rx, ry = n.x[1] - n.x[0], n.y[1] - n.y[0]
    big = sp.los_h_m + sp.margin_m
    qa = kx * kx + ky * ky - rr * rr
    qb = rx * kx + ry * ky - big * rr
    disc = qb * qb - qa * (rx * rx + ry * ry - big * big)
    root = np.sqrt(np.maximum(disc, 0.0))
    pos = qa > 0.0
    sa = np.where(pos, qa, 1.0)
    h_lo = np.where(pos, (-qb - root) / sa, 0.0)
    h_hi = np.where(pos, np.where(disc > 0.0, (-qb + root) / sa, -np.inf), np.inf)
    lo = n.v * np.sin(np.minimum(np.minimum(n.th, n.tc), 0.0))
    hi = n.v * np.sin(np.maximum(np.maximum(n.th, n.tc), 0.0))
    dz, bv = n.z[1] - n.z[0], sp.los_v_m + sp.margin_m
    a_lo, a_hi = _window(lo[1] - hi[0], bv - dz)  # lowest dz below +R_v
    b_lo, b_hi = _window(lo[0] - hi[1], bv + dz)  # highest dz above -R_v
    start = np.maximum(np.maximum(h_lo, a_lo), b_lo)
    out: BoolArray = start >= np.minimum(np.minimum(h_hi, a_hi), b_hi)
    if sp.t_end_s is not None:
        out |= c.t0 + n.k * sp.dt_s >= sp.t_end_s
    return out


def deviation_table(sp: SearchParams, dyn: DynamicsParams, th_max: float, n: int) -> FloatArray:
    """Dhat(s), s = 0..n: horizontal deviation bound from the hold path per unit speed, s.

    Heading deviation <= sum over decisions k of 45 deg (1 - exp(-(t - 5k)/tau)), chord
    ``2 sin(min(x, pi)/2)``; pitch deviation likewise with 10 deg steps, capped at
    ``max_pitch + th_max``; ``|cos a - cos b| <= min(|a - b| sin th_max, 1 - cos th_max)``.
    Summed with the Simpson weights of the steps.
    """
    ks = np.arange(0, int(n * sp.dt_s / sp.decision_period_s) + 2) * sp.decision_period_s

    def b(t: FloatArray) -> FloatArray:
        lag = np.clip(1.0 - np.exp(-(t[:, None] - ks[None, :]) / dyn.manned_tau_s), 0.0, None)
        psi = TURN_RAD * lag.sum(axis=1)
        th = np.minimum(PITCH_STEP_RAD * lag.sum(axis=1), dyn.max_pitch_rad + th_max)
        cos_term = np.minimum(th * math.sin(th_max), 1.0 - math.cos(th_max))
        out: FloatArray = 2.0 * np.sin(0.5 * np.minimum(psi, math.pi)) + cos_term
        return out

    j = np.arange(n, dtype=np.float64) * sp.dt_s
    inc = (sp.dt_s / 6.0) * (b(j) + 4.0 * b(j + 0.5 * sp.dt_s) + b(j + sp.dt_s))
    out: FloatArray = np.concatenate([[0.0], np.cumsum(inc)]) * (1.0 + 1e-9)
    return out


def evaluate_nodes(nodes: Nodes, c: SearchContext) -> tuple[BoolArray, BoolArray]:
    """(safe, dead) of every node, stepping its hold continuation (module docstring)."""
    sp, dyn, dhat = c.sp, c.dyn, c.dhat
    b = nodes.size
    safe, dead = np.zeros(b, bool), np.zeros(b, bool)
    out_s, out_d = np.zeros(b, bool), np.zeros(b, bool)
    cur, idx = nodes.take(np.arange(b)), np.arange(b)
    seen, ra, rb, act = np.zeros(b, bool), np.zeros(b, bool), np.zeros(b, bool), np.ones(b, bool)
    vsum = cur.v[0] + cur.v[1]
    # dead test while a continuation can be robustly inside, and never near the box
    s_dead = np.minimum(np.searchsorted(dhat, sp.los_h_m / vsum), dhat.size - 1)
    room = np.minimum(cur.z - dyn.floor_m, dyn.ceiling_m - cur.z).min(axis=0)
    reach = cur.v.max(axis=0) * math.sin(c.th_max) * (s_dead + 1) * sp.dt_s
    s_dead = np.where(room > reach, s_dead, 0)
    # vertical extremes, rows: aircraft 0 up, 0 down, 1 up, 1 down
    vz, vth = np.repeat(cur.z, 2, axis=0), np.repeat(cur.th, 2, axis=0)
    vtc, vv = np.repeat(cur.tc, 2, axis=0), np.repeat(cur.v, 2, axis=0)
    sign = np.array([[1.0], [-1.0], [1.0], [-1.0]]) * PITCH_STEP_RAD
    per = round(sp.decision_period_s / sp.dt_s)
    lim = dyn.max_pitch_rad
    for s in range(1, round(sp.max_time_s / sp.dt_s) + 1):
        step_nodes(cur, c)
        seen |= los_now(cur, c)
        if s <= 2 or s % 2 == 0:
            safe |= act & ~seen & far_safe(cur, c)
        s_max = int(s_dead.max(initial=0))
        if s <= s_max:
            if (s - 1) % per == 0:
                vtc = np.clip(vtc + sign, -lim, lim)
            e = vth - vtc
            vz = vz + (sp.dt_s / 6.0) * (
                vv * np.sin(vth) + 4.0 * (vv * np.sin(vtc + e * c.km)) + vv * np.sin(vtc + e * c.k1)
            )
            vth = vtc + e * c.k1
            dx, dy = cur.x[1] - cur.x[0], cur.y[1] - cur.y[0]
            reach_h = sp.los_h_m - vsum * dhat[s] - sp.margin_m
            ins = (s <= s_dead) & (reach_h > 0.0) & (dx * dx + dy * dy < reach_h * reach_h)
            ins &= counts(cur, c)
            ra = ins & (ra | (vz[2] - vz[1] < sp.los_v_m - sp.margin_m))  # never 1000 ft above
            rb = ins & (rb | (vz[3] - vz[0] > sp.margin_m - sp.los_v_m))  # never 1000 ft below
            dead |= act & ra & rb
        act &= ~safe & ~dead & (~seen | (s < s_dead))
        if not np.any(act):
            break
        if act.mean() < 0.7:
            k = np.nonzero(act)[0]
            out_s[idx], out_d[idx] = safe, dead
            cur, idx, vsum, s_dead = cur.take(k), idx[k], vsum[k], s_dead[k]
            seen, ra, rb, act, safe, dead = seen[k], ra[k], rb[k], act[k], safe[k], dead[k]
            vz, vth, vtc, vv = vz[:, k], vth[:, k], vtc[:, k], vv[:, k]
    out_s[idx], out_d[idx] = safe, dead
    return out_s, out_d


def joint_scores(nodes: Nodes, c: SearchContext) -> FloatArray:
    """(B, 25) ranking of the joint actions: the straight-line miss of the commanded
    velocities from the current positions, max(h / 5 nm, |dz| / 1000 ft) at the CPA."""
    shape = (nodes.size, N_ACTIONS)
    acts, ones = np.broadcast_to(np.arange(N_ACTIONS, dtype=np.int8), shape), np.ones(shape, bool)
    v = []
    for i in (0, 1):
        pc0, tc0 = (np.repeat(x[i][:, None], N_ACTIONS, 1) for x in (nodes.pc, nodes.tc))
        pc, tc = apply_actions(pc0, tc0, acts, ones, c.dyn.max_pitch_rad)
        v.append(_vel(nodes.v[i][:, None], pc, tc))
    w = [v[1][k][:, None, :] - v[0][k][:, :, None] for k in range(3)]  # (B, a0, a1)
    r = [(getattr(nodes, f)[1] - getattr(nodes, f)[0])[:, None, None] for f in "xyz"]
    t = np.maximum(-(r[0] * w[0] + r[1] * w[1]) / np.maximum(w[0] ** 2 + w[1] ** 2, 1e-12), 0.0)
    h = np.hypot(r[0] + w[0] * t, r[1] + w[1] * t) / c.sp.los_h_m
    out: FloatArray = np.maximum(h, np.abs(r[2] + w[2] * t) / c.sp.los_v_m).reshape(-1, N_JOINT)
    return out


def children(parents: Nodes, pid: IntArray, joint: IntArray, c: SearchContext) -> Nodes:
    """Children (parent ``pid``, joint action ``joint``) after one decision period,
    without those that lose separation during it."""
    ch = parents.take(pid)
    a = np.stack([joint // N_ACTIONS, joint % N_ACTIONS]).astype(np.int8)
    ch.pc, ch.tc = apply_actions(ch.pc, ch.tc, a, np.ones(a.shape, bool), c.dyn.max_pitch_rad)
    ch.hist = np.concatenate([ch.hist, a.T[:, None, :]], axis=1)
    ok = np.ones(ch.size, bool)
    for _ in range(round(c.sp.decision_period_s / c.sp.dt_s)):
        step_nodes(ch, c)
        ok &= ~los_now(ch, c)
    return ch.take(np.nonzero(ok)[0])
