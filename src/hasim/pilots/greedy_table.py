"""Greedy-action tables of sign-encoded level-k policies (issue 13: no forward pass per decision).

With the paper's sign encoding (:mod:`hasim.pilots.encoding`) the 11 action-independent
network inputs take finitely many values: sign(beta_H), sign(beta_V), sign(phi_H),
sign(phi_V) in {-1, 0, 1}, the intruder status in {0, 1}, ``enc_h`` and ``enc_v`` in
{-1, -0.5, 0, 0.5, 1} and the previous action in 0..4: ``3 * 3 * 2 * 3 * 3 * 5 * 5 * 5 =``
:data:`N_STATES` = 20250 states. A greedy policy is therefore a table from state to
action. :func:`build_table` evaluates the network once on every state and every action
(101250 rows, a few milliseconds) and keeps, per state, the action
:meth:`~hasim.pilots.levelk.LevelKPolicy.act_from_obs` would pick: ``argmax`` of the
untransformed Q-values, ties to the lowest index.

**Why the table gives the network's bits.** A BLAS product does not give a row the same
bits in every batch (its summation order depends on the batch shape), which is why
batched worlds evaluate the network world by world (``per_world``). The rounding
differences are a few units in the last place of values of order 1-25 (measured:
``tests/test_greedy_table.py`` evaluates every state in five batch compositions). A
state's greedy action can only depend on the batch when its two best Q-values are that
close. :func:`build_table` marks a state *unsure* (-1) when the gap between its best and
second-best value is below :data:`MARGIN_RTOL` times ``1 + |best|``, in the network's
output and in reward units: a margin 10^6 times the measured rounding spread. Every
other state's action is the one any batch gives. Where a row of a decision falls on an
unsure state, or outside the enumerated values (a non-finite angle), the policy runs
the network as before for the whole decision, so the table never changes a result.
The six shipped policies have no unsure state (tested).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hasim.pilots.actions import ACTION_CODES, N_ACTIONS
from hasim.pilots.observation import Observation
from hasim.types import FloatArray, Int8Array, IntArray

__all__ = [
    "ENC_VALUES",
    "MARGIN_RTOL",
    "N_STATES",
    "RADICES",
    "GreedyTable",
    "all_action_inputs",
    "build_table",
    "memo_table",
    "state_index",
    "state_inputs",
]

ENC_VALUES: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
"""Values of ``enc_h`` / ``enc_v`` (0 when no intruder is detected)."""
RADICES: tuple[int, ...] = (3, 3, 2, 3, 3, 5, 5, 5)
"""Digits of a state, most significant first: sign(beta_H), sign(beta_V), status,
sign(phi_H), sign(phi_V), enc_h, enc_v, previous action."""
N_STATES: int = int(np.prod(RADICES))
"""Number of sign-encoded states (20250)."""
MARGIN_RTOL: float = 1e-9
"""A state is unsure when its best Q-value leads the second by less than
``MARGIN_RTOL * (1 + |best|)`` (network output or reward units)."""


def _digits() -> IntArray:
    """(N_STATES, 8) digits of every state, in index order (last digit fastest)."""
    grids = np.meshgrid(*[np.arange(r) for r in RADICES], indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=-1)


def state_inputs() -> FloatArray:
    """(N_STATES, 11) float64: the 11 action-independent inputs of every state.

    Row ``s`` is what :func:`hasim.pilots.encoding.encode_state` gives for an
    observation whose :func:`state_index` is ``s``.
    """
    d = _digits()
    enc = np.asarray(ENC_VALUES)
    cols = [
        d[:, 0] - 1.0,
        d[:, 1] - 1.0,
        d[:, 2].astype(np.float64),
        d[:, 3] - 1.0,
        d[:, 4] - 1.0,
        enc[d[:, 5]],
        enc[d[:, 6]],
    ]
    base = np.stack(cols, axis=-1)
    out: FloatArray = np.concatenate([base, ACTION_CODES[d[:, 7]]], axis=-1)
    return out


def all_action_inputs() -> FloatArray:
    """(N_STATES, 5, 15): every state with every action, as ``encode_all_actions`` lays it."""
    st = state_inputs()
    st5 = np.broadcast_to(st[:, None, :], (N_STATES, N_ACTIONS, st.shape[1]))
    act5 = np.broadcast_to(ACTION_CODES, (N_STATES, N_ACTIONS, 4))
    out: FloatArray = np.concatenate([st5, act5], axis=-1)
    return out


def state_index(obs: Observation, idx: tuple[IntArray, ...]) -> tuple[IntArray, bool]:
    """The state index of the observation rows ``obs.<field>[idx]``.

    Returns:
        ``(s, ok)``: (R,) int64 indices, and False when a row has a value outside the
        enumerated ones (then ``s`` must not be used).
    """
    sbh = obs.sgn_beta_h[idx].astype(np.int64) + 1
    sbv = obs.sgn_beta_v[idx].astype(np.int64) + 1
    st = obs.status[idx].astype(np.int64)
    sph = np.sign(obs.phi_h[idx])
    spv = np.sign(obs.phi_v[idx])
    eh = obs.enc_h[idx] * 2.0 + 2.0
    ev = obs.enc_v[idx] * 2.0 + 2.0
    pa = obs.prev_action[idx].astype(np.int64)
    floats = np.concatenate([sph, spv, eh, ev])
    ok = bool(
        np.all(np.isfinite(floats))
        and np.all(floats == np.round(floats))
        and np.all((sbh >= 0) & (sbh <= 2) & (sbv >= 0) & (sbv <= 2))
        and np.all((st >= 0) & (st <= 1) & (pa >= 0) & (pa < N_ACTIONS))
        and np.all((eh >= 0) & (eh <= 4) & (ev >= 0) & (ev <= 4))
    )
    if not ok:
        return np.zeros(sbh.shape, np.int64), False
    digits = [
        sbh,
        sbv,
        st,
        (sph + 1).astype(np.int64),
        (spv + 1).astype(np.int64),
        eh.astype(np.int64),
        ev.astype(np.int64),
        pa,
    ]
    s = np.zeros(sbh.shape, np.int64)
    for d, r in zip(digits, RADICES, strict=True):
        s = s * r + d
    return s, True


@dataclass(frozen=True)
class GreedyTable:
    """A greedy policy as a table.

    Attributes:
        actions: (N_STATES,) int8, the greedy action of each state, -1 where unsure.
        margin: (N_STATES,) float64, the best Q-value's lead over the second, reward units.
    """

    actions: Int8Array
    margin: FloatArray

    @property
    def n_unsure(self) -> int:
        """States whose action the table does not decide."""
        return int(np.count_nonzero(self.actions < 0))


def _lead(v: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(best, best - second best) along the last axis."""
    top2 = np.sort(v, axis=-1)[..., -2:]
    return top2[..., 1], top2[..., 1] - top2[..., 0]


def build_table(z: FloatArray, qv: FloatArray) -> GreedyTable:
    """The table from the network output ``z`` and Q-values ``qv``, both (N_STATES, 5).

    ``z`` is what the network gives on :func:`all_action_inputs` (``QFunction.value``),
    ``qv`` its untransformed values, on which the policy takes its ``argmax``.
    """
    if z.shape != (N_STATES, N_ACTIONS) or qv.shape != z.shape:
        raise ValueError(f"greedy table: values must be ({N_STATES}, {N_ACTIONS}), got {z.shape}")
    best = np.argmax(qv, axis=-1).astype(np.int8)
    zb, zlead = _lead(z)
    qb, qlead = _lead(qv)
    sure = (zlead > MARGIN_RTOL * (1.0 + np.abs(zb))) & (qlead > MARGIN_RTOL * (1.0 + np.abs(qb)))
    sure &= np.argmax(z, axis=-1) == best
    actions: Int8Array = np.where(sure, best, np.int8(-1)).astype(np.int8)
    return GreedyTable(actions, qlead)


_MEMO: dict[bytes, GreedyTable] = {}
_MEMO_MAX: int = 32
"""Tables kept per process (a training run makes a new network every iteration)."""


def memo_table(key: bytes, make: Callable[[], GreedyTable]) -> GreedyTable:
    """The table of the network identified by ``key`` (its exact parameter bytes), built once.

    A bounded memo of the pure function "network -> table": the shipped policies are
    loaded as new objects for every run, and share one table per process.
    """
    table = _MEMO.get(key)
    if table is None:
        table = make()
        if len(_MEMO) >= _MEMO_MAX:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = table
    return table
