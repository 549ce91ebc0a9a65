"""Level-k policies (DESIGN 6): shipped files, checks on load, batched decisions."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.pilots.actions import LEFT, N_ACTIONS, STRAIGHT
from hasim.pilots.base import DecisionContext, PilotPolicy
from hasim.pilots.encoding import OBSERVATION_SPEC_VERSION
from hasim.pilots.levelk import Level0Policy, LevelKPolicy, obs_params_for
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.observation import observe
from hasim.pilots.policy_store import (
    SHIPPED_HORIZONS_NM,
    SHIPPED_LEVELS,
    available_policies,
    level_policy,
    load_policy,
    load_policy_file,
    policies_dir,
    policy_filename,
)
from hasim.pilots.training.env import encounter_batch, run_pair
from hasim.units import nm_to_m

SIX = [(k, h) for k in SHIPPED_LEVELS for h in SHIPPED_HORIZONS_NM]


def _shipped(level: int, h: float) -> Path:
    d = policies_dir()
    assert isinstance(d, Path)
    return d / policy_filename(level, h)


def test_six_policies_ship_and_load() -> None:
    assert available_policies() == sorted(SIX)
    for level, h in SIX:
        pol = load_policy(level, h)
        assert isinstance(pol, PilotPolicy)
        assert pol.level == level and pol.name == f"level{level}"
        assert pol.horizon_m == pytest.approx(nm_to_m(h), rel=1e-15)
        assert pol.obs_params == obs_params_for(h)
        side = json.loads(_shipped(level, h).with_suffix(".json").read_text())
        meta = side["meta"]
        assert meta["spec_version"] == OBSERVATION_SPEC_VERSION
        assert meta["level"] == level and meta["horizon_nm"] == h
        assert meta["training_config"]["seed"] == meta["seed"]
        val = meta["validation"]["los_vs_prev"]
        assert 0.0 <= val["ci95"][0] <= val["rate"] <= val["ci95"][1] <= 1.0
        assert meta["train_time_s"] > 0


def test_level_policy_gives_every_level() -> None:
    zero = level_policy(0, 7.5)
    assert isinstance(zero, Level0Policy) and zero.level == 0
    one = level_policy(1, 7.5)
    assert isinstance(one, LevelKPolicy) and one.level == 1
    assert one.obs_params == zero.obs_params
    with pytest.raises(ValueError, match="no shipped policy"):
        level_policy(1, 6.0)
    with pytest.raises(ValueError):
        load_policy(3, 10.0)


def test_level1_beats_level0_on_a_small_evaluation() -> None:
    enc = encounter_batch(50, np.random.default_rng(12345))
    zero = Level0Policy(obs_params_for(10.0))
    base = run_pair(zero, zero, enc, np.random.default_rng(0)).los
    l1 = run_pair(load_policy(1, 10.0), zero, enc, np.random.default_rng(0)).los
    assert base.mean() > 0.9  # the generator builds conflicts
    assert l1.mean() < base.mean()


def _copy(tmp_path: Path, level: int = 1, h: float = 10.0) -> Path:
    src = _shipped(level, h)
    dst = tmp_path / src.name
    shutil.copy(src, dst)
    shutil.copy(src.with_suffix(".json"), dst.with_suffix(".json"))
    return dst


def _edit_meta(path: Path, **changes: object) -> None:
    side = path.with_suffix(".json")
    doc = json.loads(side.read_text())
    doc["meta"].update(changes)
    side.write_text(json.dumps(doc))


def test_spec_version_mismatch_is_refused(tmp_path: Path) -> None:
    p = _copy(tmp_path)
    assert load_policy_file(p, 1, 10.0).level == 1
    _edit_meta(p, spec_version="obs-v0")
    with pytest.raises(ValueError, match="spec version") as err:
        load_policy_file(p)
    assert "\n" not in str(err.value) and p.name in str(err.value)


def test_observation_parameter_mismatch_is_refused(tmp_path: Path) -> None:
    p = _copy(tmp_path)
    doc = json.loads(p.with_suffix(".json").read_text())
    obs = dict(doc["meta"]["obs_params"], window_s=30.0)
    _edit_meta(p, obs_params=obs)
    with pytest.raises(ValueError, match="window_s"):
        load_policy_file(p)


def test_wrong_level_or_horizon_is_refused(tmp_path: Path) -> None:
    p = _copy(tmp_path)
    with pytest.raises(ValueError, match="level 1, expected level 2"):
        load_policy_file(p, level=2)
    with pytest.raises(ValueError, match="10 nm horizon"):
        load_policy_file(p, horizon_nm=5.0)


def test_corrupt_files_are_refused(tmp_path: Path) -> None:
    p = _copy(tmp_path)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=p.name):
        load_policy_file(p)
    (tmp_path / "b").mkdir()
    q = _copy(tmp_path / "b")
    q.with_suffix(".json").write_text("{not json")
    with pytest.raises(ValueError, match="corrupt JSON"):
        load_policy_file(q)
    with pytest.raises(FileNotFoundError):
        load_policy_file(tmp_path / "missing.npz")


def _world(state: AircraftState, plan: FlightPlan, w: int) -> tuple[AircraftState, FlightPlan]:
    sub = state.world(w)
    p = FlightPlan(plan.start[w : w + 1], plan.waypoints[w : w + 1], plan.n_waypoints[w : w + 1])
    return sub, p


def _mid_encounter(n: int, seed: int) -> tuple[AircraftState, FlightPlan]:
    """States near CPA (intruders detected) of n encounters with one or two intruders."""
    enc = encounter_batch(n, np.random.default_rng(seed), p_multi=0.5)
    t = (enc.t_cpa_s - 15.0)[:, None, None]
    st = enc.state.replace(pos=enc.state.pos + enc.state.vel * t)
    return st, enc.plan


def test_act_from_obs_batched_equals_per_world() -> None:
    pol = load_policy(2, 10.0)
    state, plan = _mid_encounter(30, 7)
    prev = np.random.default_rng(1).integers(0, N_ACTIONS, state.active.shape).astype(np.int8)
    obs = observe(state, plan, pol.obs_params, prev)
    assert obs.status.sum() > 10
    batched = pol.act_from_obs(obs)
    assert batched.shape == state.active.shape and batched.dtype == np.int8
    for w in range(state.n_worlds):
        sw, pw = _world(state, plan, w)
        one = pol.act_from_obs(observe(sw, pw, pol.obs_params, prev[w : w + 1]))
        np.testing.assert_array_equal(one[0], batched[w])
    ctx = DecisionContext(state, plan, state.active, prev, np.random.default_rng(0))
    np.testing.assert_array_equal(pol.decide(ctx)[state.active], batched[state.active])
    qv = pol.q_values(obs)
    assert qv.shape == (*state.active.shape, N_ACTIONS)


def test_greedy_ties_go_to_the_lowest_action_and_boltzmann_samples() -> None:
    state, plan = _mid_encounter(20, 3)
    obs = observe(state, plan, obs_params_for(10.0))
    flat = QFunction(MLP((15, 4, 1), np.random.default_rng(0)), Scaling.identity(15))
    flat.mlp.params[:] = 0.0  # Q = 0 for every action
    greedy = LevelKPolicy(flat, 1, obs_params_for(10.0), goal_rule=False)
    act = greedy.act_from_obs(obs)
    assert (act[obs.observer] == LEFT).all() and (act[~obs.observer] == STRAIGHT).all()
    assert (~obs.observer).any()  # the batch has inactive rows (padding)
    ruled = LevelKPolicy(flat, 1, obs_params_for(10.0))
    a = ruled.act_from_obs(obs)
    assert set(np.unique(a[obs.status == 1])) == {LEFT}
    hot = LevelKPolicy(flat, 1, obs_params_for(10.0), temperature=1.0, goal_rule=False)
    with pytest.raises(ValueError, match="rng"):
        hot.act_from_obs(obs)
    draws = np.concatenate(
        [hot.act_from_obs(obs, np.random.default_rng(s)).ravel() for s in range(20)]
    )
    counts = np.bincount(draws, minlength=N_ACTIONS)
    assert counts.min() > 0.12 * draws.size  # uniform over 5 actions for equal Q


def test_level0_policy_always_straight() -> None:
    state, plan = _mid_encounter(10, 5)
    zero = Level0Policy(obs_params_for(5.0))
    obs = observe(state, plan, zero.obs_params)
    assert (zero.act_from_obs(obs) == STRAIGHT).all()
    ctx = DecisionContext(state, plan, state.active, obs.prev_action, np.random.default_rng(0))
    assert (zero.decide(ctx) == STRAIGHT).all()


def test_sidecar_without_goal_angle_uses_the_sign_deadband(tmp_path: Path) -> None:
    p = _copy(tmp_path)
    side = p.with_suffix(".json")
    doc = json.loads(side.read_text())
    del doc["meta"]["goal_angle_rad"]  # files of the first shipped set lack it
    side.write_text(json.dumps(doc))
    pol = load_policy_file(p, 1, 10.0)
    assert pol.goal_angle_rad == obs_params_for(10.0).beta_deadband_rad
    assert load_policy(1, 10.0).goal_angle_rad == pytest.approx(np.radians(3.0))
