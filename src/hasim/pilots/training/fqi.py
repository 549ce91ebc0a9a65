"""NFQ iterations on distinct patterns, with an absorbing goal region (DESIGN 6, "NFQ").

Used by :mod:`hasim.pilots.training.trainer`. Two ideas, both exact reformulations:

* **Distinct patterns.** In the sign encoding the inputs are discrete, so most of
  the ~10^5 transitions share their (s, a) input. Training on the distinct inputs
  with their mean target, weighted by their count, has exactly the gradient of the
  full pattern set (``sum_i (y - t_i)^2 = n (y - mean t)^2 + const``), at a tiny
  fraction of the cost; the maximum over s' is likewise taken once per distinct s'.
* **Goal region** (Riedmiller 2005's S+; DESIGN 6 hint-to-goal): no intruder
  detected, heading for the destination, flying straight
  (:func:`hasim.pilots.levelk.in_goal_region`, flagged per transition from the raw
  angles when it is recorded). The pilot flies straight there (goal rule), so the
  transitions that start in it are left out, and a transition into it is not
  bootstrapped: the goal is absorbing with value 0.

Targets are clipped to ``[min(r) / (1 - gamma), 0]`` (every reward is <= 0) and may
be fitted through the value rescaling h of :func:`hasim.pilots.levelk.value_transform`
(applied to each distinct pattern's mean target, so the mean itself is unbiased).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.pilots.actions import ACTION_CODES, N_ACTIONS
from hasim.pilots.encoding import STATE_DIM
from hasim.pilots.levelk import ValueTransform, value_transform, value_untransform
from hasim.pilots.mlp import QFunction
from hasim.pilots.training.nfq import TransitionStore
from hasim.pilots.training.rprop import RpropConfig, train
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["IterStats", "PatternIndex", "build_index", "fitted_q_iteration"]


@dataclass(frozen=True)
class PatternIndex:
    """Distinct NFQ inputs of a transition set (module doc, "Distinct patterns").

    Attributes:
        x: (U, 15) distinct unscaled (s, a) inputs.
        inv: (n,) transition -> row of ``x``.
        count: (U,) transitions per row.
        next_x: (V, 5, 15) inputs of every action at the distinct s'.
        next_inv: (n,) transition -> row of ``next_x``.
        reward: (n,) rewards (paper eq 11 with the config's weights).
        terminal: (n,) no bootstrap: s' terminal, or in the goal region (value 0).
    """

    x: FloatArray
    inv: IntArray
    count: FloatArray
    next_x: FloatArray
    next_inv: IntArray
    reward: FloatArray
    terminal: BoolArray


def _with_actions(states: FloatArray) -> FloatArray:
    """(V, 11) states -> (V, 5, 15) inputs of every action."""
    v = states.shape[0]
    st = np.broadcast_to(states[:, None, :], (v, N_ACTIONS, STATE_DIM))
    return np.concatenate([st, np.broadcast_to(ACTION_CODES, (v, N_ACTIONS, 4))], axis=-1)


def build_index(
    store: TransitionStore,
    weights: FloatArray,
    goal: BoolArray | None = None,
    next_goal: BoolArray | None = None,
) -> PatternIndex:
    """Distinct inputs and rewards (``-(terms @ weights)``) of the stored transitions.

    Args:
        store: all transitions.
        weights: (w1..w4) of paper eq 11.
        goal: (n,) s in the goal region; those transitions are left out (the goal
            rule decides there, and their value is 0). None: keep all.
        next_goal: (n,) s' in the goal region: not bootstrapped (value 0). None: none.
    """
    n = len(store)
    keep = np.ones(n, bool) if goal is None else ~np.asarray(goal, bool)[:n]
    nxt_goal = np.zeros(n, bool) if next_goal is None else np.asarray(next_goal, bool)[:n]
    obs, act, nxt = store.obs[keep], store.action[keep], store.next_obs[keep]
    x = np.concatenate([obs, ACTION_CODES[act]], axis=1)
    ux, inv, cnt = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    un, ninv = np.unique(nxt, axis=0, return_inverse=True)
    r = -(store.reward_terms[keep] @ np.asarray(weights, np.float64))
    return PatternIndex(
        ux,
        inv.ravel().astype(np.int64),
        cnt.astype(np.float64),
        _with_actions(un),
        ninv.ravel().astype(np.int64),
        r,
        store.terminal[keep] | nxt_goal[keep],
    )


@dataclass(frozen=True)
class IterStats:
    """One NFQ iteration: distinct patterns, Rprop epochs, scaled MSE start/end, q_scale."""

    n_patterns: int
    epochs: int
    mse_start: float
    mse_end: float
    q_scale: float


def fitted_q_iteration(
    q: QFunction,
    idx: PatternIndex,
    gamma: float,
    epochs: int,
    tol: float | None,
    rprop: RpropConfig,
    hint_x: FloatArray | None = None,
    hint_weight: float = 0.0,
    pattern_weight: str = "count",
    transform: ValueTransform = "none",
    max_patterns: int | None = None,
    rng: np.random.Generator | None = None,
) -> IterStats:
    """One NFQ iteration on distinct patterns (in place; exact, see the module doc).

    Targets ``r + gamma max_a' Q(s', a')`` (``r`` at terminal s'), clipped to
    ``[min(r) / (1 - gamma), 0]``, averaged per distinct input; the target scale is
    set to the largest |target| (output layer rescaled, Q unchanged); iRprop+ on the
    count-weighted patterns plus the optional hint-to-goal patterns (target 0).

    ``max_patterns``: fit Rprop on a uniform random subset of at most this many
    distinct patterns (drawn from ``rng``), for encodings whose inputs do not repeat
    (continuous); the targets are still computed for every pattern. None: all.
    """
    q_next = value_untransform(q.value(idx.next_x).max(axis=-1), transform)[idx.next_inv]
    t = idx.reward + gamma * np.where(idx.terminal, 0.0, q_next)
    lo = min(float(idx.reward.min(initial=0.0)), -1e-9) / (1.0 - gamma)
    t = np.clip(t, lo, 0.0)
    mean_t = np.bincount(idx.inv, weights=t, minlength=idx.x.shape[0]) / idx.count
    x, y = idx.x, value_transform(mean_t, transform)
    if pattern_weight == "count":
        w = idx.count
    elif pattern_weight == "sqrt":
        w = np.sqrt(idx.count)
    else:
        w = 1.0 + np.log(idx.count)
    if max_patterns is not None and x.shape[0] > max_patterns:
        if rng is None:
            raise ValueError("nfq: subsampling patterns needs an rng")
        sel = np.sort(rng.choice(x.shape[0], size=max_patterns, replace=False))
        x, y, w = x[sel], y[sel], w[sel]
    if hint_x is not None and hint_weight > 0.0:
        x = np.concatenate([x, hint_x])
        y = np.concatenate([y, np.zeros(hint_x.shape[0])])
        w = np.concatenate([w, np.full(hint_x.shape[0], hint_weight / hint_x.shape[0])])
    scale = float(np.max(np.abs(y), initial=0.0))
    if scale > 0.0:
        q.set_q_scale(scale)
    ys = y / q.scaling.q_scale
    hist = train(q.mlp, q.scaling.scale_x(x), ys, epochs, tol, config=rprop, sample_weight=w)
    return IterStats(x.shape[0], hist.size - 1, float(hist[0]), float(hist[-1]), q.scaling.q_scale)
