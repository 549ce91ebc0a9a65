"""Rprop and NFQ (DESIGN 6): optimiser steps, pattern building, exploration, and NFQ
learning small MDPs whose optimal Q-function is computed here by value iteration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from hasim.pilots.actions import ACTION_CODES, STRAIGHT
from hasim.pilots.mlp import MLP, QFunction, Scaling, q_scale_for
from hasim.pilots.training.nfq import (
    EnvStep,
    ExplorationSchedule,
    HintToGoal,
    NFQConfig,
    TransitionStore,
    build_patterns,
    encode_all_actions,
    greedy_actions,
    growing_batch,
    nfq_iteration,
    sign15_hint_to_goal,
)
from hasim.pilots.training.rprop import RpropConfig, train

GAMMA = 0.95


# ----------------------------------------------------------------------------- Rprop


def _toy_regression() -> tuple[np.ndarray, np.ndarray]:
    x = np.linspace(-2.0, 2.0, 60)[:, None]
    return x, np.sin(2.0 * x[:, 0]) + 0.3 * x[:, 0]


@pytest.mark.parametrize("variant", ["irprop+", "irprop-"])
def test_rprop_fits_a_regression_toy(variant: str) -> None:
    x, t = _toy_regression()
    m = MLP((1, 12, 1), np.random.default_rng(0))
    hist = train(m, x, t, epochs=600, tol=None, config=RpropConfig(variant=variant))  # type: ignore[arg-type]
    assert hist.size == 601
    assert hist[-1] < 1e-3 * hist[0]  # variance of t is ~0.6; the fit reaches < 1e-3 of it
    mse, _ = m.loss_and_grad(x, t)
    assert mse == hist[-1]


def test_rprop_first_steps_follow_eta_plus_from_delta0() -> None:
    """Linear unit y = w x + b far from the target: steps 0.1, 0.12, 0.144 (eta+ = 1.2)."""
    m = MLP((1, 1), params=np.zeros(2))
    x, t = np.array([[1.0], [2.0]]), np.array([50.0, 100.0])
    train(m, x, t, epochs=3, tol=None)
    np.testing.assert_allclose(m.params, [0.1 + 0.12 + 0.144] * 2, rtol=1e-14)


def test_irprop_plus_backtracks_only_when_the_error_grew() -> None:
    """(w + b - 0.05)^2 from 0: the first step overshoots (error grows), the gradient flips.

    iRprop+ undoes the step (back to 0); iRprop- only halves the step and stays put.
    """
    x, t = np.array([[1.0]]), np.array([0.05])
    for variant, expect in (("irprop+", 0.0), ("irprop-", 0.1)):
        m = MLP((1, 1), params=np.zeros(2))
        cfg = RpropConfig(variant=variant, keep_best=False)  # type: ignore[arg-type]
        hist = train(m, x, t, epochs=2, tol=None, config=cfg)
        assert hist[1] > hist[0]
        np.testing.assert_allclose(m.params, [expect, expect], atol=1e-15)
        train(m, x, t, epochs=1, tol=None, config=cfg)  # fresh state: plain first step
        np.testing.assert_allclose(m.params, [expect + 0.1 * np.sign(0.05 - 2 * expect)] * 2)


def test_rprop_early_stop_at_the_least_squares_line() -> None:
    """A linear unit converges to the least-squares line (oracle: np.polyfit) and stops."""
    x, t = _toy_regression()
    slope, icpt = np.polyfit(x[:, 0], t, 1)
    m = MLP((1, 1), params=np.zeros(2))
    hist = train(m, x, t, epochs=5000, tol=1e-4)
    assert 20 < hist.size - 1 < 200  # stopped early
    b = np.minimum.accumulate(hist)
    assert (b[-21] - b[-1]) <= 1e-4 * b[-21]  # the stop criterion held at the end
    assert (b[-22] - b[-2]) > 1e-4 * b[-22]  # ... and not one epoch earlier
    np.testing.assert_allclose(m.params, [slope, icpt], atol=1e-4)
    m = MLP((1, 1), params=np.zeros(2))
    train(m, x, t, epochs=5000, tol=1e-10)
    np.testing.assert_allclose(m.params, [slope, icpt], atol=1e-7)


def test_rprop_keeps_the_best_parameters_seen() -> None:
    """A warm start near the optimum: the fresh delta0 = 0.1 steps first raise the error."""
    x, t = _toy_regression()
    m = MLP((1, 12, 1), np.random.default_rng(0))
    train(m, x, t, epochs=300, tol=None)
    start = m.params.copy()
    for keep in (True, False):
        m = MLP((1, 12, 1), params=start)
        hist = train(m, x, t, epochs=10, tol=None, config=RpropConfig(keep_best=keep))
        assert hist[1:].min() > hist[0]  # the transient
        mse, _ = m.loss_and_grad(x, t)
        if keep:
            assert m.params.tobytes() == start.tobytes() and mse == hist[0]
        else:
            assert mse == hist[-1] > hist[0]


# ----------------------------------------------------------------------------- pieces


def test_transition_store_grows_and_keeps_order() -> None:
    st = TransitionStore(obs_dim=2, n_reward_terms=3, capacity=2)
    for k in range(5):
        b = k + 1
        obs = np.full((b, 2), float(k))
        st.add(obs, np.full(b, k), obs + 1, np.full((b, 3), -k), np.full(b, k % 2 == 1))
    assert len(st) == 15
    ks = np.repeat(np.arange(5), np.arange(1, 6))
    np.testing.assert_array_equal(st.obs[:, 0], ks)
    np.testing.assert_array_equal(st.next_obs[:, 1], ks + 1)
    np.testing.assert_array_equal(st.action, ks)
    np.testing.assert_array_equal(st.reward_terms[:, 2], -ks)
    np.testing.assert_array_equal(st.terminal, ks % 2 == 1)


def _enc(obs: np.ndarray, a: np.ndarray) -> np.ndarray:
    return np.stack([obs[:, 0], a.astype(float)], axis=1)


def test_build_patterns_targets_terminal_hint_and_clip() -> None:
    q = QFunction(MLP((2, 4, 1), np.random.default_rng(5)), Scaling.identity(2, q_scale=10.0))
    st = TransitionStore(1, 2)
    st.add(
        np.array([[0.5], [1.0], [2.0]]),
        np.array([1, 0, 1]),
        np.array([[1.0], [2.0], [3.0]]),
        np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
        np.array([False, True, False]),
    )
    w = np.array([-1.0, -10.0])
    pat = build_patterns(st, q, GAMMA, w, _enc, 2)
    r = np.array([-1.0, -10.0, -11.0])
    qn = np.stack([q.value(np.array([[s, 0.0], [s, 1.0]])).max() for s in (1.0, 2.0, 3.0)])
    expect = r + GAMMA * np.array([qn[0], 0.0, qn[2]])  # no bootstrap after a terminal s'
    np.testing.assert_allclose(pat.target * 10.0, expect, rtol=1e-13)
    np.testing.assert_array_equal(pat.x, [[0.5, 1.0], [1.0, 0.0], [2.0, 1.0]])
    assert pat.weight is None and pat.n_data == 3
    # the same with a callable reward, hint patterns and a clip
    hint = HintToGoal(np.array([[9.0, 1.0], [8.0, 1.0]]), target=0.0, n_equivalent=50.0)
    pat2 = build_patterns(st, q, GAMMA, lambda tr: tr @ w, _enc, 2, hint, (-10.5, 0.0))
    np.testing.assert_allclose(pat2.target[:3] * 10.0, np.clip(expect, -10.5, 0.0), rtol=1e-13)
    np.testing.assert_array_equal(pat2.target[3:], [0.0, 0.0])
    assert pat2.weight is not None
    np.testing.assert_array_equal(pat2.weight, [1.0, 1.0, 1.0, 25.0, 25.0])


def test_target_scaling_max_abs_and_fixed() -> None:
    assert q_scale_for(1111.0, 0.95) == pytest.approx(22220.0)
    st = TransitionStore(1, 1)
    st.add(
        np.array([[1.0], [2.0]]),
        np.array([0, 1]),
        np.array([[0.0], [3.0]]),
        np.array([[1.0], [1.0]]),
        np.array([True, False]),
    )
    x = np.random.default_rng(0).normal(size=(6, 2))
    q = QFunction(MLP((2, 5, 1), np.random.default_rng(1)), Scaling.identity(2, 3.0))
    before = q.value(x)
    q.set_q_scale(7.0)  # output layer rescaled: Q unchanged
    np.testing.assert_allclose(q.value(x), before, rtol=1e-13)
    assert q.scaling.q_scale == 7.0
    raw = build_patterns(st, q, GAMMA, np.array([-2.0]), _enc, 2).target * 7.0
    it = nfq_iteration(q, st, np.array([-2.0]), _enc, 2, NFQConfig(epochs=3))
    assert it.q_scale == q.scaling.q_scale == pytest.approx(np.abs(raw).max(), rel=1e-14)
    q2 = QFunction(MLP((2, 5, 1), np.random.default_rng(1)), Scaling.identity(2, 3.0))
    it2 = nfq_iteration(q2, st, np.array([-2.0]), _enc, 2, NFQConfig(target_scaling="fixed"))
    assert it2.q_scale == q2.scaling.q_scale == 3.0


@dataclass
class _Fixed:
    q: np.ndarray

    def value(self, x: np.ndarray) -> np.ndarray:
        return self.q


def test_greedy_actions_ties_go_to_the_lowest_index() -> None:
    q = np.array([[[1.0, 3.0, 3.0, 0.0, 3.0], [2.0, 2.0, 2.0, 2.0, 2.0]]])
    a = greedy_actions(_Fixed(q), np.zeros((1, 2, 5, 15)))
    np.testing.assert_array_equal(a, [[1, 0]])
    # a real network: one forward pass over (..., A, D) equals the per-pattern argmax
    m = MLP((3, 6, 1), np.random.default_rng(0))
    x = np.random.default_rng(1).normal(size=(4, 7, 5, 3))
    expect = np.argmax(m.forward(x)[..., 0], axis=-1)
    np.testing.assert_array_equal(greedy_actions(m, x), expect)


def test_exploration_schedules() -> None:
    lin = ExplorationSchedule("epsilon", 0.5, 0.1, decay_episodes=4)
    assert [lin.value(k) for k in (0, 2, 4, 100)] == pytest.approx([0.5, 0.3, 0.1, 0.1])
    geo = ExplorationSchedule("boltzmann", 8.0, 0.5, decay_episodes=4, decay="exponential")
    assert [geo.value(k) for k in (0, 2, 4, 9)] == pytest.approx([8.0, 2.0, 0.5, 0.5])
    rng = np.random.default_rng(0)
    q = np.tile(np.array([0.0, 1.0, 0.5, -1.0, 0.2]), (100_000, 1))
    # epsilon 1: uniform; epsilon 0: greedy
    a = ExplorationSchedule("epsilon", 1.0, 1.0).select(q, 0, rng)
    np.testing.assert_allclose(np.bincount(a, minlength=5) / a.size, 0.2, atol=0.01)
    assert np.all(ExplorationSchedule("epsilon", 0.0, 0.0).select(q, 0, rng) == 1)
    # Boltzmann: frequencies follow softmax(q / T); 4 sigma of a binomial with n = 1e5
    t = 0.5
    p = np.exp(q[0] / t) / np.exp(q[0] / t).sum()
    a = ExplorationSchedule("boltzmann", t, t).select(q, 0, rng)
    freq = np.bincount(a, minlength=5) / a.size
    assert np.all(np.abs(freq - p) < 4 * np.sqrt(p * (1 - p) / a.size))
    cold = ExplorationSchedule("boltzmann", 1e-6, 1e-6).select(q[:1000], 0, rng)
    assert np.all(cold == 1)


def test_sign15_hint_to_goal_layout() -> None:
    h = sign15_hint_to_goal()
    assert h.x.shape == (1, 15) and h.target == 0.0 and h.n_equivalent == 100.0
    np.testing.assert_array_equal(h.x[0, :7], 0.0)  # on track, no intruder
    np.testing.assert_array_equal(h.x[0, 7:11], ACTION_CODES[STRAIGHT])  # previous action
    np.testing.assert_array_equal(h.x[0, 11:], ACTION_CODES[STRAIGHT])  # action
    assert sign15_hint_to_goal(range(5)).x.shape == (5, 15)


# ----------------------------------------------------------------------------- small MDPs


@dataclass(frozen=True)
class Grid:
    """A deterministic grid world: goal cell 0 at the origin corner, terminal.

    A transition costs reward -1 unless it enters the goal (reward 0); moves into a
    wall keep the agent in place. ``shape = (n,)`` is the 1D corridor with actions
    left/right, ``(nx, ny)`` a 2D grid with left/right/down/up.
    """

    shape: tuple[int, ...]

    @property
    def moves(self) -> np.ndarray:
        eye = np.eye(len(self.shape), dtype=np.int64)
        return np.concatenate([[-e, e] for e in eye])

    @property
    def n_actions(self) -> int:
        return len(self.moves)

    def step(self, s: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s2 = np.clip(s + self.moves[a], 0, np.array(self.shape) - 1)
        goal = np.all(s2 == 0, axis=-1)
        return s2, (~goal).astype(float)[:, None], goal

    def states(self) -> np.ndarray:
        """All non-terminal cells (k, dim)."""
        g = np.stack(np.meshgrid(*[np.arange(n) for n in self.shape], indexing="ij"), -1)
        g = g.reshape(-1, len(self.shape))
        return g[np.any(g != 0, axis=1)]

    def optimal_q(self) -> np.ndarray:
        """Q* (k, A) on :meth:`states` by value iteration (to machine precision)."""
        s = self.states()
        idx = {tuple(c): i for i, c in enumerate(s)}
        q = np.zeros((len(s), self.n_actions))
        nxt = []
        for a in range(self.n_actions):
            s2, c, goal = self.step(s, np.full(len(s), a))
            j = np.array([idx.get(tuple(c2), -1) for c2 in s2])
            nxt.append((j, -c[:, 0], goal))
        for _ in range(2000):
            v = q.max(axis=1)
            q = np.stack([r + GAMMA * np.where(g, 0.0, v[j]) for j, r, g in nxt], axis=1)
        return q

    def encode(self, obs: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Cell coordinates and a one-hot action."""
        return np.concatenate([obs, np.eye(self.n_actions)[a]], axis=1)

    def scaling(self) -> Scaling:
        d, n = len(self.shape), self.n_actions
        lo, hi = np.zeros(d + n), np.concatenate([np.array(self.shape) - 1.0, np.ones(n)])
        # initial q_scale = max |r| = 1: the random initial Q is about one reward; the
        # default "max_abs" target scaling then follows the growing range of the targets
        return Scaling.from_ranges(lo, hi, q_scale=1.0)


def _full_store(g: Grid) -> TransitionStore:
    """Every (s, a) pair of the MDP once (pure batch NFQ)."""
    s = np.repeat(g.states(), g.n_actions, axis=0)
    a = np.tile(np.arange(g.n_actions), len(g.states()))
    s2, c, goal = g.step(s, a)
    st = TransitionStore(len(g.shape), 1)
    st.add(s.astype(float), a, s2.astype(float), c, goal)
    return st


def _check_optimal(g: Grid, q: QFunction) -> None:
    s = g.states().astype(float)
    enc = encode_all_actions(g.encode, s, g.n_actions)
    q_star = g.optimal_q()
    a = greedy_actions(q, enc)
    # greedy in every non-terminal state (where several actions are optimal, any of them)
    chosen = q_star[np.arange(len(s)), a]
    np.testing.assert_allclose(chosen, q_star.max(axis=1), atol=1e-9)
    # Q within 10% of Q* (with a floor of 1 reward unit where Q* = 0 next to the goal)
    err = np.abs(q.value(enc) - q_star) / np.maximum(np.abs(q_star), 1.0)
    assert err.max() < 0.10


def _pure_batch_nfq(g: Grid, seed: int, iters: int) -> QFunction:
    q = QFunction(
        MLP((len(g.shape) + g.n_actions, 20, 20, 1), np.random.default_rng(seed)), g.scaling()
    )
    st = _full_store(g)
    for _ in range(iters):
        nfq_iteration(q, st, np.array([-1.0]), g.encode, g.n_actions, NFQConfig(gamma=GAMMA))
    return q


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nfq_corridor_reaches_the_optimal_policy(seed: int) -> None:
    """1D corridor of 8 cells, goal at cell 0, reward -1 per step, gamma 0.95."""
    g = Grid((8,))
    assert g.optimal_q()[-1, 0] == pytest.approx(-(1 - GAMMA**6) / (1 - GAMMA), rel=1e-12)
    _check_optimal(g, _pure_batch_nfq(g, seed, iters=20))


@pytest.mark.parametrize("seed", [0, 1])
def test_nfq_2d_grid_reaches_the_optimal_policy(seed: int) -> None:
    """4 x 4 grid, 4 actions, goal in a corner: optimal actions are often tied."""
    g = Grid((4, 4))
    _check_optimal(g, _pure_batch_nfq(g, seed, iters=20))


class _GridEnv:
    """B parallel episodes of a :class:`Grid` from random non-goal cells (the BatchEnv)."""

    def __init__(self, g: Grid, b: int, max_len: int) -> None:
        self.g, self.b, self.max_len = g, b, max_len
        self.n_actions = g.n_actions
        self.s = np.zeros((b, len(g.shape)), np.int64)
        self.t = 0

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        cells = self.g.states()
        self.s, self.t = cells[rng.integers(0, len(cells), self.b)], 0
        return self.s.astype(float)

    def step(self, actions: np.ndarray) -> EnvStep:
        s2, c, goal = self.g.step(self.s, actions)
        self.s, self.t = s2, self.t + 1
        return EnvStep(s2.astype(float), c, goal, np.full(self.b, self.t >= self.max_len))


def _growing(seed: int, rounds: int = 8) -> tuple[QFunction, list[float]]:
    g = Grid((8,))
    rng = np.random.default_rng(seed)
    q = QFunction(MLP((3, 20, 20, 1), rng), g.scaling())
    st = TransitionStore(1, 1)
    sched = ExplorationSchedule("epsilon", 1.0, 0.1, decay_episodes=6)
    means = growing_batch(
        _GridEnv(g, 4, 10),
        q,
        st,
        g.encode,
        np.array([-1.0]),
        sched,
        rng,
        n_rounds=rounds,
        max_steps=20,
        iterations_per_round=2,
    )
    return q, means


def test_growing_batch_learns_the_corridor_and_is_deterministic() -> None:
    q, means = _growing(3)
    _check_optimal(Grid((8,)), q)
    q2, means2 = _growing(3)
    assert q2.mlp.params.tobytes() == q.mlp.params.tobytes()  # bitwise equal
    assert means2 == means
    q3, _ = _growing(4)
    assert not np.array_equal(q3.mlp.params, q.mlp.params)


def test_pure_batch_nfq_is_bitwise_deterministic() -> None:
    g = Grid((8,))
    a, b, c = (_pure_batch_nfq(g, s, iters=5) for s in (7, 7, 8))
    assert a.mlp.params.tobytes() == b.mlp.params.tobytes()
    assert not np.array_equal(a.mlp.params, c.mlp.params)
