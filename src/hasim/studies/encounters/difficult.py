"""The "difficult to resolve" oracle (issue 5, DESIGN 8.1; paper IV-A, Fig. 5).

An (encounter, distance horizon) pair is *difficult* when no joint sequence of pilot
actions avoids a loss of separation (LoS: horizontal < 5 nm and vertical < 1000 ft at
a 1 s step, as :mod:`hasim.sim.metrics` checks). The sequences start at the first
decision instant ``t_d`` at which either pilot detects the other
(:func:`hasim.pilots.observation.observe`) while both fly straight (every action
"straight", level-0); a LoS at or before ``t_d`` makes the encounter difficult, a
straight flight that never loses separation makes it not difficult. From ``t_d`` each
pilot picks one of the five actions every 5 s (25 joint actions per decision) and
the aircraft move with the simulator's arithmetic (:mod:`hasim.dynamics.integrate`:
exact lags, Simpson positions, 1 s steps).

The search is exact on this tree (argument in ``docs/difficult.md``). Breadth-first
over decisions, vectorised over (world, node); a node is the state at a decision
instant after a prefix of joint actions. A node is

* **safe** when its *hold* continuation (all later actions "straight") has no LoS
  until :func:`~hasim.studies.encounters.search.far_safe` proves that none can
  follow: the world has an escape;
* **dead** when every continuation has a LoS, by a sound bound: over the steps
  ``s`` after the node every continuation stays within ``(V0 + V1) Dhat(s)``
  horizontally of the hold path (lag-filtered 45 deg command steps, plus the pitch
  effect on the horizontal speed), and its altitude difference between the exact
  all-up/all-down pitch extremes (the lag is monotone). On a run of consecutive
  steps where even the farthest continuation is horizontally inside, each step needs
  1000 ft vertically; if the extremes forbid "above" at one step of the run and
  "below" at another, no continuation escapes (no 1 s step moves 2000 ft);
* **open** otherwise: its children (next joint action, 5 s integrated; a LoS in
  them kills the child) are searched. Children are tried in stages ranked by the
  straight-line miss of their commanded velocities; the order affects speed only.

A world is resolvable once a node is safe, difficult when no node is left open.
Assumptions (checked): 2 active manned aircraft per world; heading errors
``|wrap(psi - psi_cmd)|`` <= 135 deg (later errors stay below 180 deg, the lag is
linear in the commands). Nodes that might reach the altitude box within the dead
test's horizon are never declared dead. A hold continuation not certified within
``max_time_s`` is not safe (its node stays open). Worlds still open after ``max_depth``
decisions, or whose straight flight is undecided after ``max_time_s``, are UNDECIDED
and labelled not difficult (none in 3 x 5000 random encounters).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import MANNED, AircraftState, FlightPlan
from hasim.geometry.angles import wrap_pi
from hasim.pilots.actions import N_ACTIONS, STRAIGHT
from hasim.pilots.observation import ObservationParams, observe
from hasim.studies.encounters.search import (
    N_JOINT,
    Nodes,
    SearchContext,
    SearchParams,
    children,
    deviation_table,
    evaluate_nodes,
    far_safe,
    joint_scores,
    los_now,
    step_nodes,
)
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray
from hasim.units import nm_to_m

__all__ = [
    "ESCAPE",
    "HOPELESS",
    "LOS_FIRST",
    "NO_LOS",
    "REASON_NAMES",
    "UNDECIDED",
    "DifficultResult",
    "SearchParams",
    "label_difficult",
]

NO_LOS, LOS_FIRST, ESCAPE, HOPELESS, UNDECIDED = 0, 1, 2, 3, 4
"""Reason codes: straight flight never loses separation / LoS at or before detection
(difficult) / escape found / every sequence proved to lose separation (difficult) /
search limits reached (labelled not difficult)."""
REASON_NAMES: tuple[str, ...] = ("no_los", "los_first", "escape", "hopeless", "undecided")
"""Names of the reason codes, in code order (as ``summary.json`` and the tables write them)."""


@dataclass(frozen=True)
class DifficultResult:
    """Outcome of :func:`label_difficult` for W worlds.

    Attributes:
        difficult: (W,) the label.
        reason: (W,) int8 reason code (NO_LOS, LOS_FIRST, ESCAPE, HOPELESS, UNDECIDED).
        t_detect_s: (W,) state time of the first detection, s (NaN if none).
        escape: (W, max_depth + 1, 2) int8 actions of pilots 0 and 1 at the decisions
            from ``t_detect_s`` (ESCAPE worlds; "straight" for ever after); -1 pads.
        depth: (W,) decisions searched before the world was decided.
        n_nodes: nodes evaluated in total.
    """

    difficult: BoolArray
    reason: Int8Array
    t_detect_s: FloatArray
    escape: Int8Array
    depth: IntArray
    n_nodes: int


def _detected(
    nodes: Nodes, state: AircraftState, plan: FlightPlan, obs: ObservationParams,
    vel: FloatArray | None = None,
) -> BoolArray:  # fmt: skip
    """(2, B) pilot i of each node detects the other now (its own observation, status 1).

    ``vel`` (B, 2, 3) replaces the nodes' velocities (the initial state's, before any
    step recomputed them from heading and pitch). The nodes need not share an instant:
    the observation does not depend on the time."""
    ww = nodes.w
    st = state.replace(
        pos=np.stack([nodes.x.T, nodes.y.T, nodes.z.T], axis=-1),
        vel=vel if vel is not None else np.stack([nodes.vx.T, nodes.vy.T, nodes.vz.T], axis=-1),
        active=state.active[ww], kind=state.kind[ww],
        psi_cmd=nodes.pc.T.copy(), theta_cmd=nodes.tc.T.copy(),
    )  # fmt: skip
    lo = None if plan.level_off_m is None else plan.level_off_m[ww]
    sub = FlightPlan(plan.start[ww], plan.waypoints[ww], plan.n_waypoints[ww], lo)
    out: BoolArray = (observe(st, sub, obs, method="dense").status == 1).T
    return out


def _straight(
    state: AircraftState, plan: FlightPlan, obs: ObservationParams, c: SearchContext,
    responders: BoolArray, own_detection: bool,
) -> tuple[Int8Array, FloatArray, Nodes]:  # fmt: skip
    """Straight flight of every world until a detection, LoS, or a far-field certificate.

    The detection that ends it is a responding pilot's (``own_detection``) or either
    pilot's (the joint label); the root nodes' ``free`` says who may manoeuvre."""
    sp, w = c.sp, state.n_worlds
    reason, t_det = np.full(w, UNDECIDED, np.int8), np.full(w, np.nan)
    per = round(sp.decision_period_s / sp.dt_s)
    cur = Nodes.from_state(state)
    roots: list[Nodes] = []
    live = np.ones(w, bool)
    resp = responders[:, None]
    for k in range(round(sp.max_time_s / sp.dt_s) + 1):
        los = live & los_now(cur, c)
        reason[cur.w[los]] = LOS_FIRST
        live &= ~los
        if k % per == 0:
            t = c.t0 + k * sp.dt_s
            sees = _detected(cur, state, plan, obs, state.vel[cur.w] if k == 0 else None)
            det = live & ((sees & resp).any(axis=0) if own_detection else sees.any(axis=0))
            root = cur.take(np.nonzero(det)[0])
            may = sees[:, det] if own_detection else np.ones((2, root.size), bool)
            root.free = resp & may
            roots.append(root)
            t_det[cur.w[det]] = t
            live &= ~det
            clear = live & far_safe(cur, c)
            reason[cur.w[clear]] = NO_LOS
            live &= ~clear
            if not np.any(live):
                break
            if live.mean() < 0.8:
                cur, live = cur.take(np.nonzero(live)[0]), live[live]
        step_nodes(cur, c)
    r = Nodes.cat(roots)
    return reason, t_det, r.take(np.argsort(r.w, kind="stable"))


def _resolve(nodes: Nodes, safe: BoolArray, level: int, reason: Int8Array, esc: Int8Array) -> None:
    """Mark the worlds of safe nodes ESCAPE, recording the first safe node's actions."""
    ws = nodes.w[safe]
    ws_u, first = np.unique(ws, return_index=True)
    new = reason[ws_u] == UNDECIDED
    ws_u, rows = ws_u[new], np.nonzero(safe)[0][first[new]]
    reason[ws_u] = ESCAPE
    esc[ws_u, :level] = nodes.hist[rows]
    esc[ws_u, level] = STRAIGHT


def _allowed(nodes: Nodes) -> BoolArray:
    """(B, 25) joint actions each node may take: a pilot not ``free`` flies straight."""
    a = np.arange(N_ACTIONS)
    ok = [nodes.free[i][:, None] | (a == STRAIGHT)[None, :] for i in (0, 1)]
    out: BoolArray = (ok[0][:, :, None] & ok[1][:, None, :]).reshape(nodes.size, N_JOINT)
    return out


def label_difficult(
    state: AircraftState,
    plan: FlightPlan,
    horizon_nm: float,
    obs_params: ObservationParams | None = None,
    dyn: DynamicsParams | None = None,
    search: SearchParams | None = None,
    responders: tuple[bool, bool] = (True, True),
    own_detection: bool = False,
) -> DifficultResult:
    """Label every 2-aircraft world difficult or not (see the module docstring).

    Args:
        state: (W, 2) state of active manned aircraft (e.g. ``generate_encounters``).
        plan: flight plans (the observation's ideal-trajectory angles).
        horizon_nm: distance horizon d_h of both pilots, nm.
        obs_params: observation parameters (their horizon is replaced by ``horizon_nm``).
        dyn: dynamics parameters (default :class:`DynamicsParams`).
        search: limits of the search (default :class:`SearchParams`).
        responders: which pilots (aircraft 0, 1) manoeuvre at all; a level-0 pilot
            does not (it flies straight throughout).
        own_detection: a responding pilot manoeuvres only from its own first
            detection along the node's path (the per-pairing label); otherwise every
            responder may act from the first decision at which either pilot detects
            the other (the joint label).

    Returns:
        The :class:`DifficultResult`.

    Raises:
        ValueError: not 2 active manned aircraft per world, or a heading error above
            135 deg.
    """
    obs = dataclasses.replace(obs_params or ObservationParams(), horizon_m=nm_to_m(horizon_nm))
    dp, sp = dyn or DynamicsParams(), search or SearchParams()
    if state.n_aircraft != 2 or not np.all(state.active) or np.any(state.kind != MANNED):
        raise ValueError("difficult: need W worlds of 2 active manned aircraft")
    if np.any(np.abs(wrap_pi(state.psi - state.psi_cmd)) > 0.75 * math.pi):
        raise ValueError("difficult: heading errors above 135 deg are not supported")
    th_max = max(
        dp.max_pitch_rad,
        float(np.abs(state.theta).max(initial=0.0)),
        float(np.abs(state.theta_cmd).max(initial=0.0)),
    )
    if 2.0 * float(state.speed.max(initial=0.0)) * math.sin(th_max) * sp.dt_s >= 2 * sp.los_v_m:
        raise ValueError("difficult: vertical rates too large for the dead test")
    c = SearchContext(
        sp, dp, float(np.exp(-0.5 * sp.dt_s / dp.manned_tau_s)),
        float(np.exp(-sp.dt_s / dp.manned_tau_s)), state.t,
        deviation_table(sp, dp, th_max, 60), th_max,
    )  # fmt: skip
    w = state.n_worlds
    resp = np.asarray(responders, dtype=bool)
    if resp.shape != (2,):
        raise ValueError("difficult: responders must be two booleans (aircraft 0, 1)")
    reason, t_det, nodes = _straight(state, plan, obs, c, resp, own_detection)
    esc = np.full((w, sp.max_depth + 1, 2), -1, np.int8)
    depth = np.zeros(w, np.int64)
    n_nodes = nodes.size
    safe, dead = evaluate_nodes(nodes, c)
    _resolve(nodes, safe, 0, reason, esc)
    reason[nodes.w[dead & ~safe]] = HOPELESS
    opened = nodes.take(np.nonzero(~dead & ~safe & (reason[nodes.w] == UNDECIDED))[0])
    for level in range(1, sp.max_depth + 1):
        if opened.size == 0:
            break
        worlds = np.unique(opened.w)
        depth[worlds] = level
        score = joint_scores(opened, c).ravel()
        pid = np.repeat(np.arange(opened.size), N_JOINT)
        joint = np.tile(np.arange(N_JOINT), opened.size)
        order = np.lexsort((-score, opened.w[pid]))  # by world, best first
        pid, joint, pw = pid[order], joint[order], opened.w[pid[order]]
        rank = np.arange(pid.size) - np.searchsorted(pw, pw)
        parts: list[Nodes] = []
        cuts = (0, *sp.stages, pid.size)
        allowed = _allowed(opened)[pid, joint]
        for lo, hi in itertools.pairwise(cuts):
            sel = (rank >= lo) & (rank < hi) & (reason[pw] == UNDECIDED) & allowed
            if not np.any(sel):
                continue
            ch = children(opened, pid[sel], joint[sel], c)
            if own_detection and ch.size:
                ch.free = ch.free | (resp[:, None] & _detected(ch, state, plan, obs))
            n_nodes += ch.size
            safe, dead = evaluate_nodes(ch, c)
            _resolve(ch, safe, level, reason, esc)
            parts.append(ch.take(np.nonzero(~dead & ~safe)[0]))
        nxt = Nodes.cat(parts) if parts else opened.take(np.zeros(0, np.int64))
        nxt = nxt.take(np.nonzero(reason[nxt.w] == UNDECIDED)[0])
        stuck = worlds[reason[worlds] == UNDECIDED]
        reason[np.setdiff1d(stuck, nxt.w)] = HOPELESS
        opened = nxt.take(np.argsort(nxt.w, kind="stable"))
    difficult = (reason == LOS_FIRST) | (reason == HOPELESS)
    return DifficultResult(difficult, reason, t_det, esc, depth, n_nodes)
