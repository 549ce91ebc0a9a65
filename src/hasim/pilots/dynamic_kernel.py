"""numba kernel of the dynamic level-k belief rule (issue 13; reference: hasim.pilots.dynamic).

:func:`belief_rule` does in one pass over the aircraft what
:meth:`hasim.pilots.dynamic.DynamicLevelK.decide` does with numpy for the ``"belief"``
and ``"capped"`` variants once the level policies have acted: reset the belief on a
new intruder, the evidence update (variant B), the reply to the most likely level
(:func:`hasim.pilots.dynamic.best_response_level`), the hold, and the action of the
level played. Same operations in the same order, so the same bits
(``tests/test_dynamic.py`` drives both on random inputs and through simulations).
Imported only through :func:`hasim.kernels.import_kernels` (it imports numba).
"""

from __future__ import annotations

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)
from hasim.dynamics.state import MANNED
from hasim.pilots.actions import STRAIGHT

__all__ = ["belief_rule"]

_MANNED: int = MANNED
_STRAIGHT: int = STRAIGHT


@numba.njit(cache=True, nogil=True)
def belief_rule(
    controlled: np.ndarray,
    status: np.ndarray,
    att: np.ndarray,
    traffic: np.ndarray,
    kind: np.ndarray,
    prev_action: np.ndarray,
    prev_observer: np.ndarray,
    prev_pred: np.ndarray,
    acts: np.ndarray,
    belief: np.ndarray,
    belief_about: np.ndarray,
    current_level: np.ndarray,
    prior: np.ndarray,
    reply: np.ndarray,
    base_level: int,
    increment: float,
    tie_rtol: float,
    hold: bool,
    have_prev: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One decision of the belief rule for (W, N) aircraft.

    Args:
        controlled, status, att, traffic: (W, N) this policy's rows and the
            observation's intruder status, attended intruder (-1: none) and traffic flag.
        kind, prev_action: (W, N) aircraft kinds and the previous decision's actions.
        prev_observer, prev_pred: the previous observation's ``observer`` (W, N) and the
            level 0-2 policies' actions then (3, W, N) (unused unless ``have_prev``).
        acts: (L, W, N) int8, every level policy's action now (L >= 3).
        belief, belief_about, current_level: the memory, (W, N, 3), (W, N), (W, N).
        prior: (3,) belief of a new intruder; reply: (3,) level played per intruder level.
        base_level, increment, tie_rtol, hold: the rule's parameters.
        have_prev: a previous decision exists (else no evidence).

    Returns:
        ``(belief, belief_about, evidence, level, action)``, new arrays.
    """
    w_n, n = status.shape
    n_lv = prior.shape[0]
    bel = belief.copy()
    about = belief_about.copy()
    evidence = np.zeros((w_n, n), np.bool_)
    level = np.empty((w_n, n), np.int8)
    action = np.empty((w_n, n), np.int8)
    upd = np.empty(n_lv)
    for w in range(w_n):
        for i in range(n):
            a = att[w, i]
            has = controlled[w, i] and status[w, i] == 1 and a >= 0
            j = a if a >= 0 else 0
            if has and a != about[w, i]:
                for k in range(n_lv):
                    bel[w, i, k] = prior[k]
                about[w, i] = a
            if have_prev:
                p0 = prev_pred[0, w, j]
                p1 = prev_pred[1, w, j]
                p2 = prev_pred[2, w, j]
                coincide = p0 == p1 and p1 == p2
                ev = has and prev_observer[w, j] and kind[w, j] == _MANNED and not coincide
                if ev:
                    took = prev_action[w, j]
                    for k in range(n_lv):
                        upd[k] = bel[w, i, k] + (increment if prev_pred[k, w, j] == took else 0.0)
                    total = upd[0]
                    for k in range(1, n_lv):
                        total = total + upd[k]
                    for k in range(n_lv):
                        bel[w, i, k] = upd[k] / total
                    evidence[w, i] = True
            # the reply to the most likely level (best_response_level)
            top = bel[w, i, 0]
            for k in range(1, n_lv):
                if bel[w, i, k] > top:
                    top = bel[w, i, k]
            cut = top - tie_rtol * abs(top)
            keep = False
            highest = 0
            for k in range(n_lv):
                if bel[w, i, k] >= cut:
                    highest = k
                    if reply[k] == base_level:
                        keep = True
            on_conflict = base_level if keep else reply[highest]
            if has:
                lv = on_conflict
            elif hold and controlled[w, i] and traffic[w, i] == 1:
                lv = current_level[w, i]
            else:
                lv = base_level
            level[w, i] = lv
            action[w, i] = acts[lv, w, i] if controlled[w, i] else _STRAIGHT
    return bel, about, evidence, level, action
