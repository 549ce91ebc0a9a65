"""The level-k training environment: encounters, a recording explorer, evaluation (DESIGN 6).

Every episode is one world of the engine (:func:`hasim.sim.engine.simulate`, the one
step loop): aircraft 0 is the trainee, the others are frozen level-(k-1) pilots that
fly the run-time greedy rule (:class:`~hasim.pilots.levelk.LevelKPolicy` or
:class:`~hasim.pilots.levelk.Level0Policy`). The trainee is an
:class:`ExploringRecorder`: a ``PilotPolicy`` that, at each decision instant (every
5 s), closes the transition started at the previous decision,

    (s, a, s', (C, S, A, P) measured at s', terminal),

and picks its next action with exploration. ``s`` and ``s'`` are the 11
action-independent network inputs (:func:`~hasim.pilots.encoding.encode_state`); the
reward components are paper eq 11's (:func:`~hasim.pilots.training.reward.reward_components`),
weighted only when patterns are built. A transition is terminal when the trainee is
no longer active at s' (it passed its destination or left the box): nothing follows,
so there is no bootstrap. An episode stops recording at its world's ``t_end`` (the
last CPA time plus a tail, 60 s by default); the last transition is then stored as
non-terminal (truncation, the target bootstraps).

Encounters come from :func:`hasim.scenarios.encounters.generate_encounters`, a share
with two intruders (padded worlds mix N = 2 and N = 3 in one batch: the third slot of
a single encounter is an inactive copy of the ownship).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.pilots.actions import N_ACTIONS, STRAIGHT
from hasim.pilots.base import DecisionContext, PilotPolicy, PilotSet
from hasim.pilots.encoding import STATE_DIM, EncodingMode, encode_all_actions, encode_state
from hasim.pilots.levelk import DEFAULT_GOAL_ANGLE_RAD, in_goal_region
from hasim.pilots.mlp import QFunction
from hasim.pilots.observation import Observation, ObservationParams, observe
from hasim.pilots.training.reward import N_COMPONENTS, RewardParams, reward_components
from hasim.scenarios.encounters import EncounterParams, generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.metrics import polyline_offsets
from hasim.sim.params import SimParams
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = [
    "Encounters",
    "ExploringRecorder",
    "PairOutcome",
    "SelectFn",
    "Transitions",
    "boltzmann_select",
    "encounter_batch",
    "episode_duration_s",
    "epsilon_select",
    "los_worlds",
    "run_episodes",
    "run_pair",
]

SelectFn = Callable[[FloatArray, BoolArray, np.random.Generator], IntArray]
"""``select(q (B, 5), detected (B,), rng) -> (B,)``: exploratory actions from the
network's values (``QFunction.value``: Q, or h(Q) when trained through the value
rescaling; greedy choices are the same); ``detected`` marks decisions with an
intruder detected (status 1)."""


@dataclass(frozen=True)
class Encounters:
    """A batch of encounter worlds: state, plans and each world's last CPA time (s)."""

    state: AircraftState
    plan: FlightPlan
    t_cpa_s: FloatArray

    @property
    def n(self) -> int:
        """Number of worlds."""
        return self.state.n_worlds


_PLAN_FIELDS = ("start", "waypoints", "n_waypoints")


def _pad(state: AircraftState, plan: FlightPlan, n: int) -> tuple[AircraftState, FlightPlan]:
    """Pad to ``n`` aircraft slots with inactive copies of aircraft 0."""
    extra = n - state.n_aircraft
    if extra <= 0:
        return state, plan

    def rep(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x, np.repeat(x[:, :1], extra, axis=1)], axis=1)

    fields = ("pos", "vel", "speed", "psi", "theta", "psi_cmd", "theta_cmd", "vel_cmd")
    new = {f: rep(getattr(state, f)) for f in fields}
    new |= {"kind": rep(state.kind), "wp_index": rep(state.wp_index), "level": rep(state.level)}
    active = np.concatenate([state.active, np.zeros((state.n_worlds, extra), bool)], axis=1)
    padded = state.replace(active=active, **new)
    return padded, FlightPlan(rep(plan.start), rep(plan.waypoints), rep(plan.n_waypoints))


def encounter_batch(
    n: int,
    rng: np.random.Generator,
    p_multi: float = 0.0,
    params: EncounterParams | None = None,
) -> Encounters:
    """``n`` random encounters (DESIGN 8.1); a share ``p_multi`` has two intruders.

    The number of two-intruder worlds is binomial(n, p_multi) drawn from ``rng``; they
    come after the single ones (worlds never interact, so the order is irrelevant).
    """
    n2 = int(rng.binomial(n, p_multi)) if p_multi > 0 else 0
    one = generate_encounters(n - n2, rng, params, n_intruders=1)
    if n2 == 0:
        return Encounters(one.state, one.plan, one.t_cpa_s.max(axis=1))
    two = generate_encounters(n2, rng, params, n_intruders=2)
    s1, p1 = _pad(one.state, one.plan, 3)
    cat = {
        f: np.concatenate([getattr(s1, f), getattr(two.state, f)])
        for f in s1.__dataclass_fields__
        if f not in ("t", "alert")  # (encounters have no DAA alerting)
    }
    state = AircraftState(t=0.0, **cat)
    start, waypoints, n_wp = (
        np.concatenate([getattr(p1, f), getattr(two.plan, f)]) for f in _PLAN_FIELDS
    )
    plan = FlightPlan(start, waypoints, n_wp)  # (encounters: no level-off, no tracks)
    t_cpa = np.concatenate([one.t_cpa_s.max(axis=1), two.t_cpa_s.max(axis=1)])
    return Encounters(state, plan, t_cpa)


@dataclass(frozen=True)
class Transitions:
    """Recorded transitions: s (B, 11), a (B,), s' (B, 11), (C, S, A, P) (B, 4), terminal,
    world index (B,), the time of s (B,), s, and whether s and s' are in the goal region
    (:func:`~hasim.pilots.levelk.in_goal_region`, from the raw angles) (B,), (B,)."""

    obs: FloatArray
    action: IntArray
    next_obs: FloatArray
    components: FloatArray
    terminal: BoolArray
    world: IntArray
    t: FloatArray
    goal: BoolArray
    next_goal: BoolArray

    def __len__(self) -> int:
        return int(self.action.shape[0])


class ExploringRecorder:
    """Trainee policy: explores and records a transition at every decision (module doc).

    Args:
        q: the trainee's current Q-function.
        obs_params: observation parameters (distance horizon).
        encoding: network input mode.
        select: exploratory action choice from Q-values (:data:`SelectFn`).
        t_end: (W,) time after which a world records no new transition, s.
        reward_params: regions of the reward terms.
        slot: the trainee's aircraft index in every world.
        goal_rule: fly straight (no exploration) in the goal region, as the run-time
            :class:`~hasim.pilots.levelk.LevelKPolicy` does.
        goal_angle_rad: angle tolerance of the goal region, rad.
    """

    name = "trainee"

    def __init__(
        self,
        q: QFunction,
        obs_params: ObservationParams,
        encoding: EncodingMode,
        select: SelectFn,
        t_end: FloatArray,
        reward_params: RewardParams | None = None,
        slot: int = 0,
        goal_rule: bool = True,
        goal_angle_rad: float = DEFAULT_GOAL_ANGLE_RAD,
    ) -> None:
        self.q, self.obs_params, self.encoding, self.select = q, obs_params, encoding, select
        self.goal_rule, self.goal_angle_rad = goal_rule, goal_angle_rad
        self.t_end = np.asarray(t_end, np.float64)
        self.reward_params = RewardParams() if reward_params is None else reward_params
        self.slot = slot
        self.reset_buffers(len(self.t_end))

    def reset_buffers(self, n_worlds: int) -> None:
        """Forget the pending decision and every recorded transition."""
        self._prev_obs: Observation | None = None
        self._pending = np.zeros(n_worlds, bool)
        self._s = np.zeros((n_worlds, STATE_DIM))
        self._a = np.full(n_worlds, STRAIGHT, np.int64)
        self._t = np.zeros(n_worlds)
        self._g = np.zeros(n_worlds, bool)
        self._chunks: list[tuple[Any, ...]] = []

    def reset(self, state: AircraftState) -> None:
        """Start a run (called by the engine)."""
        if state.n_worlds != len(self.t_end):
            raise ValueError("recorder: t_end has one entry per world")
        self.reset_buffers(state.n_worlds)

    def _close(self, obs: Observation, state: AircraftState) -> None:
        """Store the pending transitions with s' = ``obs`` (of ``state``)."""
        if self._prev_obs is None or not self._pending.any():
            return
        k = self.slot
        comps = reward_components(self._prev_obs, obs, state, self.reward_params)[:, k]
        nxt = encode_state(obs, self.encoding)[:, k]
        idx = np.flatnonzero(self._pending)
        term = ~state.active[idx, k]
        goal = in_goal_region(obs, self.goal_angle_rad)[idx, k]
        self._chunks.append(
            (
                self._s[idx],
                self._a[idx],
                nxt[idx],
                comps[idx],
                term,
                idx,
                self._t[idx],
                self._g[idx],
                goal,
            )
        )
        self._pending[:] = False

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """Close the pending transitions, then explore from this decision instant."""
        st = ctx.state
        obs = ctx.observation(self.obs_params)
        self._close(obs, st)
        k = self.slot
        rec = st.active[:, k] & (st.t <= self.t_end + 1e-9)
        out = np.full(ctx.controlled.shape, STRAIGHT, np.int8)
        idx = np.flatnonzero(rec)
        if idx.size:
            x = encode_all_actions(obs, self.encoding)[idx, k]
            act = self.select(self.q.value(x), obs.status[idx, k] == 1, ctx.rng)
            goal = in_goal_region(obs, self.goal_angle_rad)[idx, k]
            if self.goal_rule:
                act = np.where(goal, STRAIGHT, act)
            self._g[idx] = goal
            out[idx, k] = act
            self._s[idx] = encode_state(obs, self.encoding)[idx, k]
            self._a[idx] = act
            self._t[idx] = st.t
            self._pending[idx] = True
        self._prev_obs = obs
        return out

    def finish(self, final_state: AircraftState, plan: FlightPlan) -> Transitions:
        """Close what is still pending after the run; return every recorded transition.

        A world whose trainee became inactive after its last decision (when no trainee
        was left anywhere, the engine calls no decision) gets its terminal transition
        here; one still active has been truncated by the run's duration and is dropped.
        """
        k = self.slot
        self._pending &= ~final_state.active[:, k]
        if self._pending.any() and self._prev_obs is not None:
            prev = np.full(final_state.active.shape, STRAIGHT, np.int8)
            prev[:, k] = self._a
            self._close(observe(final_state, plan, self.obs_params, prev), final_state)
        if not self._chunks:
            z = np.zeros((0, STATE_DIM))
            e, b = np.zeros(0, np.int64), np.zeros(0, bool)
            return Transitions(z, e, z, np.zeros((0, N_COMPONENTS)), b, e, z[:, 0], b, b)
        c = [np.concatenate(parts) for parts in zip(*self._chunks, strict=True)]
        return Transitions(
            c[0],
            c[1].astype(np.int64),
            c[2],
            c[3],
            c[4].astype(bool),
            c[5].astype(np.int64),
            c[6],
            c[7].astype(bool),
            c[8].astype(bool),
        )


def episode_duration_s(t_end: FloatArray, sim: SimParams) -> float:
    """Whole decision periods covering the last ``t_end`` plus one decision, s (the
    length of training and validation episodes; the RL environment's encounters too)."""
    per = sim.decision_period_s
    return float((np.ceil(float(np.max(t_end, initial=0.0)) / per) + 1) * per)


def run_episodes(
    enc: Encounters,
    recorder: ExploringRecorder,
    opponent: PilotPolicy,
    rng: np.random.Generator,
    sim: SimParams | None = None,
) -> Transitions:
    """Simulate the batch with the trainee in slot 0 and ``opponent`` everywhere else.

    The run lasts until every world's ``recorder.t_end`` has passed (plus one decision).
    """
    base = SimParams(saa_equipped="none") if sim is None else sim
    params = SimParams(
        **{f: getattr(base, f) for f in base.__dataclass_fields__ if f != "duration_s"},
        duration_s=episode_duration_s(recorder.t_end, base),
    )
    assign = np.ones(enc.state.active.shape, np.int64)
    assign[:, recorder.slot] = 0
    res = simulate(enc.state, enc.plan, params, PilotSet((recorder, opponent), assign), rng)
    return recorder.finish(res.final_state, enc.plan)


def los_worlds(pair_w: IntArray, pair_i: IntArray, pair_los: IntArray, n: int) -> BoolArray:
    """(n,) worlds where aircraft 0 had at least one LoS with any other aircraft."""
    hit = np.zeros(n, bool)
    hit[pair_w[(pair_i == 0) & (pair_los > 0)]] = True
    return hit


@dataclass(frozen=True)
class PairOutcome:
    """Per world: aircraft 0 lost separation with any other (W,); its mean deviation from
    the planned track (W,), m (:class:`~hasim.sim.metrics.MetricsSummary.deviation_m`,
    horizontal); its final height above its planned line (W,), m
    (:func:`hasim.sim.metrics.polyline_offsets`)."""

    los: BoolArray
    deviation_m: FloatArray
    alt_offset_m: FloatArray


def run_pair(
    own: PilotPolicy,
    other: PilotPolicy | None,
    enc: Encounters,
    rng: np.random.Generator,
    tail_s: float = 120.0,
    sim: SimParams | None = None,
) -> PairOutcome:
    """Fly aircraft 0 with ``own`` and the others with ``other``; LoS and deviation.

    ``other`` None (or ``own`` itself) flies every aircraft with ``own``. The run lasts
    the last CPA time plus ``tail_s`` (whole decision periods).
    """
    base = SimParams(saa_equipped="none") if sim is None else sim
    params = SimParams(
        **{f: getattr(base, f) for f in base.__dataclass_fields__ if f != "duration_s"},
        duration_s=episode_duration_s(enc.t_cpa_s + tail_s, base),
    )
    if other is None or other is own:
        pilots = PilotSet((own,), np.zeros(enc.state.active.shape, np.int64))
    else:
        assign = np.ones(enc.state.active.shape, np.int64)
        assign[:, 0] = 0
        pilots = PilotSet((own, other), assign)
    res = simulate(enc.state, enc.plan, params, pilots, rng)
    m = res.metrics
    line = np.stack([enc.state.pos[:, 0], enc.plan.final_target()[:, 0]], axis=1)
    _, _, z_off = polyline_offsets(res.final_state.pos[:, 0], line)
    return PairOutcome(
        los_worlds(m.pair_w, m.pair_i, m.pair_los_events, enc.n), m.deviation_m[:, 0], z_off
    )


def epsilon_select(epsilon: float, epsilon_cruise: float | None = None) -> SelectFn:
    """Epsilon-greedy choice (greedy ties to the lowest index).

    ``epsilon`` applies to decisions with a detected intruder, ``epsilon_cruise``
    (default: the same) to the others.
    """
    e_cruise = epsilon if epsilon_cruise is None else epsilon_cruise

    def select(q: FloatArray, detected: BoolArray, rng: np.random.Generator) -> IntArray:
        eps = np.where(detected, epsilon, e_cruise)
        explore = rng.random(q.shape[0]) < eps
        rand = rng.integers(0, N_ACTIONS, q.shape[0])
        return np.where(explore, rand, np.argmax(q, axis=-1)).astype(np.int64)

    return select


def boltzmann_select(temperature: float, temperature_cruise: float | None = None) -> SelectFn:
    """Softmax choice ``P(a) ~ exp(v(a) / T)``, T in the units of the values passed (per
    decision kind as in :func:`epsilon_select`)."""
    t_cruise = temperature if temperature_cruise is None else temperature_cruise

    def select(q: FloatArray, detected: BoolArray, rng: np.random.Generator) -> IntArray:
        temp = np.maximum(np.where(detected, temperature, t_cruise), 1e-12)[:, None]
        z = np.exp((q - q.max(axis=-1, keepdims=True)) / temp)
        cdf = np.cumsum(z / z.sum(axis=-1, keepdims=True), axis=-1)
        u = rng.random((q.shape[0], 1))
        drawn: IntArray = np.minimum((u >= cdf).sum(axis=-1), N_ACTIONS - 1).astype(np.int64)
        return drawn

    return select
