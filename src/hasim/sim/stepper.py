"""The step loop, one step at a time (DESIGN 2-7): what :func:`hasim.sim.engine.simulate` runs.

A :class:`Stepper` holds one run in progress: the state, the pilots' previous actions,
the SAA latches, the metrics and the recorder. Each :meth:`Stepper.step` advances
every world by ``dt``:

1. every ``decision_period_s`` the pilots decide (one vectorised call per policy)
   and their actions change the manned commands (:mod:`hasim.pilots.actions`);
2. UAS compute their waypoint-guidance velocity; every SAA-equipped aircraft runs
   detection and, when in conflict, its resolver (:mod:`hasim.saa`) every step;
3. the dynamics are integrated exactly (:mod:`hasim.dynamics.integrate`);
4. waypoints advance, aircraft that finish or leave the box become inactive;
5. the metrics and the recorder take the new state.

:func:`~hasim.sim.engine.simulate` steps it to the end; the RL environment
(:mod:`hasim.env`) steps it one decision period at a time, its agents' actions
given by a policy of the :class:`~hasim.pilots.base.PilotSet` like any other, so an
environment episode is the same computation as a run.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from hasim.dynamics.integrate import step_dynamics
from hasim.dynamics.state import (
    MANNED,
    UAS,
    AircraftState,
    FlightPlan,
    heading_pitch_on_rows,
)
from hasim.dynamics.tracks import TrackPlayer
from hasim.geometry.pruning import candidate_pairs
from hasim.kernels import import_kernels
from hasim.pilots.actions import STRAIGHT, apply_actions
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.dynamic import with_current_levels
from hasim.saa.base import Resolver
from hasim.saa.daa import DaaMonitor
from hasim.saa.detection import sense_and_avoid, sense_and_avoid_compiled
from hasim.saa.envelope import Envelope
from hasim.saa.registry import resolver_from_params
from hasim.sim.level_off import LevelOff
from hasim.sim.metrics import MetricsAccumulator
from hasim.sim.motion import (
    Finish,
    finished_manned,
    fly_and_retire,
    outside_box,
    plan_velocity,
    sequence_waypoints,
    uas_command,
)
from hasim.sim.params import SimParams
from hasim.sim.recorder import Recorder
from hasim.sim.result import SimResult
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = ["Stepper"]

_BRUTE_PAIRS_PER_WORLD = 4096
"""Ordered (own, intruder) pairs per world above which SAA detection uses pruned candidates.

Few owners (3 UAS among 191 aircraft) or small worlds (Monte Carlo encounters) are
cheapest as all (own, intruder) pairs; many owners ("all" equipped) go through the
swept-box candidates of :func:`hasim.geometry.pruning.candidate_pairs`, which return
every pair that can come within the zone's bounding cylinder within the look-ahead.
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
    return Envelope.of_bounds(
        np.stack(
            [
                np.where(uas, dyn.uas_min_speed_mps, state.speed),
                np.where(uas, dyn.uas_max_speed_mps, state.speed),
                np.where(uas, -dyn.uas_max_descent_mps, -vz_m),
                np.where(uas, dyn.uas_max_climb_mps, vz_m),
            ]
        )
    )


def _decide(
    state: AircraftState,
    plan: FlightPlan,
    pilots: PilotSet,
    prev_action: Any,
    rng: np.random.Generator,
    max_pitch: float,
    per_world: bool,
    kernels: Literal["numpy", "compiled"] = "numpy",
) -> tuple[AircraftState, Any]:
    """Every policy decides for its aircraft; the actions update the manned commands."""
    manned = state.active & (state.kind == MANNED)
    actions = np.full(state.active.shape, STRAIGHT, dtype=np.int8)
    any_ctrl = np.zeros_like(manned)
    cache: dict[Any, Any] = {}
    for k, policy in enumerate(pilots.policies):
        ctrl = manned & (pilots.assignment == k)
        if not ctrl.any():
            continue
        ctx = DecisionContext(state, plan, ctrl, prev_action, rng, cache, per_world, kernels)
        actions = np.where(ctrl, policy.decide(ctx), actions).astype(np.int8)
        any_ctrl |= ctrl
    if kernels == "compiled":  # the same bits in one loop (hasim.pilots.actions_kernel)
        psi_cmd, theta_cmd = import_kernels("hasim.pilots.actions_kernel").apply_actions(
            state.psi_cmd, state.theta_cmd, actions, any_ctrl, float(max_pitch)
        )
    else:
        psi_cmd, theta_cmd = apply_actions(
            state.psi_cmd, state.theta_cmd, actions, any_ctrl, max_pitch
        )
    prev = np.where(any_ctrl, actions, prev_action).astype(np.int8)
    state = state.replace(psi_cmd=psi_cmd, theta_cmd=theta_cmd)
    return with_current_levels(state, pilots), prev


class Stepper:
    """One run of the step loop in progress (module doc); :meth:`step` advances ``dt``.

    Args:
        state: initial state (W worlds of N slots); validated, every policy reset.
        plan: flight plans.
        params: simulation parameters.
        pilots: the policy of every manned aircraft.
        rng: the only source of randomness (pilot exploration, if any).
        recorder: optional trajectory recorder (snapshots every ``recorder.every_s``).
        world_steps: per world, the step after which it ends (its state and metrics
            kept in :attr:`ended`, its aircraft made inactive); None: every world
            runs ``params.n_steps``.
        metrics: False: no metrics are kept (a run flown only for its ``recorder``,
            which then gets no aircraft in LoS; :meth:`result` and :attr:`ended` are
            not available). The motion is the same.

    Attributes:
        state: the current state.
        k: steps done.
        n_steps: steps of the whole run.
        prev_action: (W, N) each pilot's last action code.
        metrics: the metrics accumulated so far (None without metrics).
        ended: results of the worlds of ``world_steps`` that have ended.
        timings_s: wall time per phase so far (benchmarks only).
    """

    def __init__(
        self,
        state: AircraftState,
        plan: FlightPlan,
        params: SimParams,
        pilots: PilotSet,
        rng: np.random.Generator,
        recorder: Recorder | None = None,
        world_steps: Sequence[int] | None = None,
        metrics: bool = True,
    ) -> None:
        state.validate()
        tracks = plan.tracks
        self._tracks = TrackPlayer(tracks) if tracks is not None and tracks.tracked.any() else None
        self._tracked = np.zeros_like(state.active) if tracks is None else tracks.tracked
        if self._tracks is not None:  # (a track may start later: inactive until then)
            state = self._tracks.apply(state)
        elif params.kernels == "compiled":  # the arrays as the fused tail takes them
            state = state.canonical()
            self._tracked = np.ascontiguousarray(self._tracked, dtype=bool)
        for policy in pilots.policies:
            policy.reset(state)
        self.state, self.plan, self.params, self.pilots, self.rng = state, plan, params, pilots, rng
        self.recorder = recorder
        self.per_world = world_steps is not None
        self.n_steps = params.n_steps if world_steps is None else max(world_steps)
        self._ends: dict[int, list[int]] = {}  # step -> the worlds that end there (not last)
        for w, n_w in enumerate(world_steps or ()):
            if n_w < self.n_steps:
                self._ends.setdefault(n_w, []).append(w)
        self.ended: dict[int, SimResult] = {}
        self._resolver = resolver_from_params(params.saa)
        self.metrics = MetricsAccumulator(state, plan, params) if metrics else None
        self._no_los = np.zeros(state.active.shape, bool)
        self.prev_action: Int8Array = np.full(state.active.shape, STRAIGHT, dtype=np.int8)
        self._latched: IntArray = np.full(state.active.shape, -1, dtype=np.int64)
        self._compiled = params.kernels == "compiled"
        self._guidance: Any = None  # hasim.saa.guidance_kernel on the compiled path
        self._dynamics: Any = None  # hasim.dynamics.dynamics_kernel on the compiled path
        self._tail: Any = None  # hasim.sim.tail_kernel: compiled, without recorded tracks
        if self._compiled:
            self._guidance = import_kernels("hasim.saa.guidance_kernel")
            self._dynamics = import_kernels("hasim.dynamics.dynamics_kernel")
            if self._tracks is None:
                self._tail = import_kernels("hasim.sim.tail_kernel")
        # the compiled scan finds its own pairs
        self._saa_pairs = (
            None if self._compiled else _SaaPairs(state, _equipped(state, params), params)
        )
        self._envelope = _envelope(state, params)
        self._finish = Finish.of(plan)
        wp, n_wp = plan.waypoints, plan.n_waypoints
        self._plan_arrays = (np.ascontiguousarray(wp, float), np.ascontiguousarray(n_wp, np.int64))
        self._uas = state.kind == UAS
        self._has_uas = bool(self._uas.any())
        self._manned = state.kind == MANNED
        self._rec_every = max(1, round(recorder.every_s / params.dt_s)) if recorder else 0
        self.daa = (
            None
            if params.daa is None
            else DaaMonitor(state, params.daa, params.dt_s, self._tracks, self._compiled)
        )
        if self.daa is not None:
            state = self.daa.update(state)
        self.state = state
        phases = ("decide", "saa", "dynamics", "metrics", "record")
        self.timings_s: dict[str, float] = dict.fromkeys(phases, 0.0)
        if recorder is not None:
            recorder.record(state, self.in_los)
        self._t0 = state.t
        self.k = 0
        self._level_off = LevelOff.of(state, plan, params)

    @property
    def decision_due(self) -> bool:
        """The next :meth:`step` starts with a pilot decision."""
        return self.k % self.params.decide_every == 0

    def step(self) -> None:
        """Advance every world by ``dt`` (module doc, 1-5)."""
        state, params, k = self.state, self.params, self.k
        dyn = params.dynamics
        c0 = time.perf_counter()
        if k % params.decide_every == 0:
            state, self.prev_action = _decide(
                state, self.plan, self.pilots, self.prev_action, self.rng,
                dyn.max_pitch_rad, self.per_world, params.kernels,
            )  # fmt: skip
        if self._level_off is not None:
            state = self._level_off.capture(state)
        c1 = time.perf_counter()
        v_plan = plan_velocity(state, self.plan, params, self._guidance)
        equipped = _equipped(state, params)
        psi_eff, theta_eff = state.psi_cmd, state.theta_cmd
        if equipped.any():
            v_cmd, self._latched = _saa(
                state, equipped, v_plan, self._latched, self._saa_pairs, self._resolver,
                params, self._envelope,
            )  # fmt: skip
            resolving = self._manned & (self._latched >= 0)
            if resolving.any():
                psi_eff, theta_eff = heading_pitch_on_rows(
                    v_cmd, resolving, psi_eff, theta_eff, dyn.max_pitch_rad
                )
        else:
            v_cmd = v_plan
        prev = state
        if self._tail is not None:  # steps 3-4 in one compiled call, the same bits
            c2 = time.perf_counter()
            state, clipped, uas_done, self._latched = fly_and_retire(
                state, psi_eff, theta_eff, v_cmd, self._uas, *self._plan_arrays, params,
                self._finish, self._tracked, self._latched, self._tail, self._has_uas,
            )  # fmt: skip
        else:
            vel_cmd = uas_command(v_cmd, state, self._uas, dyn, self._dynamics)
            c2 = time.perf_counter()
            state, clipped = step_dynamics(
                state, params.dt_s, dyn, psi_eff, theta_eff, vel_cmd, compiled=self._compiled
            )
            if self._tracks is not None:  # recorded tracks are flown open loop
                state = self._tracks.apply(state)
            uas = self._uas
            wp_index, reached = sequence_waypoints(state, prev, self.plan, params, self._guidance)
            uas_done = reached & uas & prev.active & ~self._tracked
            wp_index = np.where(uas & prev.active, wp_index, state.wp_index)
            finished = finished_manned(state, self._finish, self._guidance) & ~self._tracked
            gone = outside_box(state, params) | uas_done | finished
            state = state.replace(wp_index=wp_index, active=state.active & ~gone)
            self._latched = np.where(state.active, self._latched, -1)
        if self.daa is not None:
            state = self.daa.update(state)
        c3 = time.perf_counter()
        if self.metrics is not None:
            self.metrics.update(prev, state, clipped, uas_done, params.dt_s)
        c4 = time.perf_counter()
        if self.recorder is not None and (k + 1) % self._rec_every == 0:
            self.recorder.record(state, self.in_los)
        if k + 1 in self._ends:
            stop = self._ends[k + 1]
            if self.metrics is not None:
                kept = SimResult(
                    state, self.metrics.summary(state, self._t0), k + 1, self.timings_s,
                    self.daa,
                )  # fmt: skip
                self.ended.update({w: kept.world(w) for w in stop})
            still = state.active.copy()
            still[stop] = False
            if self._tracks is not None:
                self._tracks.stop(stop)
            state = state.replace(active=still)
            self._latched = np.where(still, self._latched, -1)
        c5 = time.perf_counter()
        timings = self.timings_s
        timings["decide"] += c1 - c0
        timings["saa"] += c2 - c1
        timings["dynamics"] += c3 - c2
        timings["metrics"] += c4 - c3
        timings["record"] += c5 - c4
        self.state = state
        self.k = k + 1

    @property
    def in_los(self) -> BoolArray:
        """(W, N) aircraft in LoS now, for the recorder (none without metrics)."""
        return self._no_los if self.metrics is None else self.metrics.in_los

    def result(self) -> SimResult:
        """The run so far as a :class:`~hasim.sim.result.SimResult` (every world).

        Raises:
            RuntimeError: the stepper keeps no metrics.
        """
        if self.metrics is None:
            raise RuntimeError("Stepper.result: this run keeps no metrics (metrics=False)")
        return SimResult(
            self.state, self.metrics.summary(self.state, self._t0), self.k, self.timings_s,
            self.daa,
        )  # fmt: skip
