"""World-batched runs equal the runs one by one, bit for bit (issue 13, item 2)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hasim.runner.batching as batching
from hasim.dynamics.state import MANNED
from hasim.kernels import kernels_available
from hasim.pilots.actions import STRAIGHT
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.runner import run_sweep
from hasim.runner.batching import (
    AUTO_MAX_WORLDS,
    SharingRunKind,
    auto_batch_size,
    batch_key,
    plan_batches,
    world_count,
)
from hasim.runner.runs import RunSpec, get_run_kind, make_kind_run, register_run_kind
from hasim.runner.study import StudyPlan
from hasim.runner.sweep import run_plan
from hasim.scenarios.build import build_batch, build_scenario
from hasim.scenarios.loader import parse_scenario
from hasim.sim.engine import RandomDrawError, fly_worlds, simulate, simulate_worlds
from hasim.sim.stepper import Stepper
from hasim.studies.airspace.batch import (
    AIRSPACE_RUN,
    simulate_airspace_batch,
    simulate_airspace_runs,
    simulation_config,
)
from hasim.studies.airspace.run import (
    expand,
    parse_airspace_run,
    simulate_airspace,
    trained_pilots_available,
)
from hasim.studies.responsibility.study import run_responsibility_study
from hasim.types import Int8Array

KERNELS = ["numpy", *(["compiled"] if kernels_available() else [])]
TRAFFIC: dict[str, Any] = {  # the quick study's traffic, with UAS plans of varied length
    "n_manned": 40,
    "box_width_km": 300.0,
    "box_length_km": 150.0,
    "uas": {"waypoints_min": 1, "waypoints_max": 3, "leg_min_km": 15.0, "leg_max_km": 45.0},
}
needs_pilots = pytest.mark.skipif(
    not trained_pilots_available(), reason="the shipped level-k policies are not available"
)


def _no_timings(summary: Mapping[str, Any]) -> str:
    return json.dumps({k: v for k, v in summary.items() if k != "timings"}, sort_keys=True)


@needs_pilots
@pytest.mark.parametrize("kernels", KERNELS)
def test_airspace_batch_equals_runs_one_by_one(kernels: str) -> None:
    """Four seeds with their own auto durations: each world's summary is its run's."""
    cfg = parse_airspace_run(
        {"mode": "shared", "resolver": "mvp", "traffic": TRAFFIC, "kernels": kernels}, "test"
    )
    seeds = [0, 1, 2, 3]
    durations = {expand(cfg, s).scenario.sim.duration_s for s in seeds}
    assert len(durations) >= 3  # the worlds end at different steps
    batched = simulate_airspace_batch(cfg, seeds)
    for s, b in zip(seeds, batched, strict=True):
        one = simulate_airspace(cfg, s).summary
        assert _no_timings(b) == _no_timings(one)
        assert b["timings"]["batch_worlds"] == 4
    assert sum(b["los_events"] for b in batched) > 0  # the comparison covers events


@needs_pilots
def test_manned_mode_runs_share_their_world_and_equal_their_own_runs() -> None:
    """Nobody resolves in manned mode: the resolvers' runs of a seed are one world, and
    each summary (its own resolver's) is the one its run gives alone."""
    cfgs = [
        parse_airspace_run({"mode": "manned", "resolver": r, "traffic": TRAFFIC}, "test")
        for r in ("fasano", "mvp")
    ]
    assert simulation_config(cfgs[0]) == simulation_config(cfgs[1])
    runs = [(c, s) for s in (0, 1) for c in cfgs]
    shared = simulate_airspace_runs(runs)
    for (c, s), b in zip(runs, shared, strict=True):
        assert b["resolver"] == c.resolver and b["timings"]["batch_worlds"] == 2
        assert _no_timings(b) == _no_timings(simulate_airspace(c, s).summary)
    assert sum(b["n_encounters"] for b in shared) > 0
    assert isinstance(AIRSPACE_RUN, SharingRunKind)
    other, fasano = (
        parse_airspace_run({"mode": "shared", "resolver": r, "traffic": TRAFFIC}, "test")
        for r in ("mvp", "fasano")
    )
    assert simulation_config(other) != simulation_config(fasano)  # SAA resolves there
    with pytest.raises(ValueError, match="differ"):
        simulate_airspace_runs([(cfgs[0], 0), (other, 0)])


class _Coin:
    """A pilot that draws from the run's generator (a stochastic policy)."""

    name = "coin"

    def reset(self, state: object) -> None:
        """No memory."""

    def decide(self, ctx: DecisionContext) -> Int8Array:
        draw = ctx.rng.random(ctx.controlled.shape) < 0.5
        return np.where(draw, STRAIGHT, 1).astype(np.int8)


def _head_on(seed: int, duration_s: float = 60.0) -> Any:
    return parse_scenario(
        {
            "name": "head_on",
            "sim": {"duration_s": duration_s, "seed": seed},
            "aircraft": [
                {
                    "id": "a",
                    "kind": "manned",
                    "x_nm": -5.0,
                    "y_nm": 0.0,
                    "alt_ft": 20000.0,
                    "speed_kt": 300.0,
                    "destination": {"x_nm": 40.0, "y_nm": 0.0, "alt_ft": 20000.0},
                },
                {
                    "id": "b",
                    "kind": "manned",
                    "x_nm": 5.0,
                    "y_nm": 0.2,
                    "alt_ft": 20000.0,
                    "speed_kt": 300.0,
                    "destination": {"x_nm": -40.0, "y_nm": 0.2, "alt_ft": 20000.0},
                },
            ],
        }
    )


def test_worlds_with_own_durations_end_where_their_run_ends() -> None:
    cfgs = [_head_on(0, d) for d in (30.0, 90.0, 60.0)]
    built = build_batch(cfgs, own_durations=True)
    results = simulate_worlds(
        built.state, built.plan, built.params, built.pilots, np.random.default_rng(0),
        [30.0, 90.0, 60.0],
    )  # fmt: skip
    for cfg, r in zip(cfgs, results, strict=True):
        one = build_scenario(cfg)
        ref = simulate(one.state, one.plan, one.params, one.pilots, np.random.default_rng(0))
        assert r.n_steps == ref.n_steps == round(cfg.sim.duration_s)
        assert r.final_state.t == ref.final_state.t == cfg.sim.duration_s
        np.testing.assert_array_equal(r.final_state.pos, ref.final_state.pos)
        assert _no_timings(r.summary(one.ids)) == _no_timings(ref.summary(one.ids))
    with pytest.raises(ValueError, match="3 positive durations"):
        simulate_worlds(built.state, built.plan, built.params, built.pilots,
                        np.random.default_rng(0), [30.0, 0.0, 60.0])  # fmt: skip


class _Positions:
    """A recorder that keeps every instant's positions, activity and LoS flags."""

    every_s = 1.0

    def __init__(self) -> None:
        self.rows: list[tuple[float, bytes, bytes, bool]] = []

    def record(self, state: Any, in_los: Any) -> None:
        self.rows.append((state.t, state.pos.tobytes(), state.active.tobytes(), bool(in_los.any())))

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


@pytest.mark.parametrize("kernels", KERNELS)
def test_flying_without_metrics_gives_the_same_motion(kernels: str) -> None:
    """fly_worlds (the reference runs) records the states simulate_worlds records, every
    instant and bit for bit, with worlds of their own durations; no LoS is reported and
    a stepper without metrics has no result."""
    cfgs = [_head_on(0, d) for d in (30.0, 90.0, 60.0)]
    built = build_batch(cfgs, own_durations=True)
    params = dataclasses.replace(built.params, kernels=kernels)
    args = (built.state, built.plan, params, built.pilots, np.random.default_rng(0))
    full, bare = _Positions(), _Positions()
    simulate_worlds(*args, [30.0, 90.0, 60.0], full)
    fly_worlds(*args, [30.0, 90.0, 60.0], bare)
    assert len(full.rows) == 91
    assert [r[:3] for r in full.rows] == [r[:3] for r in bare.rows]
    assert any(r[3] for r in full.rows) and not any(r[3] for r in bare.rows)  # head-on: LoS
    run = Stepper(*args, metrics=False)
    run.step()
    with pytest.raises(RuntimeError, match="keeps no metrics"):
        run.result()
    with pytest.raises(ValueError, match="3 positive durations"):
        fly_worlds(*args, [30.0, -1.0, 60.0], bare)


def test_a_policy_that_draws_is_refused_in_a_batch() -> None:
    built = build_batch([_head_on(0), _head_on(1)], own_durations=True)
    pilots = PilotSet((_Coin(),), np.where(built.state.kind == MANNED, 0, -1))
    args = (built.state, built.plan, built.params, pilots)
    with pytest.raises(RandomDrawError, match="drew random numbers"):
        simulate_worlds(*args, np.random.default_rng(0), [60.0, 60.0])
    one = build_scenario(_head_on(0))
    pilots1 = PilotSet((_Coin(),), np.where(one.state.kind == MANNED, 0, -1))
    (r,) = simulate_worlds(
        one.state, one.plan, one.params, pilots1, np.random.default_rng(5), [60.0]
    )
    ref = simulate(one.state, one.plan, one.params, pilots1, np.random.default_rng(5))
    np.testing.assert_array_equal(r.final_state.pos, ref.final_state.pos)  # W = 1 may draw


def _tree(root: Path, skip_timings: bool) -> dict[str, bytes | str]:
    out: dict[str, bytes | str] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if not p.is_file() or rel == ".lock":
            continue
        if p.parent.name == "details" and skip_timings:
            doc = json.loads(p.read_text())
            doc["summary"].pop("timings", None)
            out[rel] = json.dumps(doc, sort_keys=True)
        else:
            out[rel] = p.read_bytes()
    return out


SCENARIO = parse_scenario(
    {
        "name": "crossing",
        "sim": {"duration_s": 120.0},
        "aircraft": [
            {
                "id": "u",
                "kind": "uas",
                "x_nm": -8.0,
                "y_nm": 0.0,
                "alt_ft": 20000.0,
                "waypoints": [{"x_nm": 40.0, "y_nm": 0.0, "alt_ft": 20000.0}],
            },
            {
                "id": "m",
                "kind": "manned",
                "x_nm": 0.0,
                "y_nm": -8.0,
                "alt_ft": 20000.0,
                "speed_kt": 300.0,
                "pilot": "dynamic",
                "destination": {"x_nm": 0.0, "y_nm": 40.0, "alt_ft": 20000.0},
            },
            {
                "id": "n",
                "kind": "manned",
                "x_nm": 8.0,
                "y_nm": 0.3,
                "alt_ft": 20000.0,
                "speed_kt": 300.0,
                "pilot": "level1",
                "destination": {"x_nm": -40.0, "y_nm": 0.3, "alt_ft": 20000.0},
            },
        ],
    }
)


@needs_pilots
def test_batched_sweep_writes_the_same_bytes(tmp_path: Path) -> None:
    sets = {"saa.resolver": ["fasano", "mvp"]}
    a = run_sweep(SCENARIO, sets, [0, 1, 2], tmp_path / "a", n_jobs=1, batch=1)
    b = run_sweep(SCENARIO, sets, [0, 1, 2], tmp_path / "b", n_jobs=1, batch=3)
    assert a.n_done == b.n_done == 6
    assert _tree(tmp_path / "a", False) == _tree(tmp_path / "b", False)


@needs_pilots
def test_batched_responsibility_study_equals_unbatched(tmp_path: Path) -> None:
    """The airspace kind through the runner: rows, results and details (timings aside)."""
    kw: dict[str, Any] = {"seeds": [0, 1, 2], "modes": ["shared"], "resolvers": ["mvp"]}
    kw["base"] = {"traffic": TRAFFIC}
    run_responsibility_study(tmp_path / "a", n_jobs=1, batch=1, **kw)
    run_responsibility_study(tmp_path / "b", n_jobs=2, batch=3, **kw)
    ta, tb = _tree(tmp_path / "a", True), _tree(tmp_path / "b", True)
    assert ta == tb and sum(k.startswith("runs/") for k in ta) == 3
    detail = next((tmp_path / "b" / "details").glob("*.json"))
    assert json.loads(detail.read_text())["summary"]["timings"]["batch_worlds"] == 3


class _DrawingKind:
    """A batchable run kind whose batched call fails as a drawing policy's would."""

    def validate(self, data: Mapping[str, Any], source: str) -> dict[str, Any]:
        return {"x": int(data.get("x", 0))}

    def execute(
        self, data: Mapping[str, Any], seed: int, trajectory_path: Path | None
    ) -> dict[str, Any]:
        return {"value": seed * 10 + data["x"]}

    def execute_batch(self, data: Mapping[str, Any], seeds: Sequence[int]) -> list[dict[str, Any]]:
        raise RandomDrawError("a pilot policy drew random numbers")

    def world_bytes(self, data: Mapping[str, Any]) -> int:
        return 1


@needs_pilots
def test_shared_worlds_through_the_runner_equal_runs_one_by_one(tmp_path: Path) -> None:
    """Manned mode under two resolvers: rows, results and details equal (timings aside)
    with one world per seed in the batched study."""
    kw: dict[str, Any] = {"seeds": [0, 1, 2], "modes": ["manned"], "resolvers": ["fasano", "mvp"]}
    kw["base"] = {"traffic": TRAFFIC, "duration_s": 300.0}
    run_responsibility_study(tmp_path / "a", n_jobs=1, batch=1, **kw)
    run_responsibility_study(tmp_path / "b", n_jobs=1, batch=3, **kw)
    ta, tb = _tree(tmp_path / "a", True), _tree(tmp_path / "b", True)
    assert ta == tb and sum(k.startswith("runs/") for k in ta) == 6
    timings = {
        json.dumps(json.loads(d.read_text())["summary"]["timings"], sort_keys=True)
        for d in (tmp_path / "b" / "details").glob("*.json")
    }
    assert len(timings) == 1 and '"batch_worlds": 3' in timings.pop()  # one call of 3 worlds


@needs_pilots
def test_prepared_references_are_the_batches_own(monkeypatch: pytest.MonkeyPatch) -> None:
    """The references computed by the preparation tasks (one per seed for the runs of
    every mode and resolver) give the batch's summaries without a reference run in it."""
    import hasim.studies.airspace.interaction as interaction

    base = {"traffic": TRAFFIC, "duration_s": 300.0}
    specs = [
        make_kind_run("airspace", {**base, "mode": m, "resolver": r}, s, {})
        for m, r in (("manned", "fasano"), ("manned", "mvp"), ("shared", "mvp"))
        for s in (0, 1, 2)
    ]
    tasks = batching.plan_preparations(specs, 2)
    keys = [k for task in tasks for k in task[3]]
    assert len(tasks) == 2 and len(keys) == len(set(keys)) == 3  # one group, 3 seeds
    assert {k for _, k, _, _ in batching.preparation_keys(specs)} == set(keys)
    prepared: dict[str, Any] = {}
    for task in tasks:
        prepared.update(batching.prepare(task))
    shared = [s for s in specs if '"shared"' in s.config_json]
    interaction.REFERENCES._items.clear()
    want = batching.execute_batch(shared)  # simulates its references
    scans: list[int] = []
    real = interaction.ReferenceScan

    def counting(*a: Any, **kw: Any) -> Any:
        scans.append(1)
        return real(*a, **kw)

    monkeypatch.setattr(interaction, "ReferenceScan", counting)
    interaction.REFERENCES._items.clear()
    got = batching.execute_batch(shared, prepared)
    assert not scans  # no reference run in the batch
    assert [_no_timings(g) for g in got] == [_no_timings(w) for w in want]
    assert sum(g["n_encounters"] for g in got) > 0
    interaction.REFERENCES._items.clear()
    batching.execute_batch(shared)
    assert scans == [1]  # the counter sees a batch's own reference run
    bad = ("airspace", json.dumps({"mode": "nope"}), (0,), ("k",))
    assert batching.prepare(bad) == {}  # a failing preparation leaves it to the batches


def test_a_failing_batch_runs_one_by_one(tmp_path: Path) -> None:
    register_run_kind("test-drawing", _DrawingKind())
    runs = tuple(make_kind_run("test-drawing", {"x": 1}, s, {}) for s in range(4))
    assert len({batch_key(r) for r in runs}) == 1
    plan = StudyPlan({}, {}, tuple(range(4)), runs, kind="test-drawing")
    s = run_plan(plan, tmp_path / "s", "", n_jobs=1, batch=4)
    assert (s.n_done, s.n_failed) == (4, 0)
    import pyarrow.parquet as pq

    assert sorted(pq.read_table(s.results_path).column("value").to_pylist()) == [1, 11, 21, 31]


def _spec(k: int, group: int) -> RunSpec:
    cfg = json.dumps({"sim": {"seed": k}, "group": group})
    return RunSpec(f"{k:04d}", k, {}, cfg)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=1, max_size=40), st.integers(1, 9))
def test_plan_batches_partitions_each_group_evenly(groups: list[int], size: int) -> None:
    specs = [_spec(k, g) for k, g in enumerate(groups)]
    batches = plan_batches(specs, size)
    flat = [s for b in batches for s in b]
    assert sorted(s.run_id for s in flat) == sorted(s.run_id for s in specs)  # a partition
    for b in batches:
        assert 1 <= len(b) <= size and len({batch_key(s) for s in b}) == 1
        assert [s.seed for s in b] == sorted(s.seed for s in b)  # the order of the specs
    for g in set(groups):
        sizes = [len(b) for b in batches if json.loads(b[0].config_json)["group"] == g]
        assert max(sizes) - min(sizes) <= 1 and len(sizes) == -(-groups.count(g) // size)
    assert all(len(b) == 1 for b in plan_batches(specs, 1))


class _SharingKind:
    """A sharing run kind whose ``alias`` field the simulation ignores."""

    def validate(self, data: Mapping[str, Any], source: str) -> dict[str, Any]:
        return dict(data)

    def execute(
        self, data: Mapping[str, Any], seed: int, trajectory_path: Path | None
    ) -> dict[str, Any]:
        return {"value": seed}

    def execute_batch(self, data: Mapping[str, Any], seeds: Sequence[int]) -> list[dict[str, Any]]:
        return [{"value": s} for s in seeds]

    def world_bytes(self, data: Mapping[str, Any]) -> int:
        return 1

    def simulation_config(self, data: Mapping[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in data.items() if k != "alias"}

    def execute_shared(
        self, datas: Sequence[Mapping[str, Any]], seeds: Sequence[int]
    ) -> list[dict[str, Any]]:
        return [{"value": s} for s in seeds]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 2), st.integers(0, 6), st.integers(0, 2)), max_size=40),
    st.integers(2, 5),
)
def test_plan_batches_keeps_a_shared_world_in_one_batch(
    runs: list[tuple[int, int, int]], size: int
) -> None:
    """Runs of one simulation config and seed (aliases) are one world: in one batch,
    and a batch holds at most ``size`` worlds (``size`` 1: every run alone)."""
    register_run_kind("test-sharing", _SharingKind())
    assert isinstance(get_run_kind("test-sharing"), SharingRunKind)
    unique = sorted(set(runs))
    specs = [make_kind_run("test-sharing", {"g": g, "alias": a}, s, {}) for g, s, a in unique]
    batches = plan_batches(specs, size)
    assert sorted(s.run_id for b in batches for s in b) == sorted(s.run_id for s in specs)
    where: dict[tuple[str | None, int], int] = {}
    for i, b in enumerate(batches):
        keys = {batch_key(s) for s in b}
        assert len(keys) == 1 and 1 <= len({s.seed for s in b}) <= size
        for s in b:
            assert where.setdefault((batch_key(s), s.seed), i) == i
    assert world_count(specs) == len({(g, s) for g, s, _ in unique}) == len(where)
    assert all(len(b) == 1 for b in plan_batches(specs, 1))


def test_auto_batch_size_from_memory_and_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    specs = [_spec(k, 0) for k in range(270)]
    monkeypatch.setattr(batching, "_available_bytes", lambda: 16 << 30)
    assert auto_batch_size(specs, 2) == AUTO_MAX_WORLDS
    assert auto_batch_size(specs[:27], 2) == 7  # about two batches per worker
    assert auto_batch_size(specs[:1], 2) == 1
    per_world = batching.world_bytes(specs[0])
    monkeypatch.setattr(batching, "_available_bytes", lambda: 4 * 2 * 5 * per_world)
    assert auto_batch_size(specs, 2) == 5  # a quarter of the memory per worker
    monkeypatch.setattr(batching, "_available_bytes", lambda: 0)
    assert auto_batch_size(specs, 2) == 1
