"""The compiled SAA scan agrees with the numpy reference path (issue 13; hasim.saa.compiled).

The reference is :func:`hasim.saa.detection.sense_and_avoid` on the list of every
ordered pair (equipped own, active intruder), which the engine's pruned pair list
must equal in effect (tests/test_pruning.py). Both paths are driven on seeded crowded
boxes with random latches, on degenerate geometries (coincident aircraft, zero
relative velocity, exact ties, a latch on an inactive intruder or on itself), on
hypothesis traffic, and through the engine for 600 steps of the benchmark set-up
(every aircraft MVP-equipped) and of the paper's (UAS with SAA1 or SAA2).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_plan, make_state
from hasim.dynamics.state import MANNED, UAS, AircraftState, FlightPlan
from hasim.io import UserError
from hasim.kernels import import_kernels, kernels_available
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.saa import compiled
from hasim.saa.base import SaaParams
from hasim.saa.detection import sense_and_avoid, sense_and_avoid_compiled
from hasim.saa.registry import resolver_from_params
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.units import FT, KT, NM

pytest.importorskip("numba")

Arr = np.ndarray


def _all_pairs(eq: Arr, active: Arr) -> tuple[Arr, Arr, Arr]:
    n = eq.shape[1]
    ww, ii = np.nonzero(eq)
    pw, pi = np.repeat(ww, n), np.repeat(ii, n)
    pj = np.tile(np.arange(n), ww.size)
    keep = (pi != pj) & active[pw, pj]
    return pw[keep], pi[keep], pj[keep]


def _both(
    pos: Arr, vel: Arr, speed: Arr, eq: Arr, active: Arr, plan: Arr, lat: Arr, saa: SaaParams
) -> tuple[tuple[Arr, Arr, Arr], tuple[Arr, Arr, Arr]]:
    res = resolver_from_params(saa)
    pw, pi, pj = _all_pairs(eq, active)
    ref = sense_and_avoid(pos, vel, speed, eq, plan, pw, pi, pj, lat, res, saa)
    out = sense_and_avoid_compiled(pos, vel, speed, eq, active, plan, lat, res, saa)
    return ref, out


def _assert_same(ref: tuple[Arr, Arr, Arr], out: tuple[Arr, Arr, Arr]) -> None:
    np.testing.assert_array_equal(out[1], ref[1])  # latches
    np.testing.assert_array_equal(out[2], ref[2])  # conflict counts
    np.testing.assert_allclose(out[0], ref[0], rtol=1e-9, atol=1e-9)  # commands


def _random_box(rng: np.random.Generator, w: int, n: int, half_km: float) -> dict[str, Arr]:
    h = half_km * 1e3
    pos = np.stack(
        [rng.uniform(-h, h, (w, n)), rng.uniform(-h, h, (w, n)), rng.uniform(3e3, 9e3, (w, n))],
        -1,
    )
    hd, sp = rng.uniform(0, 2 * np.pi, (w, n)), rng.uniform(80.0, 280.0, (w, n))
    vel = np.stack([sp * np.sin(hd), sp * np.cos(hd), rng.normal(0.0, 3.0, (w, n))], -1)
    active = rng.random((w, n)) > 0.1
    eq = active & (rng.random((w, n)) > 0.3)
    lat = np.where(eq & (rng.random((w, n)) > 0.6), rng.integers(0, n, (w, n)), -1)
    plan = vel + rng.normal(0.0, 20.0, vel.shape)
    return {"pos": pos, "vel": vel, "speed": sp, "eq": eq, "active": active, "plan": plan,
            "lat": lat}  # fmt: skip


@pytest.mark.parametrize("resolver", ["mvp", "fasano", "mujumdar"])
@pytest.mark.parametrize("seed", range(6))
def test_crowded_boxes_agree_with_the_reference(resolver: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    b = _random_box(rng, 3, 80, 60.0)
    saa = SaaParams(resolver=resolver, lookahead_s=float(rng.choice([20.0, 120.0, 300.0])))
    ref, out = _both(b["pos"], b["vel"], b["speed"], b["eq"], b["active"], b["plan"], b["lat"], saa)
    assert ref[2].sum() > 0 and (ref[1] >= 0).sum() > 0  # the boxes do hold conflicts
    _assert_same(ref, out)


def _one_world(pos: list[list[float]], vel: list[list[float]]) -> dict[str, Arr]:
    p, v = np.asarray(pos, float)[None], np.asarray(vel, float)[None]
    n = p.shape[1]
    return {"pos": p, "vel": v, "speed": np.linalg.norm(v, axis=-1) + 100.0,
            "eq": np.ones((1, n), bool), "active": np.ones((1, n), bool), "plan": v.copy(),
            "lat": np.full((1, n), -1, np.int64)}  # fmt: skip


def test_degenerate_geometries() -> None:
    saa = SaaParams(resolver="mvp", lookahead_s=120.0)
    r = saa.r_h_m
    cases = [
        _one_world([[0, 0, 5000], [0, 0, 5000]], [[200, 0, 0], [200, 0, 0]]),  # coincident
        _one_world([[0, 0, 5000], [r / 2, 0, 5000]], [[0, 0, 0], [0, 0, 0]]),  # still, inside
        _one_world([[0, 0, 5000], [3 * r, 0, 5000]], [[100, 0, 0], [100, 0, 0]]),  # parallel
        # two intruders with the same entry time (mirror images): the lower index wins
        _one_world(
            [[0, 0, 5000], [20e3, 5e3, 5000], [20e3, -5e3, 5000]],
            [[200, 0, 0], [-200, 0, 0], [-200, 0, 0]],
        ),
        # entry exactly at the look-ahead (head-on, closing 400 m/s)
        _one_world([[0, 0, 5000], [r + 400.0 * 120.0, 0, 5000]], [[200, 0, 0], [-200, 0, 0]]),
    ]
    for b in cases:
        ref, out = _both(b["pos"], b["vel"], b["speed"], b["eq"], b["active"], b["plan"],
                         b["lat"], saa)  # fmt: skip
        _assert_same(ref, out)
    tie = cases[3]
    _, out = _both(tie["pos"], tie["vel"], tie["speed"], tie["eq"], tie["active"], tie["plan"],
                   tie["lat"], saa)  # fmt: skip
    assert out[1][0, 0] == 1  # the tie goes to the lowest intruder index, as in the reference


def test_latches_on_an_inactive_intruder_or_on_itself_are_released() -> None:
    saa = SaaParams(resolver="mvp", lookahead_s=120.0)
    b = _one_world(
        [[0, 0, 5000], [20e3, 0, 5000], [0, 30e3, 5000]],
        [[200, 0, 0], [-200, 0, 0], [0, -200, 0]],
    )
    b["active"][0, 1] = False
    b["eq"][0, 1] = False
    b["lat"][0] = [1, -1, 2]  # 0 latched on an inactive aircraft, 2 on itself
    ref, out = _both(b["pos"], b["vel"], b["speed"], b["eq"], b["active"], b["plan"], b["lat"], saa)
    _assert_same(ref, out)
    assert out[1][0, 0] != 1 and out[1][0, 2] != 2


coord = st.integers(-40, 40).map(lambda k: 1000.0 * k)
speed = st.integers(-300, 300).map(float)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(coord, coord, coord, speed, speed, speed), min_size=2, max_size=9),
    st.data(),
)
def test_hypothesis_traffic_agrees(rows: list[tuple[float, ...]], data: st.DataObject) -> None:
    a = np.asarray(rows, float)
    n = a.shape[0]
    b = _one_world(a[:, :3].tolist(), a[:, 3:].tolist())
    b["eq"][0] = data.draw(st.lists(st.booleans(), min_size=n, max_size=n))
    b["lat"][0] = data.draw(st.lists(st.integers(-1, n - 1), min_size=n, max_size=n))
    b["lat"] = np.where(b["eq"], b["lat"], -1)
    b["plan"] = b["vel"] + data.draw(st.sampled_from([0.0, 30.0, -50.0]))
    la = data.draw(st.sampled_from([1.0, 20.0, 120.0, 300.0]))
    saa = SaaParams(resolver="mvp", lookahead_s=la)
    ref, out = _both(b["pos"], b["vel"], b["speed"], b["eq"], b["active"], b["plan"], b["lat"], saa)
    _assert_same(ref, out)


def _crowd(n: int, seed: int, uas_every: int = 0) -> tuple[AircraftState, FlightPlan]:
    """N aircraft in a 600 x 300 km box, FL100-FL450, 150-550 kt, level, straight ahead."""
    rng = np.random.default_rng(seed)
    pos = np.stack(
        [rng.uniform(-300e3, 300e3, n), rng.uniform(-150e3, 150e3, n),
         rng.uniform(10000, 45000, n) * FT], -1,
    )  # fmt: skip
    spd = rng.uniform(150, 550, n) * KT
    psi = rng.uniform(0, 2 * math.pi, n)
    kind = np.full(n, MANNED, np.int8)
    if uas_every:
        kind[::uas_every] = UAS
    state = make_state(pos, spd, psi, kind=kind)
    far = state.pos[0] + state.vel[0] / spd[:, None] * 1e7
    return state, make_plan(state, [[list(p)] for p in far])


@pytest.mark.parametrize(
    ("resolver", "equipped", "uas_every"),
    [("mvp", "all", 0), ("fasano", "uas", 4), ("mujumdar", "uas", 4)],
)
def test_engine_runs_agree_for_600_steps(resolver: str, equipped: str, uas_every: int) -> None:
    state, plan = _crowd(191, 7, uas_every)
    saa = SaaParams(resolver=resolver, lookahead_s=300.0, r_h_m=5 * NM, r_v_m=1000 * FT)
    params = SimParams(duration_s=600.0, saa=saa, saa_equipped=equipped)  # type: ignore[arg-type]
    pilots = PilotSet((Level0(),), np.zeros((1, 191), np.int64))
    ref = simulate(state, plan, params, pilots, np.random.default_rng(0))
    fast = dataclasses.replace(params, kernels="compiled")
    out = simulate(state, plan, fast, pilots, np.random.default_rng(0))
    np.testing.assert_allclose(out.final_state.pos, ref.final_state.pos, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(out.metrics.los_events, ref.metrics.los_events)
    np.testing.assert_array_equal(out.metrics.nmac_events, ref.metrics.nmac_events)
    off = dataclasses.replace(params, saa_equipped="none", duration_s=600.0)
    free = simulate(state, plan, off, pilots, np.random.default_rng(0))
    moved = np.abs(ref.final_state.pos - free.final_state.pos).max(axis=-1)
    assert np.sum(moved > 1.0) >= 3  # the SAA did resolve conflicts in these runs


def test_missing_numba_is_a_one_line_user_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delitem(sys.modules, "hasim.saa.scan_kernel", raising=False)
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba -> ImportError
    assert not kernels_available()
    b = _one_world([[0, 0, 5000], [20e3, 0, 5000]], [[200, 0, 0], [-200, 0, 0]])
    with pytest.raises(UserError, match=r'kernels = "compiled" needs numba') as err:
        compiled.scan_chosen_rows(
            b["pos"], b["vel"], b["plan"], b["speed"], b["eq"], b["active"], b["lat"], 1.0,
            9260.0, 9300.0, 60.0,
        )  # fmt: skip
    assert "\n" not in str(err.value)


def test_kernels_field_is_validated_and_absent_by_default() -> None:
    from hasim.runner.runs import config_dict
    from hasim.scenarios import example_path
    from hasim.scenarios.loader import ScenarioError, apply_overrides, load_scenario

    cfg = load_scenario(example_path("head_on"))
    assert "kernels" not in config_dict(cfg)["sim"]  # run ids do not change
    fast = apply_overrides(cfg, {"sim.kernels": "compiled"})
    assert fast.sim.kernels == "compiled"
    with pytest.raises(ScenarioError, match="kernels"):
        apply_overrides(cfg, {"sim.kernels": "fast"})
    with pytest.raises(ValueError, match="kernels"):
        SimParams(kernels="fast")  # type: ignore[arg-type]


def test_absent_kernels_are_chosen_by_the_run_length(monkeypatch: pytest.MonkeyPatch) -> None:
    """Absent field: compiled from AUTO_COMPILED_MIN_WORK aircraft-steps, else numpy (and
    numpy wherever numba does not import); an explicit value is kept."""
    from hasim.kernels import AUTO_COMPILED_MIN_WORK, auto_kernels
    from hasim.scenarios import example_path
    from hasim.scenarios.build import sim_params
    from hasim.scenarios.loader import apply_overrides, load_scenario

    assert auto_kernels(AUTO_COMPILED_MIN_WORK - 1) == "numpy"
    assert auto_kernels(AUTO_COMPILED_MIN_WORK) == "compiled"
    cfg = load_scenario(example_path("head_on"))  # 2 aircraft: a short run
    n = len(cfg.aircraft)
    assert n * round(cfg.sim.duration_s / cfg.sim.dt_s) < AUTO_COMPILED_MIN_WORK
    assert sim_params(cfg).kernels == "numpy"
    long = apply_overrides(cfg, {"sim.duration_s": float(AUTO_COMPILED_MIN_WORK // n + 1)})
    assert sim_params(long).kernels == "compiled"
    told = apply_overrides(long, {"sim.kernels": "numpy"})
    assert sim_params(told).kernels == "numpy"
    monkeypatch.setitem(sys.modules, "numba", None)
    assert sim_params(long).kernels == "numpy"  # no numba: the reference, no error


def test_envelope_grid_choice_agrees_with_the_reference() -> None:
    """feasible_command's compiled clip, check and grid choice (free, fallback and
    inside-zone rows; commands without a horizontal part or beyond the limits)."""
    from hasim.saa.base import to_sphere_space
    from hasim.saa.envelope import Envelope, _conflict, _grid, clip_to_envelope, feasible_command

    rng = np.random.default_rng(3)
    m, k, radius, la = 400, 20.0, 12000.0, 120.0
    r = np.stack([rng.uniform(-40e3, 40e3, m), rng.uniform(-40e3, 40e3, m),
                  rng.uniform(-900, 900, m)], -1)  # fmt: skip
    r[:40] *= 0.1  # some rows start inside the zone: the earliest exit is chosen
    v_int = np.stack([rng.uniform(-300, 300, m), rng.uniform(-300, 300, m),
                      rng.uniform(-10, 10, m)], -1)  # fmt: skip
    v_ideal = np.stack([rng.uniform(-600, 600, m), rng.uniform(-600, 600, m),
                        rng.uniform(-30, 30, m)], -1)  # fmt: skip
    fixed = rng.random(m) < 0.5  # manned: constant speed; else a UAS speed band
    spd = rng.uniform(80, 250, m)
    env = Envelope(np.where(fixed, spd, 100.0), np.where(fixed, spd, 185.0),
                   np.full(m, -15.0), np.full(m, 15.0))  # fmt: skip
    r_s, v_s = to_sphere_space(r, k), to_sphere_space(v_int, k)
    ref = feasible_command(v_ideal, r_s, v_s, k, radius, la, env)
    out = feasible_command(v_ideal, r_s, v_s, k, radius, la, env, compiled=True)
    np.testing.assert_array_equal(out, ref)
    clip = clip_to_envelope(v_ideal, env)
    bad, _, _ = _conflict(r_s, to_sphere_space(clip, k), v_s, radius, la)
    assert bad.sum() > 40  # the grid was searched on many rows
    rows = np.flatnonzero(bad & ~fixed)
    cand = _grid(env.take(rows), clip[rows], np.deg2rad(5.0), 3)
    c_conf, _, _ = _conflict(r_s[rows, None], to_sphere_space(cand, k), v_s[rows, None], radius, la)
    assert np.all(c_conf, axis=1).sum() > 5  # and some rows had no free command (fallback)
    from hasim.saa.compiled import clip_check

    v_deg = v_ideal.copy()
    v_deg[:20, :2] = 0.0  # no horizontal part: +y at the clipped speed
    v_deg[20:30] = -0.0
    v_deg[30:60, 2] *= 40.0  # beyond the vertical limits
    for v in (v_ideal, v_deg):
        c_k, b_k = clip_check(v, env, r_s, v_s, k, radius, la)
        c_n = clip_to_envelope(v, env)
        b_n, _, _ = _conflict(r_s, to_sphere_space(c_n, k), v_s, radius, la)
        assert c_k.tobytes() == c_n.tobytes() and np.array_equal(b_k, b_n)
    from hasim.saa.envelope import _pick

    rows = np.arange(m)  # every row's grid choice, free and fallback, both grids
    for n_speeds in (1, 3):
        args = (rows, v_ideal, clip, r_s, v_s, k, radius, la, env, np.deg2rad(5.0), n_speeds)
        ref_p, got_p = _pick(*args), _pick(*args, compiled=True)
        assert ref_p.tobytes() == got_p.tobytes()
        assert len(np.unique(ref_p, axis=0)) > m / 2  # the rows chose different commands


def test_cli_run_without_numba_exits_2_with_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`hasim run` of a scenario asking for compiled kernels, numba missing: exit 2."""
    from hasim.cli.main import main
    from hasim.scenarios import example_path

    text = example_path("head_on").read_text()
    scen = tmp_path / "k.toml"
    scen.write_text(text.replace("[sim]\n", '[sim]\nkernels = "compiled"\n', 1))
    monkeypatch.delitem(sys.modules, "hasim.saa.scan_kernel", raising=False)
    monkeypatch.delitem(sys.modules, "hasim.sim.metrics_kernel", raising=False)
    monkeypatch.delitem(sys.modules, "hasim.dynamics.dynamics_kernel", raising=False)
    monkeypatch.setitem(sys.modules, "numba", None)
    with pytest.raises(SystemExit) as ex:
        main(["run", str(scen), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert ex.value.code == 2 and "needs numba" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("mode", "resolver", "pilots"),
    [
        ("shared", "fasano", "level0"),
        ("uas", "mvp", "level0"),
        ("manned", "mvp", "trained"),
        ("shared", "mujumdar", "trained"),
        ("uas", "fasano", "daa"),
    ],
)
def test_airspace_runs_with_compiled_kernels_give_the_same_summary(
    mode: str, resolver: str, pilots: str
) -> None:
    """The study's run kind: kernels = "compiled" changes nothing but the time, and an
    absent field keeps the run id of every existing study. With trained pilots the
    observation's candidate pairs and offsets and the encounter recorders are compiled
    too; "daa": trained pilots and the DO-365 monitor (its well-clear kernels) on 6 UAS."""
    import json

    from hasim.runner.runs import make_kind_run
    from hasim.studies.airspace.run import parse_airspace_run, simulate_airspace
    from hasim.studies.responsibility.study import QUICK_DURATION_S, QUICK_TRAFFIC

    # trained pilots: more than 64 aircraft, so the observation takes the pruned path
    traffic = QUICK_TRAFFIC if pilots == "level0" else {**QUICK_TRAFFIC, "n_manned": 80}
    base: dict[str, object] = {"mode": mode, "resolver": resolver, "pilots": pilots,
                               "traffic": traffic, "duration_s": QUICK_DURATION_S}  # fmt: skip
    if pilots == "daa":
        traffic = {**traffic, "uas": {**QUICK_TRAFFIC.get("uas", {}), "count": 6}}
        base.update(pilots="trained", traffic=traffic, daa={"alerting": "DO_365B_no_SUM"})
    docs = []
    for extra in ({}, {"kernels": "compiled"}):
        s = simulate_airspace(parse_airspace_run({**base, **extra}), 3).summary
        s.pop("timings")
        docs.append(json.dumps(s, sort_keys=True))
    assert docs[0] == docs[1] and '"los_events"' in docs[0] and '"n_encounters"' in docs[0]
    if pilots == "daa":
        assert '"daa_' in docs[0]
    plain = make_kind_run("airspace", base, 3, {})
    numpy = make_kind_run("airspace", {**base, "kernels": "numpy"}, 3, {})
    assert "kernels" not in plain.resolved() and plain.run_id != numpy.run_id


def test_dot3_sums_in_numpys_einsum_order() -> None:
    """The kernels' 3-term dot product rounds exactly as numpy's einsum (the reference's)."""
    from hasim.saa.scan_kernel import dot3

    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(3000, 3)) * 1e5, rng.normal(size=(3000, 3)) * 300
    ref = np.einsum("...k,...k->...", a, b)
    out = np.array([dot3(*x, *y) for x, y in zip(a, b, strict=True)])
    np.testing.assert_array_equal(out, ref)
    naive = (a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]) + a[:, 2] * b[:, 2]
    assert np.mean(naive != ref) > 0.1  # the order matters: (x + y) + z would not do


@pytest.mark.parametrize("vertical", [True, False])
def test_mvp_kernels_equal_mvp_resolve(vertical: bool) -> None:
    """MVP.resolve_compiled against MVP.resolve on rows of every kind: grazing from
    outside (the tangent correction), inside the sphere, head-on (|d_h| <= 10 m, the
    right-turn substitute), r vertical or zero (the _right_unit fallbacks), relative
    speed zero, level and climbing pairs, diverging pairs (no conflict: v_own + 0.0,
    signed zeros kept): the same bits."""
    from hasim.saa.mvp import MVP

    rng = np.random.default_rng(12)
    m = 4000
    r = rng.normal(0, 9000.0, (m, 3))
    v_own = rng.normal(0, 150.0, (m, 3))
    v_int = rng.normal(0, 150.0, (m, 3))
    q = m // 8
    v_int[:q] = v_own[:q] - r[:q] / rng.uniform(20.0, 200.0, (q, 1))  # head-on: d_h = 0
    r[q : 2 * q, :2] = 0.0  # straight above or below
    r[2 * q : 2 * q + 50] = 0.0  # coincident
    v_int[3 * q : 4 * q] = v_own[3 * q : 4 * q]  # no relative motion
    v_own[4 * q : 5 * q, 2] = 0.0  # level own
    v_int[4 * q : 5 * q, 2] = 0.0
    v_own[5 * q : 5 * q + 40] = -0.0  # signed zeros
    r[6 * q :] *= 0.2  # many inside the sphere
    mvp = MVP(lookahead_s=300.0, vertical=vertical)
    radius = 9260.0
    ref = mvp.resolve(r, v_own, v_int, radius, np.full(m, 200.0))
    got = mvp.resolve_compiled(r, v_own, v_int, radius, np.full(m, 200.0))
    assert ref.tobytes() == got.tobytes()
    _, active = mvp.delta_v(r, v_own, v_int, radius)
    assert 500 < active.sum() < m - 500 and np.isfinite(ref).all()
    pre, args = import_kernels("hasim.saa.mvp_kernel").mvp_pre(r, v_own, v_int, radius, 10.0)
    assert (args[0] > 0).sum() > 1000 and (pre[:, 9] == 10.0).sum() > 300  # graze, head-on


_COMP = st.floats(-5e4, 5e4, allow_nan=False, allow_subnormal=False)


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[_COMP] * 12), st.sampled_from([0.0, 1.0, 120.0, 300.0]))
def test_the_pair_test_is_the_same_from_both_sides(x: tuple[float, ...], la: float) -> None:
    """The scan tests each pair once for both directions: from j, r and v_rel are the
    exact negations of i's, and the test gives the same bits (conflict, entry time)."""
    from hasim.saa.scan_kernel import pair_test

    pos = np.array([[x[0:3], x[3:6]]])
    vel = np.array([[x[6:9], x[9:12]]]) * 0.01  # m/s
    radius = 9260.0
    a = pair_test(pos, vel, vel, 0, 0, 1, radius, la)
    b = pair_test(pos, vel, vel, 0, 1, 0, radius, la)
    assert a[0] == b[0] and np.float64(a[1]).tobytes() == np.float64(b[1]).tobytes()


def test_the_pair_test_is_the_same_from_both_sides_on_conflicts() -> None:
    """The same symmetry on 3000 seeded close pairs, most of them in conflict."""
    from hasim.saa.scan_kernel import pair_test

    rng = np.random.default_rng(21)
    pos = rng.normal(0, 6e3, (3000, 2, 3))
    vel = rng.normal(0, 200.0, (3000, 2, 3))
    n_conf = 0
    for k in range(3000):
        a = pair_test(pos[k][None], vel[k][None], vel[k][None], 0, 0, 1, 9260.0, 300.0)
        b = pair_test(pos[k][None], vel[k][None], vel[k][None], 0, 1, 0, 9260.0, 300.0)
        assert a[0] == b[0] and np.float64(a[1]).tobytes() == np.float64(b[1]).tobytes()
        n_conf += bool(a[0])
    assert n_conf > 500


def _resolver_rows(seed: int, m: int, q: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r, v_own, v_int) rows for a resolver: random, then rows 0..q head-on along r,
    rows 2q..3q without relative motion, 30 coincident from 3q."""
    rng = np.random.default_rng(seed)
    r = rng.normal(0, 9000.0, (m, 3))
    v_own = rng.normal(0, 150.0, (m, 3))
    v_int = rng.normal(0, 150.0, (m, 3))
    v_int[:q] = v_own[:q] - r[:q] * rng.uniform(0.005, 0.05, (q, 1))
    v_int[2 * q : 3 * q] = v_own[2 * q : 3 * q]
    r[3 * q : 3 * q + 30] = 0.0
    return r, v_own, v_int


def test_fasano_kernels_equal_fasano_resolve() -> None:
    """Fasano.resolve_compiled (SAA1) against Fasano.resolve: rows outside and inside
    the sphere, head-on (the _right_unit fallback, r vertical or not), zero relative
    velocity, coincident aircraft, rows outside the cone (v_own kept): the same bits."""
    from hasim.saa.fasano import Fasano

    m, q = 4000, 500
    r, v_own, v_int = _resolver_rows(14, m, q)
    r[q : q + 100, :2] = 0.0  # vertical line of sight
    v_int[q : q + 100] = v_own[q : q + 100] - r[q : q + 100] * 0.01
    r[4 * q :] *= 0.3  # many inside the sphere
    radius = 9260.0
    f = Fasano()
    ref = f.resolve(r, v_own, v_int, radius, np.full(m, 200.0))
    got = f.resolve_compiled(r, v_own, v_int, radius, np.full(m, 200.0))
    assert ref.tobytes() == got.tobytes()
    changed = np.any(ref != v_own, axis=1)
    assert 1000 < changed.sum() < m - 500 and changed[:q].sum() > 300  # head-on resolved


@pytest.mark.parametrize(
    ("mode", "z_scale"), [("relative", 30.38), ("relative", 1.0), ("absolute", 30.38)]
)
def test_mujumdar_kernel_equals_mujumdar_resolve(mode: str, z_scale: float) -> None:
    """Mujumdar.resolve_compiled (SAA2) against Mujumdar.resolve: rows ahead and
    behind, head-on (the _right_unit fallback), zero relative velocity, coincident,
    intruders faster than the own speed (no root of the speed condition): the same
    bits."""
    from hasim.saa.mujumdar import Mujumdar

    m, q = 4000, 500
    r, v_own, v_int = _resolver_rows(15, m, q)
    v_int[4 * q : 5 * q] *= 4.0  # fast intruders
    speed = np.random.default_rng(16).uniform(100.0, 250.0, m)
    f = Mujumdar(mode, z_scale)  # type: ignore[arg-type]
    ref = f.resolve(r, v_own, v_int, 9260.0, speed)
    got = f.resolve_compiled(r, v_own, v_int, 9260.0, speed)
    assert ref.tobytes() == got.tobytes()
    changed = np.any(ref != v_own, axis=1)
    assert 1000 < changed.sum() < m - 500 and changed[:q].sum() > 300  # head-on resolved


def test_kernel_ops_follow_numpys_maximum_minimum_and_clip() -> None:
    """fmax, fmin, fclip give numpy's bits, the sign of equal zeros and NaN included
    (numpy returns the second argument of an equal pair; Python's max the first)."""
    from hasim.kernel_ops import fclip, fmax, fmin

    vals = [-0.0, 0.0, -1.5, 2.0, np.inf, -np.inf, np.nan]

    def same(got: float, ref: np.ndarray) -> bool:
        return bool((ref == ref[0]).all() or np.isnan(ref).all()) and (
            np.float64(got).tobytes() == ref[:1].tobytes()
        )

    for n in (1, 33):  # numpy's scalar loop and its SIMD loop
        for a in vals:
            x = np.full(n, a)
            for b in vals:
                assert same(fmax(a, b), np.maximum(x, b)), (a, b)
                assert same(fmin(a, b), np.minimum(x, b)), (a, b)
                for c in vals:
                    if b <= c:  # np.clip with lo <= hi
                        assert same(fclip(a, b, c), np.clip(x, b, c)), (a, b, c)
    assert np.signbit(max(-0.0, 0.0)) and not np.signbit(fmax(-0.0, 0.0))  # why they exist


def test_a_subclass_overriding_resolve_is_not_bypassed_by_the_kernels() -> None:
    """resolve_chosen uses a resolver's resolve_compiled only when its resolve is the
    one those kernels repeat: a subclass that overrides resolve keeps its own."""
    from hasim.saa.detection import _compiled_resolve
    from hasim.saa.fasano import Fasano
    from hasim.saa.mujumdar import Mujumdar
    from hasim.saa.mvp import MVP

    class Slower(Fasano):
        def resolve(self, r, v_own, v_int, radius, speed):  # type: ignore[no-untyped-def]
            return super().resolve(r, v_own, v_int, radius, speed) * 0.5

    class Renamed(MVP):
        name = "mvp2"  # resolve untouched: the kernels still apply

    assert _compiled_resolve(Slower()) is None
    assert _compiled_resolve(Renamed()) is not None
    for r in (Fasano(), MVP(), Mujumdar()):
        assert _compiled_resolve(r) is not None
    from hasim.saa.daa_resolver import DaaBands

    assert _compiled_resolve(DaaBands()) is None  # no kernels of its own
