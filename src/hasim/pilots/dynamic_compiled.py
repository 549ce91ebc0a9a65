"""The compiled decision of a dynamic level-k belief pilot (``kernels = "compiled"``).

:func:`decide_compiled` is :meth:`hasim.pilots.dynamic.DynamicLevelK.decide` for the
``"belief"`` and ``"capped"`` variants with the rule in one numba pass
(:func:`hasim.pilots.dynamic_kernel.belief_rule`); the level policies act as on the
numpy path. The same bits (``tests/test_dynamic_compiled.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hasim.kernels import as_contiguous, import_kernels
from hasim.pilots.actions import STRAIGHT
from hasim.pilots.base import DecisionContext
from hasim.pilots.observation import Observation
from hasim.types import Int8Array, IntArray

if TYPE_CHECKING:
    from hasim.pilots.dynamic import DynamicLevelK

__all__ = ["decide_compiled"]


def decide_compiled(
    pilot: DynamicLevelK,
    ctx: DecisionContext,
    obs: Observation,
    att: IntArray,
    tie_rtol: float,
) -> Int8Array:
    """One decision of ``pilot`` (a belief variant) by the kernel; updates its memory.

    Args:
        pilot: the dynamic pilot (its memory is replaced by the new one).
        ctx: the decision context; obs: its observation with the pilot's parameters.
        att: (W, N) attended intruders (-1: none); the kernel finds the controlled
            pilots with a detected conflict itself.
        tie_rtol: relative tolerance of tied beliefs
            (:data:`hasim.pilots.dynamic.TIE_RTOL`).
    """
    n_levels = pilot.prior.shape[0]
    shape = obs.status.shape
    stack = np.full((len(pilot.policies), *shape), STRAIGHT, np.int8)
    for k in pilot.needed_levels:
        stack[k] = pilot.level_actions(ctx, k, obs)
    have_prev = pilot.prev_pred is not None and pilot.prev_obs is not None
    prev_pred = pilot.prev_pred if pilot.prev_pred is not None else stack[:n_levels]
    prev_obs = pilot.prev_obs if pilot.prev_obs is not None else obs
    kernel = import_kernels("hasim.pilots.dynamic_kernel").belief_rule
    bel, about, ev, level, action = kernel(
        *as_contiguous(np.bool_, ctx.controlled),
        *as_contiguous(np.int8, obs.status),
        *as_contiguous(np.int64, att),
        *as_contiguous(np.int8, obs.traffic, ctx.state.kind, ctx.prev_action),
        *as_contiguous(np.bool_, prev_obs.observer),
        *as_contiguous(np.int8, prev_pred, stack),
        *as_contiguous(np.float64, pilot.belief),
        *as_contiguous(np.int64, pilot.belief_about),
        *as_contiguous(np.int8, pilot.current_level),
        *as_contiguous(np.float64, pilot.prior),
        *as_contiguous(np.int64, pilot.reply_table),
        pilot.base_level,
        pilot.increment,
        tie_rtol,
        pilot.hold,
        have_prev,
    )
    pilot.belief, pilot.belief_about, pilot.evidence = bel, about, ev
    pilot.current_level = level
    pilot.prev_obs = obs
    pilot.prev_pred = stack[:n_levels].copy()
    out: Int8Array = action
    return out
