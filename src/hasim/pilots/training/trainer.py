"""Level-k training by NFQ (paper III-A/III-B, DESIGN 6 "Level-k training"; docs/pilots.md).

Level k (1 or 2) is learned as the single learning agent, aircraft 0 of every
encounter world, among frozen level-(k-1) pilots that fly the run-time greedy rule;
dynamic switching is off. One round of the growing batch (Riedmiller 2005, 3.4):

1. draw ``episodes_per_round`` encounters (a share ``p_multi`` with two intruders) and
   simulate them through :func:`hasim.sim.engine.simulate` with the exploring,
   recording trainee (:mod:`hasim.pilots.training.env`); append the transitions;
2. run ``iterations_per_round`` NFQ iterations on ALL transitions: targets
   ``r + gamma max_a' Q(s', a')`` rebuilt with the current network (r alone at a
   terminal s'), clipped to ``[r_min / (1 - gamma), 0]`` (every reward is <= 0),
   target scale reset to the largest |target|, then full-batch iRprop+ from the
   warm network with a fresh optimiser state (:func:`hasim.pilots.training.rprop.train`);
3. score the greedy policy on a FIXED validation set (its own seed, never trained
   on): LoS rate against level k-1 (and against itself); the best round by the LoS
   rate against level k-1 (ties: against itself, then the earlier round) is kept.

The iterations themselves (distinct patterns, goal region, value rescaling) are in
:mod:`hasim.pilots.training.fqi`.

Everything random comes from generators seeded by ``seed`` (training) and
``validation_seed`` (validation set): the same config gives bitwise-equal weights.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from hasim.pilots.actions import STRAIGHT
from hasim.pilots.base import PilotPolicy
from hasim.pilots.encoding import INPUT_DIM, STATE_DIM, EncodingMode
from hasim.pilots.levelk import (
    DEFAULT_GOAL_ANGLE_RAD,
    LEARNED_LEVELS,
    Level0Policy,
    LevelKPolicy,
    NavRule,
    ValueTransform,
    obs_params_for,
)
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.training.env import (
    Encounters,
    ExploringRecorder,
    SelectFn,
    boltzmann_select,
    encounter_batch,
    epsilon_select,
    run_episodes,
    run_pair,
)
from hasim.pilots.training.fqi import IterStats, build_index, fitted_q_iteration
from hasim.pilots.training.nfq import TransitionStore, sign15_hint_to_goal
from hasim.pilots.training.reward import N_COMPONENTS
from hasim.pilots.training.rprop import RpropConfig, Variant
from hasim.scenarios.encounters import EncounterParams
from hasim.stats import wilson_interval
from hasim.types import BoolArray
from hasim.units import m_to_nm

__all__ = [
    "DEFAULT_STABLE_WINDOW",
    "Checkpoint",
    "Evaluator",
    "RoundStats",
    "TrainingConfig",
    "TrainingResult",
    "best_checkpoint",
    "train_level",
]


DEFAULT_STABLE_WINDOW: int = 4
"""Rounds of the convergence rule (:func:`stable_round`)."""


@dataclass(frozen=True)
class TrainingConfig:
    """Everything that defines one level-k training run (all defaults documented in
    docs/pilots.md, "Training").

    Attributes:
        level: level trained (1, 2 or 3; level 3 is the best response to level 2).
        horizon_nm: distance horizon of trainee and opponents, nm.
        seed: training seed.
        encoding: network input mode ("sign" or "continuous").
        hidden: hidden layer sizes (network 15-hidden-1).
        rounds: growing-batch rounds.
        episodes_per_round: encounters simulated per round.
        p_multi: share of training encounters with two intruders.
        tail_s: a training episode records until its last CPA time plus this, s.
        exploration: "epsilon" (epsilon-greedy) or "boltzmann" (T = the exploration
            parameter times the current largest |target| of the network's value
            space, so it scales with the values).
        explore_start, explore_end: epsilon (or relative temperature) of the first and
            last rounds at decisions with a detected intruder; geometric decay between.
        explore_cruise: the same at the first round for decisions without a detected
            intruder (decays in the same proportion).
        pattern_weight: weight of a distinct pattern: its count (exactly the full
            batch), sqrt(count) or 1 + log(count) (more weight to rare conflict states).
        iterations_per_round: NFQ iterations after each round.
        gamma: discount per decision (5 s).
        epochs: largest number of Rprop epochs per NFQ iteration.
        rprop_tol: Rprop early-stop tolerance (relative MSE gain over 20 epochs).
        rprop_variant: "irprop+" or "irprop-".
        rprop_delta0: initial Rprop step. 0.01, not the usual 0.1: the network is
            warm-started, and a first step of 0.1 on every weight of a trained network
            raises the error ~20-fold, so that 300 epochs often end above the start
            (measured) and the iteration is lost.
        weights: (w1, w2, w3, w4) of paper eq 11 for (C, S, A, P).
        hint_n_equivalent: weight of the hint-to-goal pattern in data patterns (0: off).
        pin_goal: the goal region (:func:`~hasim.pilots.levelk.in_goal_region`) is
            absorbing with value 0 (Riedmiller's S+) and the trainee flies straight
            there, as the run-time policy does.
        goal_angle_rad: angle tolerance of the goal region, rad (3 deg).
        nav_rule: the navigation rule the trained policy flies in validation and in
            the saved file (``"clearance"``: back to the planned track and level once
            the conflict has passed, :mod:`hasim.pilots.clearance`). The trainee's
            exploration episodes do not use it: the network learns from its own
            decisions.
        max_patterns: Rprop fits a seeded random subset of at most this many distinct
            patterns per iteration (None: all; for the continuous encoding, whose
            inputs do not repeat).
        stable_window: rounds of the convergence rule (:func:`stable_round`).
        stop_when_stable: end the training at the first stable round (default: run
            the fixed budget and report the stable round in the history).
        validation_n: single encounters of the fixed validation set.
        validation_seed: its seed (never used for training).
        eval_tail_s: validation runs last the last CPA time plus this, s.
        track_self: also score the trainee against itself each round.
        encounters: distributions of the training and validation encounters
            (DESIGN 8.1 defaults).
    """

    level: int = 1
    horizon_nm: float = 10.0
    seed: int = 0
    encoding: EncodingMode = "sign"
    hidden: tuple[int, ...] = (20, 20)
    rounds: int = 12
    episodes_per_round: int = 1500
    p_multi: float = 0.3
    tail_s: float = 60.0
    exploration: Literal["epsilon", "boltzmann"] = "epsilon"
    explore_start: float = 0.5
    explore_end: float = 0.2
    explore_cruise: float = 0.5
    pattern_weight: Literal["count", "sqrt", "log"] = "count"
    iterations_per_round: int = 5
    gamma: float = 0.95
    epochs: int = 300
    rprop_tol: float | None = 1e-4
    rprop_variant: Variant = "irprop+"
    rprop_delta0: float = 0.01
    weights: tuple[float, float, float, float] = (1000.0, 100.0, 10.0, 1.0)
    hint_n_equivalent: float = 100.0
    pin_goal: bool = True
    goal_angle_rad: float = DEFAULT_GOAL_ANGLE_RAD
    nav_rule: NavRule = "clearance"
    max_patterns: int | None = None
    stable_window: int = DEFAULT_STABLE_WINDOW
    stop_when_stable: bool = False
    transform: ValueTransform = "sqrt"
    validation_n: int = 500
    validation_seed: int = 1_000_003
    eval_tail_s: float = 120.0
    track_self: bool = True
    encounters: EncounterParams = field(default_factory=EncounterParams)

    def __post_init__(self) -> None:
        if self.level not in LEARNED_LEVELS:
            raise ValueError(f"train: level must be 1, 2 or 3, got {self.level}")
        if self.rounds < 1 or self.episodes_per_round < 1 or self.iterations_per_round < 1:
            raise ValueError("train: rounds, episodes_per_round, iterations_per_round >= 1")
        if not 0.0 <= self.p_multi <= 1.0:
            raise ValueError("train: p_multi must be in [0, 1]")
        if not (0.0 <= self.gamma < 1.0):
            raise ValueError("train: gamma must be in [0, 1)")
        if self.validation_seed == self.seed:
            raise ValueError("train: the validation seed must differ from the training seed")
        if self.stable_window < 2:
            raise ValueError("train: stable_window (the convergence window) must be >= 2")
        if self.max_patterns is not None and self.max_patterns < 1:
            raise ValueError("train: max_patterns must be >= 1 (or None: every pattern)")

    def explore_value(self, rnd: int) -> float:
        """Exploration parameter of round ``rnd`` (geometric from start to end)."""
        if self.rounds == 1 or self.explore_start <= 0.0:
            return self.explore_start
        f = min(rnd / (self.rounds - 1), 1.0)
        return float(self.explore_start * (self.explore_end / self.explore_start) ** f)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        d = dataclasses.asdict(self)
        d["hidden"], d["weights"] = list(self.hidden), list(self.weights)
        d["encounters"] = dataclasses.asdict(self.encounters)
        return d


@dataclass(frozen=True)
class Checkpoint:
    """Validation score of the policy after one round (LoS rates in [0, 1]; NaN: not run)."""

    round: int
    los_vs_prev: float
    los_vs_self: float
    deviation_nm: float = math.nan


def stable_round(rates: Sequence[float], n: int, window: int = 4) -> int | None:
    """The first round at which training has converged, or None.

    Round ``r`` (>= ``window - 1``) is stable when the validation LoS rates (vs level
    k-1, on ``n`` encounters) of rounds ``r - window + 1 .. r`` all lie inside the 95%
    Wilson interval of their mean: what is left of their spread is sampling noise of
    the validation set.
    """
    if window < 2:
        raise ValueError("train: the convergence window needs at least 2 rounds")
    for r in range(window - 1, len(rates)):
        last = [float(x) for x in rates[r - window + 1 : r + 1]]
        if not all(math.isfinite(x) for x in last):
            continue
        lo, hi = wilson_interval(round(sum(last) / window * n), n)
        if all(lo <= x <= hi for x in last):
            return r
    return None


def best_checkpoint(checkpoints: list[Checkpoint]) -> int:
    """Index of the best checkpoint: lowest LoS vs level k-1, then vs itself, then earliest."""
    if not checkpoints:
        raise ValueError("train: no checkpoint to choose from")

    def key(i: int) -> tuple[float, float, int]:
        c = checkpoints[i]
        s = c.los_vs_self if math.isfinite(c.los_vs_self) else math.inf
        return (c.los_vs_prev, s, i)

    return min(range(len(checkpoints)), key=key)


Evaluator = Callable[[LevelKPolicy, int], Checkpoint]
"""``evaluate(policy, round) -> Checkpoint`` (the default runs the validation set)."""


@dataclass(frozen=True)
class RoundStats:
    """Progress of one round: mean episode return (reward units), transitions, exploration,
    the last NFQ iteration and the validation checkpoint."""

    round: int
    mean_return: float
    n_transitions: int
    n_patterns: int
    explore: float
    q_scale: float
    mse_end: float
    checkpoint: Checkpoint


@dataclass
class TrainingResult:
    """The selected policy, its round, the history and the wall time (s)."""

    policy: LevelKPolicy
    best_round: int
    history: list[RoundStats] = field(default_factory=list)
    train_time_s: float = 0.0


def validation_set(config: TrainingConfig) -> Encounters:
    """The fixed validation encounters (single intruder, ``validation_seed``)."""
    rng = np.random.default_rng(config.validation_seed)
    return encounter_batch(config.validation_n, rng, 0.0, config.encounters)


def default_evaluator(
    config: TrainingConfig, opponent: PilotPolicy, val: Encounters | None = None
) -> Evaluator:
    """LoS rate of the greedy policy against ``opponent`` (and itself) on the validation set."""
    enc = validation_set(config) if val is None else val

    def evaluate(policy: LevelKPolicy, rnd: int) -> Checkpoint:
        rng = np.random.default_rng(config.validation_seed)
        res = run_pair(policy, opponent, enc, rng, config.eval_tail_s)
        own = math.nan
        if config.track_self:
            own = float(run_pair(policy, None, enc, rng, config.eval_tail_s).los.mean())
        dev = float(m_to_nm(res.deviation_m.mean()))
        return Checkpoint(rnd, float(res.los.mean()), own, dev)

    return evaluate


def _selector(config: TrainingConfig, value: float, q: QFunction) -> SelectFn:
    cruise = config.explore_cruise * value / config.explore_start if config.explore_start else 0.0
    if config.exploration == "epsilon":
        return epsilon_select(value, cruise)
    return boltzmann_select(value * q.scaling.q_scale, cruise * q.scaling.q_scale)


def _snapshot(q: QFunction) -> QFunction:
    return QFunction(q.mlp.copy(), dataclasses.replace(q.scaling))


def train_level(
    config: TrainingConfig,
    opponent: PilotPolicy | None = None,
    evaluator: Evaluator | None = None,
    callback: Callable[[RoundStats], None] | None = None,
) -> TrainingResult:
    """Train level ``config.level`` against the frozen ``opponent`` (module doc).

    Args:
        config: the training run.
        opponent: the level-(k-1) pilot; default level-0 for level 1 (required above).
        evaluator: scores a policy after each round (default: :func:`default_evaluator`).
        callback: called with each round's :class:`RoundStats`.

    Returns:
        The policy of the best checkpoint (:func:`best_checkpoint`) and the history.
    """
    t0 = time.perf_counter()
    obs_params = obs_params_for(config.horizon_nm)
    if opponent is None:
        if config.level != 1:
            raise ValueError(
                f"train: level {config.level} needs its frozen level-{config.level - 1} opponent"
            )
        opponent = Level0Policy(obs_params)
    if evaluator is None:
        evaluator = default_evaluator(config, opponent)
    rng = np.random.default_rng(config.seed)
    sizes = (INPUT_DIM, *config.hidden, 1)
    q = QFunction(MLP(sizes, rng), Scaling.identity(INPUT_DIM))
    rprop = RpropConfig(variant=config.rprop_variant, delta0=config.rprop_delta0)
    weights = np.asarray(config.weights, np.float64)
    hint = sign15_hint_to_goal((STRAIGHT,)) if config.hint_n_equivalent > 0 else None
    store = TransitionStore(STATE_DIM, N_COMPONENTS, capacity=1 << 16)
    history: list[RoundStats] = []
    checkpoints: list[Checkpoint] = []
    snapshots: list[QFunction] = []

    def as_policy(qf: QFunction) -> LevelKPolicy:
        return LevelKPolicy(
            qf,
            config.level,
            obs_params,
            config.encoding,
            goal_rule=config.pin_goal,
            transform=config.transform,
            goal_angle_rad=config.goal_angle_rad,
            nav_rule=config.nav_rule,
        )

    goal_s: list[BoolArray] = []
    goal_next: list[BoolArray] = []
    for rnd in range(config.rounds):
        explore = config.explore_value(rnd)
        enc = encounter_batch(config.episodes_per_round, rng, config.p_multi, config.encounters)
        rec = ExploringRecorder(
            q,
            obs_params,
            config.encoding,
            _selector(config, explore, q),
            enc.t_cpa_s + config.tail_s,
            goal_rule=config.pin_goal,
            goal_angle_rad=config.goal_angle_rad,
        )
        tr = run_episodes(enc, rec, opponent, rng)
        store.add(tr.obs, tr.action, tr.next_obs, tr.components, tr.terminal)
        goal_s.append(tr.goal)
        goal_next.append(tr.next_goal)
        ret = np.bincount(tr.world, weights=-(tr.components @ weights), minlength=enc.n)
        if config.pin_goal:
            idx = build_index(store, weights, np.concatenate(goal_s), np.concatenate(goal_next))
        else:
            idx = build_index(store, weights)
        it: IterStats | None = None
        for _ in range(config.iterations_per_round):
            it = fitted_q_iteration(
                q,
                idx,
                config.gamma,
                config.epochs,
                config.rprop_tol,
                rprop,
                None if hint is None else hint.x,
                config.hint_n_equivalent,
                config.pattern_weight,
                config.transform,
                config.max_patterns,
                rng,
            )
        assert it is not None
        ck = evaluator(as_policy(q), rnd)
        checkpoints.append(ck)
        snapshots.append(_snapshot(q))
        stats = RoundStats(
            rnd, float(ret.mean()), len(store), it.n_patterns, explore, it.q_scale, it.mse_end, ck
        )
        history.append(stats)
        if callback is not None:
            callback(stats)
        rates = [c.los_vs_prev for c in checkpoints]
        n_val, window = config.validation_n, config.stable_window
        if config.stop_when_stable and stable_round(rates, n_val, window) is not None:
            break
    best = best_checkpoint(checkpoints)
    result = TrainingResult(as_policy(snapshots[best]), best, history)
    result.train_time_s = time.perf_counter() - t0
    return result
