"""Sweeps: spec parsing and checking, resume, failed runs, results (DESIGN 9, 11)."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
import typer
from typer.testing import CliRunner

import hasim.runner.batching as batching
import hasim.runner.runs as runs
from hasim.cli import results as results_cli
from hasim.cli import sweep as sweep_cli
from hasim.runner import parse_seeds, parse_set, plan_sweep, run_sweep
from hasim.runner.results import aggregate
from hasim.runner.sweep import SweepError
from hasim.scenarios.loader import load_scenario
from hasim.scenarios.schema import ScenarioConfig

TINY = """\
name = "tiny"
[sim]
duration_s = 60.0
[[aircraft]]
id = "uas1"
kind = "uas"
x_nm = -6.0
y_nm = 0.0
alt_ft = 20000.0
waypoints = [{ x_nm = 40.0, y_nm = 0.0, alt_ft = 20000.0 }]
[[aircraft]]
id = "m1"
kind = "manned"
x_nm = 6.0
y_nm = 0.5
alt_ft = 20000.0
speed_kt = 300.0
destination = { x_nm = -40.0, y_nm = 0.5, alt_ft = 20000.0 }
"""


def make_app() -> typer.Typer:
    """A ``hasim``-like app with the two commands (cli/main.py registers them the same way)."""
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """Test app."""

    sweep_cli.register(app)
    results_cli.register(app)
    return app


def invoke(*args: str) -> Any:
    return CliRunner().invoke(make_app(), list(args))


@pytest.fixture
def scen(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    return path


@pytest.fixture
def cfg(scen: Path) -> ScenarioConfig:
    return load_scenario(scen)


def files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file())


# --- parsing --------------------------------------------------------------------------


def test_parse_set_values_are_toml_literals() -> None:
    assert parse_set("saa.resolver=fasano,mujumdar") == ("saa.resolver", ["fasano", "mujumdar"])
    assert parse_set("separation.horizontal_nm=3,5.5") == ("separation.horizontal_nm", [3, 5.5])
    assert parse_set("aircraft.1.speed_kt=300") == ("aircraft[1].speed_kt", [300])
    assert parse_set('description="a,b",c') == ("description", ["a,b", "c"])
    assert parse_set("x.y=[1,2],[3]") == ("x.y", [[1, 2], [3]])
    assert parse_set("a=true") == ("a", [True])
    for bad in ("saa.resolver", "=3", "saa.resolver=", "saa.resolver=a,,b", "a..b=1", "1x=2"):
        with pytest.raises(SweepError, match="--set"):
            parse_set(bad)


def test_parse_seeds() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,3,7") == [0, 3, 7]
    assert parse_seeds("7, 0-2,2") == [0, 1, 2, 7]
    assert parse_seeds("5-5") == [5]
    assert len(parse_seeds("0-99")) == 100
    with pytest.raises(SweepError, match="empty range 5-3"):
        parse_seeds("5-3")
    for bad in ("", "a", "-1", "1-", "1-2-3", "0,,1", "1.5"):
        with pytest.raises(SweepError, match="--seeds"):
            parse_seeds(bad)


def test_plan_is_the_cartesian_product(cfg: ScenarioConfig) -> None:
    plan = plan_sweep(
        cfg,
        {"saa.resolver": ["fasano", "mujumdar"], "separation.horizontal_nm": [3, 5]},
        [0, 1, 2],
    )
    assert len(plan.runs) == 12 and len({r.run_id for r in plan.runs}) == 12
    assert plan.sets == {
        "saa.resolver": ["fasano", "mujumdar"],
        "separation.horizontal_nm": [3.0, 5.0],
    }
    combos = [
        (r.params["saa.resolver"], r.params["separation.horizontal_nm"], r.seed) for r in plan.runs
    ]
    assert combos[:4] == [
        ("fasano", 3.0, 0),
        ("fasano", 3.0, 1),
        ("fasano", 3.0, 2),
        ("fasano", 5.0, 0),
    ]
    assert plan.runs[-1].params == {"saa.resolver": "mujumdar", "separation.horizontal_nm": 5.0}


@pytest.mark.parametrize(
    ("sets", "match"),
    [
        ({"saa.nope": [1]}, "unknown field 'nope'"),
        ({"nope.x": [1]}, "unknown field 'nope'"),
        ({"separation.horizontal_nm": ["wide"]}, "separation.horizontal_nm"),
        ({"separation.horizontal_nm": [-1]}, "greater than or equal to 0.01"),
        ({"saa.resolver": [3]}, "saa.resolver"),
        ({"saa.resolver": ["nobody"]}, "unknown resolver"),
        ({"aircraft[7].speed_kt": [300]}, "no list entry"),
        ({"sim.seed": [1, 2]}, "--seeds"),
        ({"saa.resolver": []}, "no values"),
        ({"separation.horizontal_nm": [5, 5.0]}, "same run"),
        # each value is valid alone; the combination is not (NMAC wider than LoS)
        (
            {"separation.horizontal_nm": [0.1], "separation.nmac_horizontal_ft": [1000]},
            "combination",
        ),
    ],
)
def test_bad_spec_is_refused(cfg: ScenarioConfig, sets: dict[str, list[Any]], match: str) -> None:
    with pytest.raises(SweepError, match=match):
        plan_sweep(cfg, sets, [0])


@pytest.mark.parametrize(
    "args",
    [
        ["--set", "saa.nope=1"],
        ["--set", "separation.horizontal_nm=wide"],
        ["--set", "separation.horizontal_nm=3,true"],
        ["--seeds", "5-3"],
        ["--seeds", "x"],
        ["--set", "saa.resolver"],
        ["--set", "saa.resolver=fasano", "--set", "saa.resolver=mvp"],
        ["--backend", "spark"],
        ["--scheduler", "tcp://127.0.0.1:1"],
        ["--duration-s", "-5"],
    ],
)
def test_cli_bad_spec_exit_2_nothing_written(scen: Path, tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "study"
    res = invoke("sweep", str(scen), "--out", str(out), "--seeds", "0", *args)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output
    assert not out.exists()


# --- running --------------------------------------------------------------------------


def test_failed_run_is_recorded_and_sweep_goes_on(
    cfg: ScenarioConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = runs.simulate_config

    def flaky(c: ScenarioConfig, seed: int, trajectory_path: Path | None = None) -> dict[str, Any]:
        if seed == 1 and c.saa.resolver == "mujumdar":
            raise FloatingPointError("injected failure in the engine")
        return real(c, seed, trajectory_path)

    real_batch = batching.simulate_configs

    def flaky_batch(c: ScenarioConfig, seeds: Sequence[int]) -> list[dict[str, Any]]:
        if 1 in seeds and c.saa.resolver == "mujumdar":  # the batch fails as a whole...
            raise FloatingPointError("injected failure in the engine")
        return real_batch(c, seeds)

    # n_jobs=1: runs in this process; ...and its runs are retried one by one
    monkeypatch.setattr(runs, "simulate_config", flaky)
    monkeypatch.setattr(batching, "simulate_configs", flaky_batch)
    out = tmp_path / "study"
    sets = {"saa.resolver": ["fasano", "mujumdar"]}
    s = run_sweep(cfg, sets, [0, 1, 2], out, n_jobs=1)
    assert (s.n_runs, s.n_done, s.n_failed, s.n_skipped) == (6, 5, 1, 0)
    bad = next(r for r in s.plan.runs if r.seed == 1 and r.params["saa.resolver"] == "mujumdar")
    assert [o.run_id for o in s.failed] == [bad.run_id]
    record = json.loads((out / "failed" / f"{bad.run_id}.json").read_text())
    assert record["error_type"] == "FloatingPointError"
    assert record["message"] == "injected failure in the engine"
    assert record["params"] == {"saa.resolver": "mujumdar"} and record["seed"] == 1
    assert not (out / "runs" / f"{bad.run_id}.parquet").exists()
    assert not (out / "details" / f"{bad.run_id}.json").exists()
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 5 and bad.run_id not in table.column("run_id").to_pylist()
    groups = aggregate(out, ["los_events"])
    assert [(g.params["saa.resolver"], g.n_runs, g.n_failed) for g in groups] == [
        ("fasano", 3, 0),
        ("mujumdar", 2, 1),
    ]
    # A rerun skips the five complete runs and retries the failed one.
    monkeypatch.setattr(runs, "simulate_config", real)
    monkeypatch.setattr(batching, "simulate_configs", real_batch)
    s2 = run_sweep(cfg, sets, [0, 1, 2], out, n_jobs=1)
    assert (s2.n_skipped, s2.n_done, s2.n_failed) == (5, 1, 0)
    assert not any((out / "failed").iterdir())
    assert pq.read_table(out / "results.parquet").num_rows == 6


def test_cli_sweep_with_a_failing_worker_run(
    scen: Path, cfg: ScenarioConfig, tmp_path: Path
) -> None:
    """A run that raises in a loky worker (its trajectory path is blocked) is recorded."""
    out = tmp_path / "study"
    plan = plan_sweep(cfg, {"saa.resolver": ["fasano", "mvp"]}, [0, 1], trajectories=True)
    victim = plan.runs[2].run_id
    blocker = out / "trajectories" / f"{victim}.parquet"
    blocker.mkdir(parents=True)
    (blocker / "keep").write_text("a directory where the trajectory file should go")
    args = ["sweep", str(scen), "--set", "saa.resolver=fasano,mvp", "--seeds", "0-1"]
    res = invoke(*args, "--out", str(out), "--trajectories", "-j", "2")
    assert res.exit_code == 0, res.output
    assert "1 failed" in res.stdout
    record = json.loads((out / "failed" / f"{victim}.json").read_text())
    assert record["error_type"] in {"IsADirectoryError", "OSError", "PermissionError"}
    done = {p.stem for p in (out / "runs").glob("*.parquet")}
    assert done == {r.run_id for r in plan.runs} - {victim}
    assert {p.stem for p in (out / "trajectories").glob("*.parquet") if p.is_file()} == done
    assert not [p for p in files(out) if p.name.endswith(".tmp")]
    # Unblocked, the rerun retries only the failed run.
    (blocker / "keep").unlink()
    blocker.rmdir()
    res = invoke(*args, "--out", str(out), "--trajectories", "-j", "2")
    assert res.exit_code == 0, res.output
    assert "3 already complete, 1 done, 0 failed" in res.stdout
    assert not (out / "failed" / f"{victim}.json").exists()
    traj = pq.read_table(out / "trajectories" / f"{victim}.parquet")
    assert traj.num_rows == 2 * 61  # two aircraft, every dt_s from t = 0 to 60 s


def test_loky_equals_in_process_and_resume_recomputes_nothing(
    cfg: ScenarioConfig, tmp_path: Path
) -> None:
    sets = {"separation.horizontal_nm": [3, 5], "saa.resolver": ["fasano", "mujumdar"]}
    a = run_sweep(cfg, sets, [0, 1], tmp_path / "a", n_jobs=1)
    b = run_sweep(cfg, sets, [0, 1], tmp_path / "b", "loky", n_jobs=2)
    assert a.n_done == b.n_done == 8
    ta, tb = pq.read_table(a.results_path), pq.read_table(b.results_path)
    assert ta.equals(tb) and ta.column("run_id").to_pylist() == sorted(
        ta.column("run_id").to_pylist()
    )
    for r in a.plan.runs:
        name = f"{r.run_id}.parquet"
        assert (tmp_path / "a" / "runs" / name).read_bytes() == (
            tmp_path / "b" / "runs" / name
        ).read_bytes()
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "b" / "runs").iterdir()}
    again = run_sweep(cfg, sets, [0, 1], tmp_path / "b", n_jobs=2)
    assert (again.n_skipped, again.n_done) == (8, 0)
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "b" / "runs").iterdir()} == before


def test_other_spec_is_refused_unless_forced(scen: Path, tmp_path: Path) -> None:
    out = tmp_path / "study"
    assert invoke("sweep", str(scen), "--seeds", "0-1", "--out", str(out)).exit_code == 0
    spec_before = (out / "study.json").read_text()
    res = invoke("sweep", str(scen), "--seeds", "0-2", "--out", str(out))
    assert res.exit_code == 2 and "another sweep spec" in res.stderr
    assert (out / "study.json").read_text() == spec_before
    res = invoke("sweep", str(scen), "--seeds", "0-2", "--out", str(out), "--force")
    assert res.exit_code == 0 and "2 already complete, 1 done" in res.stdout
    assert len(json.loads((out / "study.json").read_text())["runs"]) == 3
    not_a_study = tmp_path / "other"
    not_a_study.mkdir()
    (not_a_study / "mine.txt").write_text("x")
    res = invoke("sweep", str(scen), "--out", str(not_a_study))
    assert res.exit_code == 2 and "not a study directory" in res.stderr


def test_results_command_formats(scen: Path, tmp_path: Path) -> None:
    out = tmp_path / "study"
    res = invoke(
        "sweep",
        str(scen),
        "-s",
        "separation.horizontal_nm=3,5",
        "--seeds",
        "0-2",
        "-o",
        str(out),
        "-j",
        "1",
    )
    assert res.exit_code == 0, res.output
    res = invoke("results", str(out), "--format", "json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [g["params"] for g in doc] == [
        {"separation.horizontal_nm": 3.0},
        {"separation.horizontal_nm": 5.0},
    ]
    rows = pq.read_table(out / "results.parquet").to_pylist()
    for g in doc:
        assert (g["n_runs"], g["n_failed"], g["n_pending"]) == (3, 0, 0)
        mine = [
            r
            for r in rows
            if r["separation.horizontal_nm"] == g["params"]["separation.horizontal_nm"]
        ]
        dev = [r["mean_deviation_nm_uas"] for r in mine]
        fig = g["figures"]["mean_deviation_nm_uas"]
        assert fig["n"] == 3 and fig["mean"] == pytest.approx(sum(dev) / 3, rel=1e-12)
        assert fig["ci95_low"] <= fig["mean"] <= fig["ci95_high"]
        assert g["figures"]["n_aircraft"] == {
            "n": 3,
            "mean": 2.0,
            "ci95_low": 2.0,
            "ci95_high": 2.0,
        }
    res = invoke("results", str(out), "--format", "csv", "--figures", "los_events,n_aircraft")
    assert res.exit_code == 0, res.output
    table = list(csv.DictReader(io.StringIO(res.stdout)))
    assert [(r["separation.horizontal_nm"], r["figure"]) for r in table] == [
        ("3.0", "los_events"),
        ("3.0", "n_aircraft"),
        ("5.0", "los_events"),
        ("5.0", "n_aircraft"),
    ]
    res = invoke("results", str(out))
    assert res.exit_code == 0 and "los_events" in res.stdout
    res = invoke("results", str(out), "--figures", "nope")
    assert res.exit_code == 2 and "unknown nope" in res.stderr
    res = invoke("results", str(tmp_path / "missing"))
    assert res.exit_code == 2 and "not a study directory" in res.stderr


def test_workers_pin_blas_and_openmp_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    from hasim.runner.backends import THREAD_VARS, parallel_map, pin_threads

    # loky workers start with every variable at 1 (inner_max_num_threads=1) ...
    assert list(parallel_map(os.getenv, ["OMP_NUM_THREADS"] * 2, n_jobs=2)) == ["1", "1"]
    got = set(parallel_map(os.getenv, ["OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"], n_jobs=2))
    assert got == {"1"}
    # ... and every task pins them again in whatever process runs it (Dask, Ray workers).
    for var in THREAD_VARS:
        monkeypatch.setenv(var, "8")
    pin_threads()
    assert {os.environ[v] for v in THREAD_VARS} == {"1"}
