"""Greedy-action tables (hasim.pilots.greedy_table) against the network they replace."""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import numpy as np
import pytest

from hasim.dynamics.state import AircraftState
from hasim.pilots.actions import N_ACTIONS, STRAIGHT
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.encoding import encode_all_actions, encode_state
from hasim.pilots.greedy_table import (
    MARGIN_RTOL,
    N_STATES,
    all_action_inputs,
    build_table,
    state_index,
    state_inputs,
)
from hasim.pilots.levelk import LevelKPolicy, obs_params_for, value_untransform
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.policy_store import SHIPPED_HORIZONS_NM, SHIPPED_LEVELS, load_policy
from hasim.pilots.training.env import encounter_batch
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.types import Int8Array

SIX = [(k, h) for k in SHIPPED_LEVELS for h in SHIPPED_HORIZONS_NM]
ALL_INPUTS = all_action_inputs()
STATE_INPUTS = state_inputs()


def _reference(p: LevelKPolicy) -> LevelKPolicy:
    ref = copy.copy(p)
    ref.greedy_lookup = False
    return ref


class Spy:
    """Flies ``inner`` (table path) and checks every decision against the network path."""

    def __init__(self, inner: LevelKPolicy) -> None:
        self.inner, self.ref = inner, _reference(inner)
        self.name, self.obs_params = inner.name, inner.obs_params
        self.states: set[int] = set()
        self.rows = 0

    def reset(self, state: AircraftState) -> None:
        """No memory."""

    def decide(self, c: DecisionContext) -> Int8Array:
        got = self.inner.decide(c)
        np.testing.assert_array_equal(got, self.ref.decide(c))
        obs = c.observation(self.obs_params)
        np.testing.assert_array_equal(self.inner.act_from_obs(obs), self.ref.act_from_obs(obs))
        idx = np.nonzero(obs.observer)
        s, ok = state_index(obs, idx)
        assert ok
        # the enumerated inputs are exactly what the encoder gives these observations
        np.testing.assert_array_equal(STATE_INPUTS[s], encode_state(obs)[idx])
        np.testing.assert_array_equal(ALL_INPUTS[s], encode_all_actions(obs)[idx])
        self.states.update(s.tolist())
        self.rows += int(s.size)
        return got


def test_state_enumeration_is_complete_and_ordered() -> None:
    st = state_inputs()
    assert st.shape == (N_STATES, 11) and N_STATES == 20250
    assert np.unique(st, axis=0).shape[0] == N_STATES  # every state once
    x = all_action_inputs()
    assert x.shape == (N_STATES, N_ACTIONS, 15)
    np.testing.assert_array_equal(x[:, :, :11], np.broadcast_to(st[:, None], (N_STATES, 5, 11)))


@pytest.mark.parametrize(("level", "h"), SIX)
def test_shipped_tables_are_sure_and_batch_invariant(level: int, h: float) -> None:
    p = load_policy(level, h)
    table = p.greedy_table()
    assert table.n_unsure == 0
    x = all_action_inputs()
    z = p.q.value(x)
    # the spread of the network output over batch compositions: whole, permuted,
    # chunks of 7, one state at a time (a sample), reversed
    rng = np.random.default_rng(level * 10 + int(h))
    perm = rng.permutation(N_STATES)
    zp = np.empty_like(z)
    zp[perm] = p.q.value(x[perm])
    zc = np.concatenate([p.q.value(x[a : a + 7]) for a in range(0, N_STATES, 7)])
    some = np.arange(0, N_STATES, 101)
    z1 = np.stack([p.q.value(x[i : i + 1])[0] for i in some])
    zr = p.q.value(x[::-1])[::-1]
    spread = max(
        float(np.abs(zp - z).max()),
        float(np.abs(zc - z).max()),
        float(np.abs(z1 - z[some]).max()),
        float(np.abs(zr - z).max()),
    )
    assert spread < 1e-12
    # every state's lead (reward units) is far beyond the spread: dQ/dz <= 50 for the
    # value rescaling at |Q| <= 550, so a spread of z moves Q by at most 50 times it
    assert table.margin.min() > 1e6 * 50.0 * spread
    assert table.margin.min() > MARGIN_RTOL * 1e3
    for zz in (z, zp, zc, zr):
        best = np.argmax(value_untransform(zz, p.transform), axis=-1)
        np.testing.assert_array_equal(best, table.actions)


@pytest.mark.parametrize(("level", "h"), [(1, 10.0), (2, 10.0), (1, 5.0)])
def test_table_path_equals_network_path_in_closed_loop(level: int, h: float) -> None:
    spy = Spy(load_policy(level, h))
    enc = encounter_batch(120, np.random.default_rng(50 + level), p_multi=0.3)
    pilots = PilotSet((spy,), np.zeros(enc.state.active.shape, np.int64))
    simulate(enc.state, enc.plan, SimParams(duration_s=200.0), pilots, np.random.default_rng(0))
    assert spy.rows > 10000 and len(spy.states) > 100  # many decisions, many states


def _tied_policy() -> LevelKPolicy:
    """A network whose output ignores the action: every state is a five-way tie."""
    mlp = MLP(rng=np.random.default_rng(3))
    mlp.weights[0][11:] = 0.0
    return LevelKPolicy(QFunction(mlp, Scaling.identity(15)), 1, obs_params_for(10.0))


def _observations() -> Any:
    enc = encounter_batch(60, np.random.default_rng(9), p_multi=0.3)
    seen: list[Any] = []

    class Grab(Spy):
        def decide(self, c: DecisionContext) -> Int8Array:
            seen.append(c.observation(self.obs_params))
            return self.inner.decide(c)

    pilots = PilotSet((Grab(load_policy(1, 10.0)),), np.zeros(enc.state.active.shape, np.int64))
    simulate(enc.state, enc.plan, SimParams(duration_s=150.0), pilots, np.random.default_rng(0))
    return seen


def test_unsure_states_and_unknown_values_fall_back_to_the_network() -> None:
    tied = _tied_policy()
    assert tied.greedy_table().n_unsure == N_STATES
    obs_list = _observations()
    for obs in obs_list[::6]:
        np.testing.assert_array_equal(tied.act_from_obs(obs), _reference(tied).act_from_obs(obs))
    p = load_policy(1, 10.0)
    for obs in obs_list[::6]:
        odd = dataclasses.replace(obs, enc_h=np.where(obs.status == 1, 0.3, obs.enc_h))
        _, ok = state_index(odd, np.nonzero(odd.observer))
        assert ok == (not np.any(odd.observer & (odd.status == 1)))
        np.testing.assert_array_equal(p.act_from_obs(odd), _reference(p).act_from_obs(odd))


def test_a_changed_network_gets_a_new_table() -> None:
    p = _tied_policy()
    before = p.greedy_table()
    p.q.mlp.weights[0][11:] = np.random.default_rng(4).uniform(-0.5, 0.5, (4, 20))
    after = p.greedy_table()
    assert after is not before and after.n_unsure == 0
    z = p.q.value(all_action_inputs())
    np.testing.assert_array_equal(after.actions, np.argmax(z, axis=-1))
    assert np.any(after.actions != STRAIGHT)


def test_build_table_checks_shapes_and_marks_close_calls() -> None:
    z = np.zeros((N_STATES, N_ACTIONS))
    z[:, 3] = 1.0
    z[0, 4] = 1.0 - 1e-12  # a near tie: unsure
    t = build_table(z, z)
    assert t.actions[0] == -1 and np.all(t.actions[1:] == 3) and t.n_unsure == 1
    with pytest.raises(ValueError, match="greedy table"):
        build_table(z[:5], z[:5])
