"""Neural Fitted Q Iteration (Riedmiller 2005), generic over the environment (DESIGN 6).

* :class:`TransitionStore`: growable arrays of raw ``(obs, action, next_obs,
  reward_terms, terminal)``; rewards are computed from the stored *terms* when
  patterns are built, so reward weights can change without new data.
* Scaling (:class:`Scaling`, :class:`QFunction`, from :mod:`hasim.pilots.mlp`):
  fixed input scaling (known ranges mapped to [-1, 1], or standardisation);
  targets divided by ``q_scale``, by default reset every iteration to the largest
  |target| (``NFQConfig.target_scaling = "max_abs"``, output layer rescaled so Q
  is unchanged) and fixed while Rprop runs.
* :func:`build_patterns`: targets ``r + gamma max_a' Q(s', a')`` (rewards are
  maximised; no bootstrap past a terminal state) from ALL stored transitions, plus
  optional hint-to-goal patterns; :func:`nfq_iteration`: patterns, then full-batch
  Rprop (iRprop+ by default), fresh optimiser state, warm-started network.
* :func:`greedy_actions`, :class:`ExplorationSchedule` (decaying epsilon-greedy or
  Boltzmann), :func:`collect_episodes`, :func:`growing_batch` (Riedmiller's
  growing-batch variant).

All randomness comes from the caller's generator: a run is bitwise reproducible.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from hasim.pilots.actions import ACTION_CODES, STRAIGHT
from hasim.pilots.mlp import QFunction, Scaling, load_q, q_scale_for, save_q
from hasim.pilots.training.rprop import RpropConfig, train
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "BatchEnv",
    "CollectStats",
    "EncodeFn",
    "EnvStep",
    "ExplorationSchedule",
    "HintToGoal",
    "IterationStats",
    "NFQConfig",
    "Patterns",
    "QFunction",
    "QValue",
    "RewardSpec",
    "Scaling",
    "TransitionStore",
    "build_patterns",
    "collect_episodes",
    "compute_rewards",
    "encode_all_actions",
    "greedy_actions",
    "growing_batch",
    "load_q",
    "nfq_iteration",
    "q_scale_for",
    "save_q",
    "sign15_hint_to_goal",
]

EncodeFn = Callable[[FloatArray, IntArray], FloatArray]
"""``encode(obs (B, O), actions (B,)) -> (B, D)`` unscaled network inputs for (s, a)."""
RewardSpec = FloatArray | Callable[[FloatArray], FloatArray]
"""Reward weights ``w`` (reward = ``terms @ w``, signs included) or ``f(terms (B, R)) -> (B,)``."""


class QValue(Protocol):
    """Anything with a batched scalar ``value(x (..., D)) -> (...)`` (MLP, QFunction)."""

    def value(self, x: FloatArray) -> FloatArray: ...


class TransitionStore:
    """Growable arrays of transitions (capacity doubles when full).

    Args:
        obs_dim: width O of a raw observation vector.
        n_reward_terms: number R of reward terms per transition.
        capacity: initial capacity.
    """

    def __init__(self, obs_dim: int, n_reward_terms: int, capacity: int = 1024) -> None:
        self.obs_dim, self.n_terms, self._n = int(obs_dim), int(n_reward_terms), 0
        cap = max(int(capacity), 1)
        self._obs = np.zeros((cap, self.obs_dim))
        self._next = np.zeros((cap, self.obs_dim))
        self._act = np.zeros(cap, np.int64)
        self._terms = np.zeros((cap, self.n_terms))
        self._term = np.zeros(cap, bool)

    def __len__(self) -> int:
        return self._n

    def add(
        self,
        obs: FloatArray,
        action: IntArray,
        next_obs: FloatArray,
        reward_terms: FloatArray,
        terminal: BoolArray,
    ) -> None:
        """Append a batch of B transitions: (B, O), (B,), (B, O), (B, R), (B,)."""
        b = int(np.shape(action)[0])
        if self._n + b > self._obs.shape[0]:
            cap = max(2 * self._obs.shape[0], self._n + b)
            for name in ("_obs", "_next", "_act", "_terms", "_term"):
                old = getattr(self, name)
                new = np.zeros((cap, *old.shape[1:]), old.dtype)
                new[: self._n] = old[: self._n]
                setattr(self, name, new)
        s = slice(self._n, self._n + b)
        self._obs[s] = np.reshape(obs, (b, self.obs_dim))
        self._next[s] = np.reshape(next_obs, (b, self.obs_dim))
        self._act[s] = action
        self._terms[s] = np.reshape(reward_terms, (b, self.n_terms))
        self._term[s] = terminal
        self._n += b

    @property
    def obs(self) -> FloatArray:
        """(n, O) observations s."""
        return self._obs[: self._n]

    @property
    def next_obs(self) -> FloatArray:
        """(n, O) next observations s'."""
        return self._next[: self._n]

    @property
    def action(self) -> IntArray:
        """(n,) actions a."""
        return self._act[: self._n]

    @property
    def reward_terms(self) -> FloatArray:
        """(n, R) reward terms."""
        return self._terms[: self._n]

    @property
    def terminal(self) -> BoolArray:
        """(n,) True where s' is terminal (no bootstrap)."""
        return self._term[: self._n]


def compute_rewards(reward_terms: FloatArray, reward: RewardSpec) -> FloatArray:
    """Rewards (B,) from terms (B, R): ``terms @ w`` for weights, else ``reward(terms)``."""
    if callable(reward):
        return np.asarray(reward(reward_terms), dtype=np.float64)
    return np.asarray(reward_terms @ np.asarray(reward, dtype=np.float64), dtype=np.float64)


def encode_all_actions(encode_fn: EncodeFn, obs: FloatArray, n_actions: int) -> FloatArray:
    """Network inputs of every action: (B, O) -> (B, n_actions, D)."""
    b = obs.shape[0]
    x = encode_fn(np.repeat(obs, n_actions, axis=0), np.tile(np.arange(n_actions), b))
    return x.reshape(b, n_actions, -1)


def greedy_actions(q_net: QValue, encoded_all_actions: FloatArray) -> IntArray:
    """Greedy actions from the inputs of every action: (..., A, D) -> (...).

    One batched forward pass; ties go to the lowest action index (``np.argmax``).
    """
    best: IntArray = np.argmax(q_net.value(encoded_all_actions), axis=-1).astype(np.int64)
    return best


@dataclass(frozen=True)
class HintToGoal:
    """Artificial goal patterns (Riedmiller 2005, section 3.3): known Q = ``target``.

    Attributes:
        x: (H, D) unscaled network inputs of goal-region state-action pairs.
        target: their Q-value in reward units (0: the best value when rewards <= 0).
        n_equivalent: total weight of the hint patterns, in data patterns
            (Riedmiller used them "with a factor of 100").
    """

    x: FloatArray
    target: float = 0.0
    n_equivalent: float = 100.0


def sign15_hint_to_goal(
    prev_actions: Sequence[int] = (STRAIGHT,), n_equivalent: float = 100.0
) -> HintToGoal:
    """Hint-to-goal patterns of the 15-value sign encoding (DESIGN 6 input order).

    Goal region: on the ideal trajectory (sign(beta_H) = sign(beta_V) = 0), no
    intruder (status 0, sign(phi_H) = sign(phi_V) = 0, encounter codes 0), previous
    action from ``prev_actions`` (default straight only: after a turn the lagging
    dynamics still move the aircraft off track), action straight; target Q = 0,
    the best value, as no penalty term of paper eq 11 can occur any more.
    """
    prev = ACTION_CODES[np.asarray(prev_actions, np.int64)]
    zeros = np.zeros((prev.shape[0], 7))
    straight = np.broadcast_to(ACTION_CODES[STRAIGHT], prev.shape)
    return HintToGoal(np.concatenate([zeros, prev, straight], axis=1), 0.0, n_equivalent)


@dataclass(frozen=True)
class Patterns:
    """A training set: scaled inputs (P, D), scaled targets (P,), weights (P,) or None."""

    x: FloatArray
    target: FloatArray
    weight: FloatArray | None
    n_data: int


def build_patterns(
    store: TransitionStore,
    q: QFunction,
    gamma: float,
    reward: RewardSpec,
    encode_fn: EncodeFn,
    n_actions: int,
    hint: HintToGoal | None = None,
    target_clip: tuple[float, float] | None = None,
) -> Patterns:
    """NFQ patterns from ALL stored transitions (Riedmiller 2005, Fig. 1, rewards maximised).

    Target ``r + gamma max_a' Q(s', a')``; ``r`` alone where s' is terminal. Optional
    ``target_clip`` (reward units) bounds the targets, e.g. ``(r_min / (1 - gamma), 0)``.
    """
    r = compute_rewards(store.reward_terms, reward)
    q_next = q.value(encode_all_actions(encode_fn, store.next_obs, n_actions)).max(axis=-1)
    target = r + gamma * np.where(store.terminal, 0.0, q_next)
    if target_clip is not None:
        target = np.clip(target, *target_clip)
    x = q.scaling.scale_x(encode_fn(store.obs, store.action))
    y = target / q.scaling.q_scale
    n = len(store)
    if hint is None:
        return Patterns(x, y, None, n)
    h = hint.x.shape[0]
    xs = np.concatenate([x, q.scaling.scale_x(hint.x)])
    ys = np.concatenate([y, np.full(h, hint.target / q.scaling.q_scale)])
    ws = np.concatenate([np.ones(n), np.full(h, hint.n_equivalent / h)])
    return Patterns(xs, ys, ws, n)


@dataclass(frozen=True)
class NFQConfig:
    """NFQ settings (DESIGN 6; shared notes section 5).

    Attributes:
        gamma: discount factor.
        epochs: largest number of Rprop epochs per NFQ iteration.
        tol: Rprop early stop on the relative MSE gain over 20 epochs (None: off).
        rprop: Rprop hyper-parameters (iRprop+ by default).
        target_clip: optional bounds of the targets, reward units.
        target_scaling: ``"max_abs"`` (default): before training, set ``q_scale`` to
            the largest |target| of this iteration (output layer rescaled so Q is
            unchanged), so the scaled targets span [-1, 1]; ``"fixed"``: keep the
            ``q_scale`` the Q-function was made with. Either way it is fixed while
            Rprop runs.
    """

    gamma: float = 0.95
    epochs: int = 300
    tol: float | None = 1e-4
    rprop: RpropConfig = field(default_factory=RpropConfig)
    target_clip: tuple[float, float] | None = None
    target_scaling: Literal["max_abs", "fixed"] = "max_abs"


@dataclass(frozen=True)
class IterationStats:
    """One NFQ iteration: patterns, Rprop epochs run, scaled MSE before/after, q_scale used."""

    n_patterns: int
    epochs: int
    mse_start: float
    mse_end: float
    q_scale: float


def nfq_iteration(
    q: QFunction,
    store: TransitionStore,
    reward: RewardSpec,
    encode_fn: EncodeFn,
    n_actions: int,
    config: NFQConfig | None = None,
    hint: HintToGoal | None = None,
) -> IterationStats:
    """One NFQ iteration: rebuild all targets with the current Q, then Rprop (in place).

    The network is warm-started (trained further from its current weights) with a
    fresh Rprop state; ``q`` may get a new ``q_scale`` (``config.target_scaling``).
    """
    cfg = NFQConfig() if config is None else config
    pat = build_patterns(store, q, cfg.gamma, reward, encode_fn, n_actions, hint, cfg.target_clip)
    y = pat.target
    if cfg.target_scaling == "max_abs":
        old = q.scaling.q_scale
        new = float(np.max(np.abs(y), initial=0.0)) * old
        if new > 0.0:
            q.set_q_scale(new)
            y = y * (old / new)
    hist = train(q.mlp, pat.x, y, cfg.epochs, cfg.tol, config=cfg.rprop, sample_weight=pat.weight)
    return IterationStats(
        pat.x.shape[0], hist.size - 1, float(hist[0]), float(hist[-1]), q.scaling.q_scale
    )


@dataclass(frozen=True)
class ExplorationSchedule:
    """Decaying exploration: epsilon-greedy or Boltzmann (softmax) action choice.

    The parameter (epsilon, or the temperature, in units of whatever Q-values are
    passed: :func:`collect_episodes` passes the network output ``Q / q_scale``, so
    the temperature is relative to the current target range) decays from ``start``
    to ``end`` over ``decay_episodes``, linearly or geometrically, then stays.
    """

    kind: Literal["epsilon", "boltzmann"] = "epsilon"
    start: float = 0.2
    end: float = 0.02
    decay_episodes: int = 1000
    decay: Literal["linear", "exponential"] = "linear"

    def value(self, episode: int) -> float:
        """Epsilon or temperature at ``episode`` (0-based)."""
        f = min(max(episode, 0) / max(self.decay_episodes, 1), 1.0)
        if self.decay == "linear":
            return self.start + (self.end - self.start) * f
        return float(self.start * (self.end / self.start) ** f)

    def select(self, q_values: FloatArray, episode: int, rng: np.random.Generator) -> IntArray:
        """Exploratory actions from Q-values (..., A) -> (...)."""
        a = q_values.shape[-1]
        p = self.value(episode)
        if self.kind == "epsilon":
            explore = rng.random(q_values.shape[:-1]) < p
            rand = rng.integers(0, a, size=q_values.shape[:-1])
            return np.where(explore, rand, np.argmax(q_values, axis=-1)).astype(np.int64)
        z = (q_values - q_values.max(axis=-1, keepdims=True)) / max(p, 1e-12)
        w = np.exp(z)
        cdf = np.cumsum(w / w.sum(axis=-1, keepdims=True), axis=-1)
        u = rng.random((*q_values.shape[:-1], 1))
        picked: IntArray = np.minimum((u >= cdf).sum(axis=-1), a - 1).astype(np.int64)
        return picked


@dataclass(frozen=True)
class EnvStep:
    """Result of one decision step of B parallel episodes: (B, O), (B, R), (B,), (B,)."""

    obs: FloatArray
    reward_terms: FloatArray
    terminal: BoolArray
    truncated: BoolArray


class BatchEnv(Protocol):
    """B parallel episodes. Actions of finished episodes are passed but must be ignored."""

    n_actions: int

    def reset(self, rng: np.random.Generator) -> FloatArray:
        """Start B episodes; return their (B, O) observations."""
        ...

    def step(self, actions: IntArray) -> EnvStep:
        """Apply (B,) actions."""
        ...


@dataclass(frozen=True)
class CollectStats:
    """Per-episode returns (B,) (reward units) and lengths (B,), transitions added."""

    returns: FloatArray
    lengths: IntArray
    n_transitions: int


def collect_episodes(
    env: BatchEnv,
    q: QFunction,
    encode_fn: EncodeFn,
    schedule: ExplorationSchedule,
    episode: int,
    rng: np.random.Generator,
    store: TransitionStore,
    reward: RewardSpec,
    max_steps: int,
) -> CollectStats:
    """Run B episodes with the exploring current policy; append their transitions.

    An episode ends at a terminal state, on truncation, or after ``max_steps``.
    """
    obs = env.reset(rng)
    b = obs.shape[0]
    alive = np.ones(b, bool)
    returns, lengths, added = np.zeros(b), np.zeros(b, np.int64), 0
    for _ in range(max_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        qv = q.raw(encode_all_actions(encode_fn, obs[idx], env.n_actions))
        act = np.full(b, 0, np.int64)
        act[idx] = schedule.select(qv, episode, rng)
        step = env.step(act)
        store.add(obs[idx], act[idx], step.obs[idx], step.reward_terms[idx], step.terminal[idx])
        returns[idx] += compute_rewards(step.reward_terms[idx], reward)
        lengths[idx] += 1
        added += idx.size
        alive &= ~(step.terminal | step.truncated)
        obs = step.obs
    return CollectStats(returns, lengths, added)


def growing_batch(
    env: BatchEnv,
    q: QFunction,
    store: TransitionStore,
    encode_fn: EncodeFn,
    reward: RewardSpec,
    schedule: ExplorationSchedule,
    rng: np.random.Generator,
    n_rounds: int,
    max_steps: int,
    config: NFQConfig | None = None,
    hint: HintToGoal | None = None,
    iterations_per_round: int = 1,
    callback: Callable[[int, CollectStats, IterationStats], None] | None = None,
) -> list[float]:
    """Growing-batch NFQ: per round, collect B episodes (schedule index = round), then iterate.

    Returns the mean episode return of every round.
    """
    if iterations_per_round < 1:
        raise ValueError("nfq: iterations_per_round must be >= 1")
    means: list[float] = []
    for k in range(n_rounds):
        cs = collect_episodes(env, q, encode_fn, schedule, k, rng, store, reward, max_steps)
        it = nfq_iteration(q, store, reward, encode_fn, env.n_actions, config, hint)
        for _ in range(iterations_per_round - 1):
            it = nfq_iteration(q, store, reward, encode_fn, env.n_actions, config, hint)
        means.append(float(cs.returns.mean()))
        if callback is not None:
            callback(k, cs, it)
    return means
