"""The step loop: observe, decide, sense and avoid, integrate, measure (DESIGN 2-7).

One call simulates every world of a batched state at once. Per step (dt):

1. every ``decision_period_s`` the pilots decide (one vectorised call per policy)
   and their actions change the manned commands (:mod:`hasim.pilots.actions`);
2. UAS compute their waypoint-guidance velocity; every SAA-equipped aircraft runs
   detection and, when in conflict, its resolver (:mod:`hasim.saa`) every step;
3. the dynamics are integrated exactly (:mod:`hasim.dynamics.integrate`);
4. waypoints advance, aircraft that finish or leave the box become inactive;
5. the metrics and the recorder take the new state.

The run is a pure function of its inputs: all randomness comes from ``rng``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hasim.dynamics.integrate import clip_uas_command, step_dynamics
from hasim.dynamics.state import (
    MANNED,
    UAS,
    AircraftState,
    FlightPlan,
    heading_pitch_to_velocity,
    velocity_to_heading_pitch,
)
from hasim.geometry.pruning import candidate_pairs
from hasim.pilots.actions import STRAIGHT, apply_actions
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.dynamic import with_current_levels
from hasim.saa.base import Resolver
from hasim.saa.detection import sense_and_avoid, sense_and_avoid_compiled
from hasim.saa.envelope import Envelope
from hasim.saa.guidance import advance_waypoints, waypoint_velocity
from hasim.saa.registry import resolver_from_params
from hasim.sim.metrics import MetricsAccumulator, MetricsSummary
from hasim.sim.params import SimParams
from hasim.sim.recorder import Recorder
from hasim.sim.summary import summarize
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["RandomDrawError", "SimResult", "simulate", "simulate_worlds"]

_BRUTE_PAIRS_PER_WORLD = 4096
"""Ordered (own, intruder) pairs per world above which SAA detection uses pruned candidates.

Few owners (3 UAS among 191 aircraft) or small worlds (Monte Carlo encounters) are
cheapest as all (own, intruder) pairs; many owners ("all" equipped) go through the
swept-box candidates of :func:`hasim.geometry.pruning.candidate_pairs`, which return
every pair that can come within the zone's bounding cylinder within the look-ahead.
"""


@dataclass(frozen=True)
class SimResult:
    """Outcome of :func:`simulate`.

    Attributes:
        final_state: the state after the last step.
        metrics: accumulated metrics (arrays over worlds).
        n_steps: steps simulated.
        timings_s: wall time spent per phase (for benchmarks; not part of the result).
    """

    final_state: AircraftState
    metrics: MetricsSummary
    n_steps: int
    timings_s: dict[str, float] = field(default_factory=dict, compare=False)

    def summary(self, ids: Sequence[str], world: int = 0) -> dict[str, Any]:
        """JSON-ready summary of one world (see :func:`hasim.sim.summary.summarize`)."""
        return summarize(self, ids, world)

    def world(self, w: int) -> SimResult:
        """World ``w`` alone (W = 1), as a run of that world by itself would return it."""
        return SimResult(
            self.final_state.world(w), self.metrics.world(w), self.n_steps, self.timings_s
        )


class RandomDrawError(RuntimeError):
    """A policy drew from the generator in a batch of worlds with their own durations.

    One generator shared by several worlds cannot give each world the draws a run of
    its own would: :func:`simulate_worlds` refuses rather than return other results.
    """


class _SaaPairs:
    """Builds the ordered (world, own, intruder) pairs the SAA checks each step."""

    def __init__(self, state: AircraftState, equipped: BoolArray, params: SimParams) -> None:
        n = state.n_aircraft
        self.params = params
        n_own = int(equipped.sum(axis=1).max()) if equipped.size else 0
        self.brute = n_own * n <= _BRUTE_PAIRS_PER_WORLD
        if self.brute:
            ww, ii = np.nonzero(equipped)
            jj = np.tile(np.arange(n), ww.size)
            self.w = np.repeat(ww, n)
            self.i = np.repeat(ii, n)
            keep = self.i != jj
            self.w, self.i, self.j = self.w[keep], self.i[keep], jj[keep]

    def pairs(
        self, state: AircraftState, equipped: BoolArray, latched: IntArray
    ) -> tuple[IntArray, IntArray, IntArray]:
        """Pairs whose own aircraft is equipped and active and whose intruder is active."""
        if self.brute:
            keep = (
                equipped[self.w, self.i]
                & state.active[self.w, self.i]
                & state.active[self.w, self.j]
            )
            return self.w[keep], self.i[keep], self.j[keep]
        saa = self.params.saa
        cw, ci, cj = candidate_pairs(
            state.pos, state.vel, state.active, saa.r_h_m, saa.r_v_m, saa.lookahead_s
        )
        lw, li = np.nonzero(latched >= 0)
        lj = latched[lw, li]
        w = np.concatenate([cw, cw, lw])
        i = np.concatenate([ci, cj, li])
        j = np.concatenate([cj, ci, lj])
        keep = equipped[w, i] & state.active[w, i] & state.active[w, j]
        key = np.sort((w[keep] * state.n_aircraft + i[keep]) * state.n_aircraft + j[keep])
        if key.size > 1:  # a latched pair can also be a candidate: drop the repeat
            key = key[np.concatenate(([True], key[1:] != key[:-1]))]
        wi, j_out = np.divmod(key, state.n_aircraft)
        w_out, i_out = np.divmod(wi, state.n_aircraft)
        return w_out, i_out, j_out


def _saa(
    state: AircraftState,
    equipped: BoolArray,
    v_plan: FloatArray,
    latched: IntArray,
    saa_pairs: _SaaPairs | None,
    resolver: Resolver,
    params: SimParams,
    envelope: Envelope,
) -> tuple[FloatArray, IntArray]:
    """One SAA step: the compiled scan (``saa_pairs`` None) or the reference pair list."""
    if saa_pairs is None:
        v_cmd, lat, _ = sense_and_avoid_compiled(
            state.pos, state.vel, state.speed, equipped, state.active, v_plan, latched,
            resolver, params.saa, envelope,
        )  # fmt: skip
        return v_cmd, lat
    pw, pi, pj = saa_pairs.pairs(state, equipped, latched)
    v_cmd, lat, _ = sense_and_avoid(
        state.pos, state.vel, state.speed, equipped, v_plan, pw, pi, pj, latched,
        resolver, params.saa, envelope,
    )  # fmt: skip
    return v_cmd, lat


def _equipped(state: AircraftState, params: SimParams) -> BoolArray:
    eq: BoolArray
    if params.saa_equipped == "none":
        eq = np.zeros_like(state.active)
    elif params.saa_equipped == "all":
        eq = state.active.copy()
    else:
        eq = state.active & (state.kind == UAS)
    return eq


def _envelope(state: AircraftState, params: SimParams) -> Envelope:
    """Velocity envelope of every aircraft for the SAA (m/s).

    UAS: the speed band and climb/descent limits of the dynamics. Manned: their
    constant speed, and the vertical rate of the largest pitch command.
    """
    dyn = params.dynamics
    uas = state.kind == UAS
    vz_m = state.speed * np.sin(dyn.max_pitch_rad)
    return Envelope(
        speed_min=np.where(uas, dyn.uas_min_speed_mps, state.speed),
        speed_max=np.where(uas, dyn.uas_max_speed_mps, state.speed),
        vz_min=np.where(uas, -dyn.uas_max_descent_mps, -vz_m),
        vz_max=np.where(uas, dyn.uas_max_climb_mps, vz_m),
    )


@dataclass(frozen=True)
class _Finish:
    """What :func:`_finished_manned` needs of the (fixed) plan, computed once per run."""

    start: FloatArray
    leg: FloatArray
    length2: FloatArray

    @classmethod
    def of(cls, plan: FlightPlan) -> _Finish:
        dest = plan.final_target()[..., :2]
        start = plan.start[..., :2]
        leg = dest - start
        return cls(start, leg, np.einsum("...k,...k->...", leg, leg))


def _finished_manned(state: AircraftState, fin: _Finish) -> BoolArray:
    """Manned aircraft whose horizontal progress passed the destination's plane."""
    along = np.einsum("...k,...k->...", state.pos[..., :2] - fin.start, fin.leg)
    done: BoolArray = (state.kind == MANNED) & (fin.length2 > 0) & (along >= fin.length2)
    return done


def _outside_box(state: AircraftState, params: SimParams) -> BoolArray:
    b = params.box
    x, y = state.pos[..., 0], state.pos[..., 1]
    out: BoolArray = (x < b.x_min_m) | (x > b.x_max_m) | (y < b.y_min_m) | (y > b.y_max_m)
    return out


def _decide(
    state: AircraftState,
    plan: FlightPlan,
    pilots: PilotSet,
    prev_action: Any,
    rng: np.random.Generator,
    max_pitch: float,
    per_world: bool,
) -> tuple[AircraftState, Any]:
    """Every policy decides for its aircraft; the actions update the manned commands."""
    manned = state.active & (state.kind == MANNED)
    actions = np.full(state.active.shape, STRAIGHT, dtype=np.int8)
    any_ctrl = np.zeros_like(manned)
    cache: dict[Any, Any] = {}
    for k, policy in enumerate(pilots.policies):
        ctrl = manned & (pilots.assignment == k)
        if not np.any(ctrl):
            continue
        ctx = DecisionContext(state, plan, ctrl, prev_action, rng, cache, per_world)
        actions = np.where(ctrl, policy.decide(ctx), actions).astype(np.int8)
        any_ctrl |= ctrl
    psi_cmd, theta_cmd = apply_actions(state.psi_cmd, state.theta_cmd, actions, any_ctrl, max_pitch)
    prev = np.where(any_ctrl, actions, prev_action).astype(np.int8)
    state = state.replace(psi_cmd=psi_cmd, theta_cmd=theta_cmd)
    return with_current_levels(state, pilots), prev


def simulate(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    recorder: Recorder | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Simulate every world for ``params.duration_s`` seconds.

    Args:
        state: initial state (W worlds of N slots).
        plan: flight plans.
        params: simulation parameters.
        pilots: the policy of every manned aircraft.
        rng: the only source of randomness (pilot exploration, if any).
        recorder: optional trajectory recorder (snapshots every ``recorder.every_s``).
        progress: optional callback ``(steps_done, n_steps)``.

    Returns:
        The final state, the metrics and the phase timings.
    """
    result, _ = _simulate(state, plan, params, pilots, rng, recorder, progress, None)
    return result


def simulate_worlds(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    durations_s: Sequence[float],
    recorder: Recorder | None = None,
) -> list[SimResult]:
    """Simulate W independent worlds, each for its own duration; one result per world.

    A batch of runs in one call (issue 13, "world-batched studies"): world ``w`` is
    stepped ``round(durations_s[w] / dt)`` times, then its state and metrics are kept
    and its aircraft are made inactive, so it costs little while the longer worlds go
    on. Each returned :class:`SimResult` (W = 1) is what :func:`simulate` returns for
    that world alone with ``duration_s = durations_s[w]``: the same bits (the pilots'
    network is evaluated world by world, :class:`hasim.pilots.levelk.LevelKPolicy`,
    and every other phase is element-wise or per pair; ``tests/test_batch.py``).

    Args:
        state, plan, params, pilots: as for :func:`simulate` (``params.duration_s``
            is not used).
        rng: must not be drawn from (greedy pilots); see :class:`RandomDrawError`.
        durations_s: (W,) simulated time of each world, s.
        recorder: as for :func:`simulate`, for every world (a world that has ended
            is recorded on with its aircraft inactive).

    Raises:
        ValueError: ``durations_s`` does not have one positive duration per world.
        RandomDrawError: a policy drew random numbers (with more than one world).
    """
    if len(durations_s) != state.n_worlds or not all(d > 0 for d in durations_s):
        raise ValueError(f"simulate_worlds: need {state.n_worlds} positive durations")
    steps = [round(d / params.dt_s) for d in durations_s]
    before = rng.bit_generator.state
    result, ended = _simulate(state, plan, params, pilots, rng, recorder, None, steps)
    if state.n_worlds > 1 and rng.bit_generator.state != before:
        raise RandomDrawError(
            "a pilot policy drew random numbers: worlds batched in one call cannot each "
            "get their own draws; simulate them one by one"
        )
    return [ended[w] if w in ended else result.world(w) for w in range(state.n_worlds)]


def _simulate(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    recorder: Recorder | None,
    progress: Callable[[int, int], None] | None,
    world_steps: Sequence[int] | None,
) -> tuple[SimResult, dict[int, SimResult]]:
    """The step loop; worlds of ``world_steps`` that end early are kept in the dict."""
    state.validate()
    for policy in pilots.policies:
        policy.reset(state)
    dt = params.dt_s
    n_steps = params.n_steps if world_steps is None else max(world_steps)
    ends: dict[int, list[int]] = {}  # step -> the worlds that end there, before the last
    for w, n_w in enumerate(world_steps or ()):
        if n_w < n_steps:
            ends.setdefault(n_w, []).append(w)
    ended: dict[int, SimResult] = {}
    dyn = params.dynamics
    resolver = resolver_from_params(params.saa)
    metrics = MetricsAccumulator(state, plan, params)
    prev_action = np.full(state.active.shape, STRAIGHT, dtype=np.int8)
    latched = np.full(state.active.shape, -1, dtype=np.int64)
    compiled = params.kernels == "compiled"
    # the compiled scan finds its own pairs
    saa_pairs = None if compiled else _SaaPairs(state, _equipped(state, params), params)
    envelope = _envelope(state, params)
    finish = _Finish.of(plan)
    uas = state.kind == UAS
    manned = state.kind == MANNED
    rec_every = max(1, round(recorder.every_s / dt)) if recorder is not None else 0
    timings = {"decide": 0.0, "saa": 0.0, "dynamics": 0.0, "metrics": 0.0, "record": 0.0}
    if recorder is not None:
        recorder.record(state, metrics.in_los)
    t0 = state.t
    tick = max(1, n_steps // 100)
    for k in range(n_steps):
        c0 = time.perf_counter()
        if k % params.decide_every == 0:
            state, prev_action = _decide(
                state, plan, pilots, prev_action, rng, dyn.max_pitch_rad, world_steps is not None
            )
        c1 = time.perf_counter()
        v_plan = _plan_velocity(state, plan, params)
        equipped = _equipped(state, params)
        psi_eff, theta_eff = state.psi_cmd, state.theta_cmd
        if np.any(equipped):
            v_cmd, latched = _saa(
                state, equipped, v_plan, latched, saa_pairs, resolver, params, envelope
            )
            resolving = manned & (latched >= 0)
            if np.any(resolving):
                _, psi_r, th_r = velocity_to_heading_pitch(v_cmd)
                th_r = np.clip(th_r, -dyn.max_pitch_rad, dyn.max_pitch_rad)
                psi_eff = np.where(resolving, psi_r, psi_eff)
                theta_eff = np.where(resolving, th_r, theta_eff)
        else:
            v_cmd = v_plan
        vel_cmd = np.where(uas[..., None], clip_uas_command(v_cmd, dyn), state.vel_cmd)
        c2 = time.perf_counter()
        prev = state
        state, clipped = step_dynamics(
            state, dt, dyn, psi_eff, theta_eff, vel_cmd, compiled=compiled
        )
        wp_index, reached = advance_waypoints(
            state.pos,
            prev.pos,
            state.wp_index,
            plan.waypoints,
            plan.n_waypoints,
            params.uas_capture_radius_m,
        )
        uas_done = reached & uas & prev.active
        wp_index = np.where(uas & prev.active, wp_index, state.wp_index)
        gone = _outside_box(state, params) | uas_done | _finished_manned(state, finish)
        state = state.replace(wp_index=wp_index, active=state.active & ~gone)
        latched = np.where(state.active, latched, -1)
        c3 = time.perf_counter()
        metrics.update(prev, state, clipped, uas_done, dt)
        c4 = time.perf_counter()
        if recorder is not None and (k + 1) % rec_every == 0:
            recorder.record(state, metrics.in_los)
        if k + 1 in ends:
            stop = ends[k + 1]
            kept = SimResult(state, metrics.summary(state, t0), k + 1, timings)
            ended.update({w: kept.world(w) for w in stop})
            still = state.active.copy()
            still[stop] = False
            state = state.replace(active=still)
            latched = np.where(still, latched, -1)
        c5 = time.perf_counter()
        timings["decide"] += c1 - c0
        timings["saa"] += c2 - c1
        timings["dynamics"] += c3 - c2
        timings["metrics"] += c4 - c3
        timings["record"] += c5 - c4
        if progress is not None and ((k + 1) % tick == 0 or k + 1 == n_steps):
            progress(k + 1, n_steps)
    return SimResult(state, metrics.summary(state, t0), n_steps, timings), ended


def _plan_velocity(state: AircraftState, plan: FlightPlan, params: SimParams) -> FloatArray:
    """What each aircraft would fly without a conflict (m/s).

    UAS: waypoint guidance at cruise speed. Manned: the velocity of the pilot's
    commanded heading and pitch at its constant speed.
    """
    dyn = params.dynamics
    target = plan.current_target(state.wp_index)
    v_uas = waypoint_velocity(
        state.pos, target, state.speed, dyn.uas_max_climb_mps, dyn.uas_max_descent_mps
    )
    v_man = heading_pitch_to_velocity(state.speed, state.psi_cmd, state.theta_cmd)
    out: FloatArray = np.where((state.kind == UAS)[..., None], v_uas, v_man)
    return out
