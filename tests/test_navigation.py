"""The navigation rule of the level-k pilots (DESIGN 6.1): an empty horizon, fly the plan."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.geometry.angles import wrap_pi
from hasim.pilots.actions import DOWN, LEFT, PITCH_STEP_RAD, RIGHT, STRAIGHT, UP, apply_actions
from hasim.pilots.base import DecisionContext
from hasim.pilots.levelk import (
    Level0Policy,
    LevelKPolicy,
    navigation_actions,
    navigation_mask,
    obs_params_for,
)
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.observation import Observation, observe
from hasim.pilots.policy_store import load_policy, load_policy_file, policies_dir, policy_filename
from hasim.pilots.training.env import encounter_batch, run_pair
from test_observation import random_worlds, scene

D2R = math.pi / 180.0
_BASE = observe(*scene([]))


def _obs(beta_h_cmd: list[float], pitch_cmd: list[float], ideal_pitch: list[float]) -> Observation:
    """Observations of M pilots (shape (M,)) with the given command angles, rad."""
    bh = np.asarray(beta_h_cmd, float)
    pc = np.asarray(pitch_cmd, float)
    return dataclasses.replace(
        _BASE, beta_h_cmd=bh, pitch_cmd=pc, beta_v_cmd=pc - np.asarray(ideal_pitch, float)
    )


def test_worked_cases() -> None:
    cases = [
        # (heading cmd minus ideal, pitch cmd, ideal pitch) deg -> action
        ((0.0, 10.0, 0.0), DOWN),  # level off after a climb
        ((0.0, 0.0, -1.0), STRAIGHT),  # 1 deg below is closer than a 10 deg descent
        ((0.0, 0.0, -6.0), DOWN),  # 4 deg off beats 6 deg off
        ((0.0, -10.0, 0.5), UP),
        ((50.0, 0.0, 0.0), LEFT),  # 50 deg right of the line: turn back left
        ((-50.0, 0.0, 0.0), RIGHT),
        ((20.0, 0.0, 0.0), STRAIGHT),  # a turn would leave it 25 deg off the other way
        ((50.0, 10.0, 0.0), LEFT),  # the turn gains 45 deg, the pitch 10 deg
        ((0.0, 10.0, 10.0), STRAIGHT),  # on the line: keep it
    ]
    o = _obs(
        [c[0][0] * D2R for c in cases], [c[0][1] * D2R for c in cases],
        [c[0][2] * D2R for c in cases],
    )  # fmt: skip
    assert navigation_actions(o).tolist() == [c[1] for c in cases]


@settings(max_examples=200, deadline=None)
@given(
    bh=st.floats(-math.pi, math.pi),
    pitch=st.sampled_from([-10.0, 0.0, 10.0]),
    ideal=st.floats(-30.0, 30.0),
)
def test_settles_without_oscillating(bh: float, pitch: float, ideal: float) -> None:
    """Commands follow the rule with the ideal line fixed: the error never grows, the
    rule reaches straight within 6 decisions (4 turns, 2 pitch steps) and keeps it, and
    then no single step would help: heading within half a turn, best reachable pitch."""
    psi_ideal, th_ideal = 0.3, ideal * D2R
    psi_c = np.array([wrap_pi(np.array(psi_ideal + bh))])
    th_c = np.array([pitch * D2R])
    errs, acts = [], []
    for _ in range(10):
        o = _obs(list(wrap_pi(psi_c - psi_ideal)), list(th_c), [th_ideal])
        a = navigation_actions(o)
        errs.append(float(abs(wrap_pi(psi_c - psi_ideal))[0] + abs(th_c - th_ideal)[0]))
        acts.append(int(a[0]))
        psi_c, th_c = apply_actions(psi_c, th_c, a, np.array([True]))
    assert all(e2 <= e1 + 1e-12 for e1, e2 in itertools.pairwise(errs))
    assert acts[6:] == [STRAIGHT] * 4
    assert abs(wrap_pi(psi_c - psi_ideal))[0] <= 22.5 * D2R + 1e-12
    best = min(abs(p - th_ideal) for p in (-PITCH_STEP_RAD, 0.0, PITCH_STEP_RAD))
    assert abs(th_c[0] - th_ideal) == pytest.approx(best, abs=1e-12)


def _random_policy(nav: bool) -> LevelKPolicy:
    q = QFunction(MLP((15, 8, 1), np.random.default_rng(3)), Scaling.identity(15))
    return LevelKPolicy(q, 1, obs_params_for(10.0), nav_rule=nav)


def test_rule_decides_only_an_empty_horizon_and_decide_equals_act() -> None:
    rng = np.random.default_rng(11)
    state, plan = random_worlds(rng, 4, 40, 60000.0)
    on, off = _random_policy(True), _random_policy(False)
    obs = observe(state, plan, on.obs_params)
    mask = navigation_mask(obs)
    assert 10 < int(mask.sum()) < int(state.active.sum())  # both kinds of pilot exist
    a_on, a_off = on.act_from_obs(obs), off.act_from_obs(obs)
    nav = navigation_actions(obs)
    np.testing.assert_array_equal(a_on[mask], nav[mask])
    np.testing.assert_array_equal(a_on[~mask], a_off[~mask])
    assert np.any(a_on[mask] != a_off[mask])  # the rule changes something
    ctx = DecisionContext(
        state, plan, state.active, np.full(state.active.shape, STRAIGHT, np.int8), rng
    )
    got = on.decide(ctx)
    np.testing.assert_array_equal(got[state.active], a_on[state.active])


def test_shipped_policies_fly_the_rule_and_store_it(tmp_path: Path) -> None:
    for h in (5.0, 7.5, 10.0):
        for k in (1, 2):
            assert load_policy(k, h).nav_rule == "clearance"
    # a sidecar written before the rule existed loads without it
    d = policies_dir()
    assert isinstance(d, Path)
    src = d / policy_filename(1, 10.0)
    dst = tmp_path / src.name
    shutil.copy(src, dst)
    side = json.loads(src.with_suffix(".json").read_text())
    del side["meta"]["nav_rule"]
    dst.with_suffix(".json").write_text(json.dumps(side))
    assert load_policy_file(dst, 1, 10.0).nav_rule == "off"
    side["meta"]["nav_rule"] = True  # hasim 0.1 stored a flag: the destination rule
    dst.with_suffix(".json").write_text(json.dumps(side))
    assert load_policy_file(dst, 1, 10.0).nav_rule == "destination"


def test_closed_loop_returns_to_the_plan_and_keeps_separation() -> None:
    """L1 vs L0 at 10 nm, 80 encounters: the same LoS worlds with and without the rule
    (it acts only with nobody within the horizon), a smaller final altitude offset."""
    enc = encounter_batch(80, np.random.default_rng(2024))
    zero = Level0Policy(obs_params_for(10.0))
    with_rule = load_policy(1, 10.0)
    bare = LevelKPolicy(
        with_rule.q, 1, with_rule.obs_params, with_rule.encoding,
        goal_rule=with_rule.goal_rule, transform=with_rule.transform,
        goal_angle_rad=with_rule.goal_angle_rad, nav_rule=False,
    )  # fmt: skip
    a = run_pair(with_rule, zero, enc, np.random.default_rng(0), tail_s=180.0)
    b = run_pair(bare, zero, enc, np.random.default_rng(0), tail_s=180.0)
    np.testing.assert_array_equal(a.los, b.los)
    off_a, off_b = np.median(np.abs(a.alt_offset_m)), np.median(np.abs(b.alt_offset_m))
    assert off_b > 1500.0  # without the rule the avoidance pitch is held (docs/pilots.md)
    assert off_a < 0.5 * off_b
    assert float(a.deviation_m.mean()) <= float(b.deviation_m.mean()) + 1e-9
