"""The environment's engine side: agents' actions in, observations and rewards out.

:class:`EnvCore` holds one episode (one world of the engine, W = 1) and no RL library:
the PettingZoo and Gymnasium classes (:mod:`hasim.env.parallel`,
:mod:`hasim.env.single`) only translate its arrays into their dictionaries and
spaces. One environment step is one pilot decision period (paper IV-A: 5 s):

1. the agents' actions (the five of paper III-B, :mod:`hasim.pilots.actions`) are the
   decision of the engine's first step, given by a policy of the run's
   :class:`~hasim.pilots.base.PilotSet` like any other (:class:`GivenActions`); the
   aircraft that are not agents decide with their own policies at the same instant;
2. the engine (:class:`hasim.sim.stepper.Stepper`, the loop ``hasim run`` runs) steps
   ``decision_period_s / dt_s`` times;
3. each agent observes (paper III-B: the 11 action-independent network inputs,
   :func:`hasim.pilots.encoding.encode_state`) and is rewarded with paper eq 11,
   ``-(w1 C + w2 S + w3 A + w4 P)`` (:mod:`hasim.pilots.training.reward`) between the
   observation it acted on and this one: the transition the level-k training records
   (:class:`hasim.pilots.training.env.ExploringRecorder`).

An agent is *terminated* when its aircraft becomes inactive (it passed its destination
or left the box) and every agent is *truncated* when the episode's simulated time is
over. Everything is vectorised over the aircraft; every draw comes from the episode's
generator, so an episode is a pure function of (configuration, seed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from hasim.dynamics.state import MANNED
from hasim.env.scenes import (
    Kernels,
    Scene,
    airspace_scene,
    encounter_scene,
    file_scene,
    load_file,
)
from hasim.pilots.actions import N_ACTIONS, STRAIGHT
from hasim.pilots.base import DecisionContext, PilotPolicy, PilotSet
from hasim.pilots.encoding import EncodingMode, encode_state
from hasim.pilots.levelk import obs_params_for
from hasim.pilots.observation import Observation, observe
from hasim.pilots.training.reward import RewardParams, RewardWeights, reward, reward_components
from hasim.scenarios.encounters import EncounterParams
from hasim.scenarios.schema import ScenarioConfig
from hasim.sim.result import SimResult
from hasim.sim.stepper import Stepper
from hasim.studies.airspace.run import AirspaceRunConfig
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = ["EnvConfig", "EnvCore", "GivenActions", "StepOut"]


@dataclass(frozen=True)
class EnvConfig:
    """What an environment flies (docs/env.md).

    Attributes:
        scenario: ``"encounter"`` (default), ``"airspace"``, a scenario file's path or a
            :class:`~hasim.scenarios.schema.ScenarioConfig` (:mod:`hasim.env.scenes`).
        horizon_nm: the agents' distance horizon, nm (paper: 5, 7.5, 10), also the
            horizon of the named policies of ``others``.
        encoding: ``"sign"`` (paper) or ``"continuous"`` observations.
        agents: ``"manned"`` (every manned aircraft), ``"own"`` (the encounter's ownship)
            or the ids of the manned aircraft that are agents.
        others: the pilot of every manned aircraft that is not an agent: a name of
            :func:`hasim.pilots.registry.known_pilots` or a policy; None: the scenario's
            own pilots (level-0 in an encounter, the study's levels in the airspace, the
            file's ``pilot`` fields).
        n_intruders: intruders of an encounter (1 or 2).
        tail_s: an encounter lasts its last CPA time plus this, s.
        encounter: the encounter distributions (default: the paper's).
        airspace: the airspace run (default: shared responsibility, SAA1, the shipped
            level-k pilots for the aircraft that are not agents).
        reward_weights: w1..w4 of paper eq 11.
        kernels: the engine's kernels (None: the scenario's choice).
    """

    scenario: str | Path | ScenarioConfig = "encounter"
    horizon_nm: float = 10.0
    encoding: EncodingMode = "sign"
    agents: str | Sequence[str] = "manned"
    others: str | PilotPolicy | None = None
    n_intruders: int = 1
    tail_s: float = 120.0
    encounter: EncounterParams | None = None
    airspace: AirspaceRunConfig = field(default_factory=AirspaceRunConfig)
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    kernels: Kernels | None = None

    def __post_init__(self) -> None:
        if self.encoding not in ("sign", "continuous"):
            raise ValueError(f"env: encoding must be 'sign' or 'continuous', got {self.encoding!r}")
        if self.n_intruders not in (1, 2):
            raise ValueError(f"env: n_intruders must be 1 or 2, got {self.n_intruders!r}")
        if not (np.isfinite(self.tail_s) and self.tail_s >= 0):
            raise ValueError(f"env: tail_s must be a finite number >= 0, got {self.tail_s!r}")
        obs_params_for(self.horizon_nm)  # a positive, finite horizon
        if self.kernels not in (None, "numpy", "compiled"):
            raise ValueError(f"env: kernels must be 'numpy' or 'compiled', got {self.kernels!r}")

    @property
    def source(self) -> Literal["encounter", "airspace", "file"]:
        """What :attr:`scenario` names: the built-in encounter or airspace, or a file."""
        if isinstance(self.scenario, str) and self.scenario in ("encounter", "airspace"):
            return "encounter" if self.scenario == "encounter" else "airspace"
        return "file"


class GivenActions:
    """A :class:`~hasim.pilots.base.PilotPolicy` that plays the actions it is given.

    The environment sets :attr:`actions` before each decision instant; the engine asks
    it as it asks every other policy.
    """

    name = "env-agents"

    def __init__(self, shape: tuple[int, int]) -> None:
        self.actions: Int8Array = np.full(shape, STRAIGHT, np.int8)

    def reset(self, state: object) -> None:
        """Nothing to forget (the environment sets the actions)."""

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """The given actions."""
        return self.actions


@dataclass(frozen=True)
class StepOut:
    """What the agents see after a reset or a step; arrays over the agents (A,).

    Attributes:
        obs: (A, 11) observations.
        reward: (A,) rewards of the step (0 after a reset).
        components: (A, 4) eq 11's (C, S, A, P) of the step (0 after a reset).
        terminated: (A,) the aircraft became inactive.
        truncated: (A,) the episode's time is over.
        t_s: simulated time, s.
        los: (A,) the aircraft was in loss of separation with another at some engine
            step of the step (the run's separation minima, every ``dt``; not only at
            the decision instants that C and S count).
    """

    obs: FloatArray
    reward: FloatArray
    components: FloatArray
    terminated: BoolArray
    truncated: BoolArray
    t_s: float
    los: BoolArray


class EnvCore:
    """One episode at a time of :class:`EnvConfig` (module doc).

    Attributes:
        config: the configuration.
        agent_ids: the agents' aircraft ids (fixed by the configuration for
            ``"encounter"`` and files; drawn per episode for ``"airspace"``).
    """

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.obs_params = obs_params_for(config.horizon_nm)
        self.reward_params = RewardParams()
        self._file: ScenarioConfig | None = None
        if config.source == "file":
            self._file = load_file(config.scenario)
        self._others: PilotPolicy | None = None
        if config.others is not None:
            from hasim.pilots.registry import get_pilot

            self._others = get_pilot(config.others, config.horizon_nm)
        self._rng = np.random.default_rng()
        self._run: Stepper | None = None
        self.scene: Scene | None = None
        self.agent_ids: tuple[str, ...] = ()
        self._reset_policies: list[PilotPolicy] = []

    # -- episode -----------------------------------------------------------------------

    def _scene(self, seed: int | None) -> Scene:
        cfg = self.config
        if cfg.source == "encounter":
            return encounter_scene(
                self._rng, cfg.n_intruders, cfg.tail_s, cfg.encounter, cfg.kernels
            )
        if self._file is None:  # airspace
            run_seed = seed if seed is not None else int(self._rng.integers(0, 2**31))
            air = cfg.airspace
            if cfg.kernels is not None:
                air = air.model_copy(update={"kernels": cfg.kernels})
            return airspace_scene(air, run_seed)
        return file_scene(self._file, self._rng, cfg.kernels)

    def preview_scene(self) -> Scene:
        """A scene of the configuration from a scratch generator (seed 0; for its ids).

        The environment's own generator is left as it was.
        """
        keep = self._rng
        try:
            self._rng = np.random.default_rng(0)
            return self._scene(0)
        finally:
            self._rng = keep

    def preview_agents(self) -> tuple[str, ...]:
        """The agents' ids (the same in every episode; checked at each reset)."""
        scene = self.preview_scene()
        return tuple(scene.ids[k] for k in self._agent_slots(scene))

    def _agent_slots(self, scene: Scene) -> IntArray:
        manned = scene.state.kind[0] == MANNED
        want = self.config.agents
        if want == "manned":
            return np.flatnonzero(manned)
        if want == "own":
            if self.config.source != "encounter":
                raise ValueError("env: agents='own' is the encounter's ownship only")
            return np.array([0], np.int64)
        names = [want] if isinstance(want, str) else list(want)
        index = {a: k for k, a in enumerate(scene.ids)}
        slots = []
        for a in names:
            if a not in index:
                raise ValueError(f"env: agents: no aircraft {a!r} in the scenario")
            if not manned[index[a]]:
                raise ValueError(f"env: agents: {a!r} is not a manned aircraft")
            slots.append(index[a])
        if len(set(slots)) != len(slots) or not slots:
            raise ValueError("env: agents: give distinct ids, at least one")
        return np.array(slots, np.int64)

    def reset(self, seed: int | None = None) -> StepOut:
        """Start an episode; ``seed`` re-seeds the environment's generator (else it goes on)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        scene = self._scene(seed)
        slots = self._agent_slots(scene)
        n = scene.state.n_aircraft
        agent = np.zeros((1, n), bool)
        agent[0, slots] = True
        self._given = GivenActions((1, n))
        if self._others is None:
            policies, assign = scene.policies, scene.assignment
        else:
            manned = scene.state.kind == MANNED
            policies = (self._others,)
            assign = np.where(manned, 0, -1).astype(np.int64)
        assign = np.where(agent, 0, np.where(assign >= 0, assign + 1, -1)).astype(np.int64)
        pilots = PilotSet((self._given, *policies), assign)
        self.scene, self._slots, self._agent = scene, slots, agent
        self.agent_ids = tuple(scene.ids[k] for k in slots)
        self._run = Stepper(scene.state, scene.plan, scene.params, pilots, scene.rng)
        self._reset_policies = []
        self._obs = self._observe()
        a = len(slots)
        done = np.zeros(a, bool)
        los = self.run.in_los[0, slots].copy()
        return StepOut(self._encode(self._obs), np.zeros(a), np.zeros((a, 4)), done, done, 0.0, los)

    @property
    def run(self) -> Stepper:
        """The engine run of the episode (after :meth:`reset`)."""
        self.require_episode()
        assert self._run is not None
        return self._run

    def _observe(self) -> Observation:
        run = self.run
        return observe(run.state, run.plan, self.obs_params, run.prev_action)

    def _encode(self, obs: Observation) -> FloatArray:
        out: FloatArray = encode_state(obs, self.config.encoding)[0, self._slots]
        return out

    @property
    def active(self) -> BoolArray:
        """(A,) the agents' aircraft are active."""
        out: BoolArray = self.run.state.active[0, self._slots]
        return out

    @property
    def time_over(self) -> bool:
        """The episode's simulated time is over."""
        return self.run.k >= self.run.n_steps

    def require_episode(self) -> None:
        """Raise ``RuntimeError`` when no episode has been started (:meth:`reset`)."""
        if self._run is None:
            raise RuntimeError("env: call reset() before step()")

    def step(self, actions: IntArray | Sequence[int]) -> StepOut:
        """Play one decision period with the agents' ``actions`` (A,) (module doc).

        Raises:
            RuntimeError: no episode, or it is over.
            ValueError: not one action in 0..4 per agent.
        """
        run = self.run
        if self.time_over or not self.active.any():
            raise RuntimeError("env: the episode is over; call reset()")
        act = np.asarray(actions)
        if act.shape != self._slots.shape or not np.issubdtype(act.dtype, np.integer):
            raise ValueError(f"env: need {self._slots.size} integer actions, got {act!r}")
        if act.size and (act.min() < 0 or act.max() >= N_ACTIONS):
            raise ValueError(f"env: actions must be in 0..{N_ACTIONS - 1}, got {act.tolist()}")
        self._given.actions[0, self._slots] = act.astype(np.int8)
        los = np.zeros(self._slots.shape, bool)
        for _ in range(min(run.params.decide_every, run.n_steps - run.k)):
            run.step()
            los |= run.in_los[0, self._slots]
        obs = self._observe()
        comps = reward_components(self._obs, obs, run.state, self.reward_params)[0, self._slots]
        self._obs = obs
        r = reward(comps, self.config.reward_weights)
        over = np.full(self._slots.shape, self.time_over)
        return StepOut(self._encode(obs), r, comps, ~self.active, over, run.state.t, los)

    # -- helpers -----------------------------------------------------------------------

    def policy_actions(self, policy: PilotPolicy) -> Int8Array:
        """(A,) what ``policy`` would play for the agents now (reset once per episode).

        The policy decides from the decision context the engine would give it, so the
        actions a trained pilot plays through the environment make the run it flies
        in ``hasim run`` (tests/test_env.py).
        """
        run = self.run
        if not any(p is policy for p in self._reset_policies):
            policy.reset(run.state)
            self._reset_policies.append(policy)
        ctrl = self._agent & run.state.active & (run.state.kind == MANNED)
        ctx = DecisionContext(run.state, run.plan, ctrl, run.prev_action, run.rng, {}, False)
        out: Int8Array = np.asarray(policy.decide(ctx), np.int8)[0, self._slots]
        return out

    def result(self) -> SimResult:
        """The episode so far as the engine's result (metrics of every aircraft)."""
        return self.run.result()
