"""Level-k training (DESIGN 6): determinism, checkpoint selection, transition alignment."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from conftest import make_plan, make_state
from hasim.cli.train import register
from hasim.io import UserError
from hasim.pilots.actions import ACTION_CODES, DOWN, LEFT, N_ACTIONS, RIGHT, STRAIGHT, UP
from hasim.pilots.base import DecisionContext
from hasim.pilots.encoding import STATE_DIM, encode_state
from hasim.pilots.levelk import (
    Level0Policy,
    LevelKPolicy,
    in_goal_region,
    obs_params_for,
    value_transform,
    value_untransform,
)
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.policy_store import load_policy_file, policies_dir, policy_filename
from hasim.pilots.training.env import (
    Encounters,
    ExploringRecorder,
    encounter_batch,
    epsilon_select,
)
from hasim.pilots.training.fqi import build_index, fitted_q_iteration
from hasim.pilots.training.nfq import TransitionStore
from hasim.pilots.training.reward import reward_components
from hasim.pilots.training.rprop import RpropConfig
from hasim.pilots.training.trainer import Checkpoint, TrainingConfig, best_checkpoint, train_level
from hasim.scenarios.encounters import EncounterParams
from hasim.stats import wilson_interval
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import NM

TINY = TrainingConfig(
    rounds=2,
    episodes_per_round=24,
    p_multi=0.5,
    iterations_per_round=2,
    epochs=20,
    validation_n=16,
    hidden=(8, 8),
    track_self=False,
    eval_tail_s=10.0,
    encounters=EncounterParams(
        t_cpa_min_s=10.0, t_cpa_max_s=20.0, t_cpa_cap_s=60.0, min_range_m=6.0 * NM
    ),
)
"""A training run of a few seconds: two rounds of 24 short encounters (CPA within 60 s)."""


def test_tiny_training_is_bitwise_deterministic() -> None:
    a = train_level(TINY)
    b = train_level(TINY)
    c = train_level(TrainingConfig(**{**TINY.__dict__, "seed": 1}))
    assert a.policy.q.mlp.params.tobytes() == b.policy.q.mlp.params.tobytes()
    assert a.policy.q.scaling.q_scale == b.policy.q.scaling.q_scale
    assert [s.mean_return for s in a.history] == [s.mean_return for s in b.history]
    assert a.policy.q.mlp.params.tobytes() != c.policy.q.mlp.params.tobytes()
    assert len(a.history) == TINY.rounds
    assert a.history[-1].n_transitions > a.history[0].n_transitions > 0  # growing batch


def test_selection_keeps_the_best_checkpoint_with_a_fake_evaluator() -> None:
    scripted = [0.5, 0.2, 0.3, 0.2]  # rounds 1 and 3 tie vs level 0; round 1 wins on vs-self
    own = [0.4, 0.1, 0.3, 0.3]
    seen: list[bytes] = []

    def fake(policy: LevelKPolicy, rnd: int) -> Checkpoint:
        seen.append(policy.q.mlp.params.tobytes())
        return Checkpoint(rnd, scripted[rnd], own[rnd])

    cfg = TrainingConfig(**{**TINY.__dict__, "rounds": 4})
    res = train_level(cfg, evaluator=fake)
    assert res.best_round == 1
    assert res.policy.q.mlp.params.tobytes() == seen[1]
    assert len(set(seen)) == 4  # every round changed the network, so the choice matters
    assert [s.checkpoint.los_vs_prev for s in res.history] == scripted


def test_best_checkpoint_order() -> None:
    nan = math.nan
    cks = [Checkpoint(0, 0.3, 0.1), Checkpoint(1, 0.2, nan), Checkpoint(2, 0.2, 0.5)]
    assert best_checkpoint(cks) == 2  # tie on vs-prev: a measured vs-self beats NaN
    assert best_checkpoint([Checkpoint(0, 0.2, 0.5), Checkpoint(1, 0.2, 0.5)]) == 0
    with pytest.raises(ValueError):
        best_checkpoint([])


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [("stable_window", 1, "stable_window"), ("max_patterns", 0, "max_patterns")],
)
def test_config_rejects_a_bad_convergence_window_or_subset(
    field: str, value: int, match: str
) -> None:
    """Checked when the config is built, not after the whole budget is trained."""
    with pytest.raises(ValueError, match=match):
        TrainingConfig(**{**TINY.__dict__, field: value})


class _Scripted:
    """A select function playing a fixed action sequence, one entry per decision call."""

    def __init__(self, seq: list[int]) -> None:
        self.seq, self.k = seq, 0

    def __call__(self, q: FloatArray, detected: BoolArray, rng: np.random.Generator) -> IntArray:
        a = self.seq[min(self.k, len(self.seq) - 1)]
        self.k += 1
        return np.full(q.shape[0], a, np.int64)


class _Spy:
    """Wraps the recorder; keeps the observation and state of every decision it sees."""

    name = "spy"

    def __init__(self, inner: ExploringRecorder) -> None:
        self.inner = inner
        self.seen: list[tuple[float, object, object]] = []

    def reset(self, state: object) -> None:
        self.inner.reset(state)  # type: ignore[arg-type]

    def decide(self, ctx: DecisionContext) -> np.ndarray:  # type: ignore[type-arg]
        self.seen.append((ctx.state.t, ctx.observation(self.inner.obs_params), ctx.state))
        return self.inner.decide(ctx)


def _two_aircraft(dest_m: float) -> Encounters:
    """Own aircraft north at 200 m/s towards a destination dest_m ahead; intruder head-on."""
    state = make_state(
        [[0.0, 0.0, 3000.0], [100.0, 30000.0, 3100.0]], [200.0, 200.0], [0.0, math.pi]
    )
    plan = make_plan(state, [[[0.0, dest_m, 3000.0]], [[100.0, -60000.0, 3100.0]]])
    return Encounters(state, plan, np.array([60.0]))


@pytest.mark.parametrize("dest_m", [80000.0, 5000.0])
def test_transitions_align_with_the_decisions(dest_m: float) -> None:
    enc = _two_aircraft(dest_m)
    params = obs_params_for(10.0)
    q = QFunction(MLP((15, 4, 1), np.random.default_rng(0)), Scaling.identity(15))
    seq = [STRAIGHT] * 7 + [UP, STRAIGHT, LEFT, DOWN, RIGHT, STRAIGHT] * 3
    rec = ExploringRecorder(
        q, params, "sign", _Scripted(seq), np.array([enc.t_cpa_s[0] + 20.0]), goal_rule=False
    )
    spy = _Spy(rec)
    # the spy stands in for the recorder as the trainee's policy (slot 0)
    from hasim.pilots.base import PilotSet
    from hasim.sim.engine import simulate
    from hasim.sim.params import SimParams

    sim = SimParams(duration_s=120.0, saa_equipped="none")
    assign = np.array([[0, 1]])
    res = simulate(enc.state, enc.plan, sim, PilotSet((spy, Level0Policy()), assign), rng0())
    tr = rec.finish(res.final_state, enc.plan)
    times = [t for t, _, _ in spy.seen]
    rec_times = [t for t in times if t <= enc.t_cpa_s[0] + 20.0 + 1e-9]
    if dest_m > 10000.0:  # still flying after the recording window: truncated, the
        assert len(tr) == len(rec_times)  # last transition ends at the next decision
        assert not tr.terminal.any()
    else:  # reaches its destination at t = 25 s: the last transition is terminal
        assert tr.terminal[-1] and not tr.terminal[:-1].any()
        assert len(tr) == 5  # decisions at 0, 5, 10, 15, 20 s; inactive from 25 s on
    np.testing.assert_array_equal(tr.action, seq[: len(tr)])
    np.testing.assert_array_equal(tr.t, times[: len(tr)])
    for i in range(len(tr)):
        _, obs_i, _ = spy.seen[i]
        np.testing.assert_array_equal(tr.obs[i], encode_state(obs_i, "sign")[0, 0])  # type: ignore[arg-type]
        if i + 1 < len(tr) or not tr.terminal[i]:
            _, obs_j, st_j = spy.seen[i + 1]
            np.testing.assert_array_equal(tr.next_obs[i], encode_state(obs_j, "sign")[0, 0])  # type: ignore[arg-type]
            comps = reward_components(obs_i, obs_j, st_j)[0, 0]  # type: ignore[arg-type]
            np.testing.assert_array_equal(tr.components[i], comps)
        # the previous-action inputs of s' are the action a of the transition
        np.testing.assert_array_equal(tr.next_obs[i][7:11], ACTION_CODES[tr.action[i]])
    if dest_m <= 10000.0:
        np.testing.assert_array_equal(tr.components[-1], 0.0)  # inactive at s'
    assert any(tr.obs[:, 2] == 1) or dest_m <= 10000.0  # the head-on intruder is detected


def rng0() -> np.random.Generator:
    return np.random.default_rng(0)


def test_encounter_batch_pads_single_encounters() -> None:
    a = encounter_batch(40, np.random.default_rng(3), p_multi=0.5)
    b = encounter_batch(40, np.random.default_rng(3), p_multi=0.5)
    assert a.state.n_aircraft == 3 and a.n == 40
    np.testing.assert_array_equal(a.state.pos, b.state.pos)
    n_single = int((~a.state.active[:, 2]).sum())
    assert 0 < n_single < 40
    assert a.state.active[:, :2].all()
    a.state.validate()


def test_distinct_patterns_give_the_full_batch_gradient() -> None:
    rng = np.random.default_rng(4)
    states = rng.integers(-1, 2, (6, STATE_DIM)).astype(float)
    pick = rng.integers(0, 6, 200)
    acts = rng.integers(0, N_ACTIONS, 200)
    terms = rng.random((200, 4))
    store = TransitionStore(STATE_DIM, 4)
    store.add(states[pick], acts, states[(pick + 1) % 6], terms, np.zeros(200, bool))
    w = np.array([1000.0, 100.0, 10.0, 1.0])
    idx = build_index(store, w)
    assert idx.x.shape[0] < 200 and idx.count.sum() == 200
    mlp = MLP((15, 5, 1), rng)
    x_full = np.concatenate([store.obs, ACTION_CODES[store.action]], axis=1)
    t_full = rng.random(200)
    mean_t = np.bincount(idx.inv, weights=t_full) / idx.count
    _, g_full = mlp.loss_and_grad(x_full, t_full)
    _, g_dist = mlp.loss_and_grad(idx.x, mean_t, sample_weight=idx.count)
    np.testing.assert_allclose(g_dist, g_full, rtol=1e-10, atol=1e-13)


def test_goal_region_is_absorbing_with_value_zero() -> None:
    goal = np.zeros(STATE_DIM)
    goal[7:11] = ACTION_CODES[STRAIGHT]
    off = goal.copy()
    off[1] = 1.0  # above the ideal trajectory
    far = off.copy()
    far[0] = 1.0  # and right of it
    store = TransitionStore(STATE_DIM, 4)
    # goal --straight--> goal; off --down--> goal (P = 1); far --left--> off (P = 1)
    store.add(
        np.stack([goal, off, far]),
        np.array([STRAIGHT, DOWN, LEFT]),
        np.stack([goal, goal, off]),
        np.array([[0, 0, 0, 0.0], [0, 0, 0, 1.0], [0, 0, 0, 1.0]]),
        np.zeros(3, bool),
    )
    g_s, g_next = np.array([True, False, False]), np.array([True, True, False])
    idx = build_index(store, np.array([1000.0, 100.0, 10.0, 1.0]), g_s, g_next)
    assert idx.x.shape[0] == 2  # the transition from the goal region is left out
    assert idx.terminal.tolist() == [True, False]  # into the goal: no bootstrap
    q = QFunction(MLP((15, 6, 1), np.random.default_rng(0)), Scaling.identity(15))
    for _ in range(40):
        fitted_q_iteration(q, idx, 0.9, 300, None, RpropConfig(delta0=0.01))
    # Q(off, down) = -1; Q(far, left) = -1 + 0.9 max_a Q(off, a), the max over a network
    # that only knows Q(off, down) (its other actions extrapolate): about -1.9
    v_off, v_far = q.value(idx.x[idx.inv])  # kept transitions: (off, down), (far, left)
    np.testing.assert_allclose(v_off, -1.0, atol=0.05)
    assert -2.0 < float(v_far) < -1.0


def test_goal_rule_flies_straight() -> None:
    enc = encounter_batch(5, np.random.default_rng(2))
    from hasim.pilots.observation import observe

    obs = observe(enc.state, enc.plan, obs_params_for(10.0))
    assert in_goal_region(obs)[:, 0].all()  # start: on track, nothing detected yet
    q = QFunction(MLP((15, 3, 1), np.random.default_rng(0)), Scaling.identity(15))
    q.mlp.params[:] = 0.0
    q.mlp.weights[-1][:] = 0.0
    # make "up" the best action everywhere: output = input 11 (the "up" bit of the code)
    q.mlp.weights[0][11, 0] = 1.0
    q.mlp.weights[1][0, 0] = 1.0
    ruled = LevelKPolicy(q, 1, obs_params_for(10.0))
    free = LevelKPolicy(q, 1, obs_params_for(10.0), goal_rule=False)
    assert (ruled.act_from_obs(obs) == STRAIGHT).all()
    assert (free.act_from_obs(obs) == UP).all()


def test_epsilon_select_extremes() -> None:
    q = np.tile(np.array([0.0, 1.0, 5.0, 2.0, -1.0]), (2000, 1))
    det = np.arange(2000) % 2 == 0
    rng = np.random.default_rng(0)
    assert (epsilon_select(0.0)(q, det, rng) == RIGHT).all()
    a = epsilon_select(1.0, 0.0)(q, det, rng)
    assert (a[~det] == RIGHT).all()
    counts = np.bincount(a[det], minlength=5)
    assert counts.min() > 150  # ~200 each of 1000 uniform draws


def test_value_transform_inverts_and_keeps_order() -> None:
    qv = np.array([-2000.0, -300.0, -10.0, -1.0, -1e-3, 0.0, 5.0])
    z = value_transform(qv)
    np.testing.assert_allclose(value_untransform(z), qv, rtol=1e-9, atol=1e-9)
    assert np.all(np.diff(z) > 0)
    assert value_transform(np.array([0.0]))[0] == 0.0


def test_wilson_interval_matches_scipy() -> None:
    stats = pytest.importorskip("scipy.stats")
    for k, n in [(0, 50), (7, 50), (81, 263), (2000, 2000)]:
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        np.testing.assert_allclose(wilson_interval(k, n), (ci.low, ci.high), atol=1e-9)


def test_evaluate_table_dynamic_row_equals_a_direct_run() -> None:
    from hasim.pilots.registry import get_pilot
    from hasim.pilots.training.env import encounter_batch
    from hasim.pilots.training.evaluate import EVAL_SEED, evaluate_table, los_rate

    rows = evaluate_table(horizons_nm=(10.0,), n=40, pairings=((1, 1), (1, 1, True)))
    assert [r.pairing for r in rows] == ["L1 vs L1", "D1 vs L1"]
    for r in rows:
        assert r.n == 40 and 0 <= r.los <= r.n
        assert r.ci95[0] <= r.rate <= r.ci95[1]
        assert r.to_json()["pairing"] == r.pairing
    # reference: a fresh dynamic pilot from the registry against the level-1 policy
    enc = encounter_batch(40, np.random.default_rng(EVAL_SEED))
    own = get_pilot("dynamic", 10.0, base_level=1)
    k, m, dev, dz = los_rate(own, get_pilot("level1", 10.0), enc)
    assert (rows[1].los, rows[1].n, rows[1].deviation_nm, rows[1].alt_offset_ft) == (k, m, dev, dz)


def _cli() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """Test app."""

    register(app)
    return app


@pytest.mark.parametrize(
    "args",
    [
        ["train"],
        ["train", "--level", "1"],
        ["train", "--all", "--level", "1", "--horizon-nm", "10"],
        ["train", "--level", "4", "--horizon-nm", "10", "--out", "x"],
        ["train", "--level", "0", "--horizon-nm", "10", "--out", "x"],
        ["train", "--level", "3", "--horizon-nm", "10"],  # not shipped: needs --out
        ["train", "--level", "1", "--horizon-nm", "-5", "--out", "x"],
        ["train", "--level", "1", "--horizon-nm", "10", "--episodes", "5"],  # needs --out
        ["train", "--level", "1", "--horizon-nm", "6"],  # not shipped: needs --out
    ],
)
def test_cli_bad_input_is_a_user_error(args: list[str]) -> None:
    res = CliRunner().invoke(_cli(), args)
    assert isinstance(res.exception, UserError), res.output


def test_cli_trains_level_3_against_the_level_2_policy(tmp_path: Path) -> None:
    """Level 3 (not shipped) trains against the level-2 policy of --out, else the shipped one."""
    out = tmp_path / "pol"
    args = ["train", "--level", "3", "--horizon-nm", "10", "--episodes", "6", "--rounds", "1"]
    res = CliRunner().invoke(_cli(), [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    pol = load_policy_file(out / "level3_h10nm.npz", 3, 10.0)
    shipped_l2 = load_policy_file(policies_dir() / "level2_h10nm.npz", 2, 10.0)
    assert pol.level == 3 and pol.meta["opponent"]["level"] == 2
    sha = hashlib.sha256(shipped_l2.q.mlp.params.tobytes()).hexdigest()
    assert pol.meta["opponent"]["sha256"] == sha
    with pytest.raises(ValueError, match="level 3"):
        load_policy_file(out / "level3_h10nm.npz", 2, 10.0)


def test_cli_trains_one_policy_and_evaluates_needs_files(tmp_path: Path) -> None:
    out = tmp_path / "pol"
    args = ["train", "--level", "1", "--horizon-nm", "10", "--episodes", "6", "--rounds", "1"]
    res = CliRunner().invoke(_cli(), [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    pol = load_policy_file(out / "level1_h10nm.npz", 1, 10.0)
    meta = pol.meta
    assert meta["training_config"]["episodes_per_round"] == 6
    assert meta["validation"]["los_vs_prev"]["n"] == 500
    assert meta["code_version"]["hasim"]
    res = CliRunner().invoke(_cli(), ["train", "--evaluate", "--out", str(tmp_path)])
    assert isinstance(res.exception, UserError)  # no policy files there


def test_cli_curves_of_the_shipped_policies(tmp_path: Path) -> None:
    from matplotlib.image import imread

    from hasim.pilots.training.jobs import validation_history

    png = tmp_path / "curves.png"
    res = CliRunner().invoke(_cli(), ["train", "--curves", str(png)])
    assert res.exit_code == 0, res.output
    img = imread(png)
    assert img.shape[:2] == (400, 1000) and np.ptp(img[..., :3]) > 0.5
    hist = validation_history()
    assert set(hist) == {(k, h) for k in (1, 2) for h in (5.0, 7.5, 10.0)}
    for (level, h), c in hist.items():
        path = Path(str(policies_dir())) / policy_filename(level, h)
        meta = load_policy_file(path, level, h).meta
        assert c["stable"] == meta["convergence"]["stable_from_round"]
        assert len(c["rate"]) == meta["convergence"]["rounds_run"] > c["best"]
    broken = tmp_path / "broken"
    broken.mkdir()
    src = Path(str(policies_dir())) / policy_filename(1, 10.0)
    (broken / src.name).write_bytes(src.read_bytes())
    (broken / src.with_suffix(".json").name).write_text("{not json", encoding="utf-8")
    res = CliRunner().invoke(_cli(), ["train", "--curves", str(png), "--out", str(broken)])
    assert isinstance(res.exception, UserError) and "corrupt JSON sidecar" in str(res.exception)
    bad = CliRunner().invoke(_cli(), ["train", "--curves", str(tmp_path / "x.txt")])
    assert isinstance(bad.exception, UserError)
    none = CliRunner().invoke(_cli(), ["train", "--curves", str(png), "--out", str(tmp_path)])
    assert isinstance(none.exception, UserError)  # no sidecars there
