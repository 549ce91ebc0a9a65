"""Runs of a study: deterministic ids, purity, flat rows, the 95% interval (DESIGN 9)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pyarrow as pa
import pytest

from hasim.runner.results import mean_interval
from hasim.runner.runs import (
    META_PARAMS,
    META_SCHEMA,
    RESULTS_SCHEMA_VERSION,
    RunSpec,
    execute_run,
    get_path,
    make_run,
    normalize_path,
    result_row,
    row_table,
    run_id,
)
from hasim.scenarios.loader import ScenarioError, apply_overrides, load_scenario, parse_scenario
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.tomlw import resolved_config_toml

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


@pytest.fixture
def cfg(tmp_path: Path) -> ScenarioConfig:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    return load_scenario(path)


def test_same_config_and_seed_same_id(cfg: ScenarioConfig, tmp_path: Path) -> None:
    rid = run_id(cfg, 7)
    assert len(rid) >= 16 and all(c in "0123456789abcdef" for c in rid)
    assert run_id(cfg, 7) == rid
    # The same config read back from its resolved TOML (another object, other key order).
    again = tmp_path / "again.toml"
    again.write_text(resolved_config_toml(cfg), encoding="utf-8")
    assert run_id(load_scenario(again), 7) == rid
    # The id depends on the resolved config, not on how a value was written:
    # an int for a float field, or a default given explicitly.
    assert run_id(apply_overrides(cfg, {"separation.horizontal_nm": 5}), 7) == rid
    assert run_id(apply_overrides(cfg, {"saa.resolver": "fasano"}), 7) == rid
    # The config's own sim.seed is replaced by the run's seed.
    assert run_id(apply_overrides(cfg, {"sim.seed": 99}), 7) == rid
    assert make_run(cfg, 7, []).run_id == rid


def test_any_change_gives_another_id(cfg: ScenarioConfig) -> None:
    changes: list[dict[str, object]] = [
        {},
        {"sim.duration_s": 61.0},
        {"sim.dt_s": 0.5},
        {"saa.resolver": "mujumdar"},
        {"saa.lookahead_s": 120.000001},
        {"separation.horizontal_nm": 3.0},
        {"dynamics.uas_tau_s": 2.0},
        {"aircraft[1].speed_kt": 301.0},
        {"aircraft[0].waypoints[0].alt_ft": 20001.0},
        {"description": "x"},
        {"name": "other"},
    ]
    ids = [run_id(apply_overrides(cfg, c), 0) for c in changes]
    ids += [run_id(cfg, s) for s in (1, 2, 10**9)]
    assert len(set(ids)) == len(ids)


def test_id_covers_the_results_schema(cfg: ScenarioConfig, monkeypatch: pytest.MonkeyPatch) -> None:
    import hasim.runner.runs as runs

    before = run_id(cfg, 0)
    monkeypatch.setattr(runs, "RESULTS_SCHEMA_VERSION", RESULTS_SCHEMA_VERSION + 1)
    assert runs.run_id(cfg, 0) != before


def test_spec_config_round_trip_and_tamper_check(cfg: ScenarioConfig) -> None:
    spec = make_run(cfg, 3, ["saa.resolver"])
    back = spec.config()
    assert back.sim.seed == 3
    assert run_id(back, 3) == spec.run_id
    data = json.loads(spec.config_json)
    data["sim"]["duration_s"] = 30.0
    forged = RunSpec(spec.run_id, 3, spec.params, json.dumps(data))
    with pytest.raises(ScenarioError, match="hashes to"):
        forged.config()


def test_paths() -> None:
    assert normalize_path("aircraft.1.speed_kt") == "aircraft[1].speed_kt"
    assert normalize_path(" saa.resolver ") == "saa.resolver"
    data = {"aircraft": [{"a": 1}, {"a": 2}], "saa": {"resolver": "x"}}
    assert get_path(data, "aircraft[1].a") == 2
    assert get_path(data, "saa.resolver") == "x"
    assert get_path(data, "aircraft[5].a") is None
    with pytest.raises(ScenarioError):
        normalize_path("saa..resolver")


def test_run_is_pure_and_row_is_flat(cfg: ScenarioConfig) -> None:
    spec = make_run(
        apply_overrides(cfg, {"separation.horizontal_nm": 3}),
        5,
        [
            "separation.horizontal_nm",
            "saa.resolver",
        ],
    )
    first = execute_run(spec)
    assert execute_run(spec) == first  # same bits twice
    assert spec.params == {"separation.horizontal_nm": 3.0, "saa.resolver": "fasano"}
    row = result_row(spec, first)
    assert list(row)[:4] == ["run_id", "seed", "separation.horizontal_nm", "saa.resolver"]
    assert row["run_id"] == spec.run_id and row["seed"] == 5
    scalars = {k for k, v in first.items() if v is None or isinstance(v, bool | int | float)}
    assert set(row) - {"run_id", "seed", "separation.horizontal_nm", "saa.resolver"} == scalars
    assert "pairs" in first and "pairs" not in row and "aircraft" not in row
    assert row["los_events"] == first["los_events"]
    table = row_table(row, list(spec.params))
    assert table.num_rows == 1
    assert table.schema.field("run_id").type == pa.string()
    assert table.schema.field("seed").type == pa.int64()
    assert table.schema.field("separation.horizontal_nm").type == pa.float64()
    assert table.schema.field("los_events").type == pa.int64()
    meta = table.schema.metadata
    assert meta[META_SCHEMA] == str(RESULTS_SCHEMA_VERSION).encode()
    assert json.loads(meta[META_PARAMS]) == ["separation.horizontal_nm", "saa.resolver"]


def test_config_json_validates_strictly(cfg: ScenarioConfig) -> None:
    spec = make_run(cfg, 0, [])
    assert parse_scenario(json.loads(spec.config_json)) == cfg.model_copy(
        update={"sim": cfg.sim.model_copy(update={"seed": 0})}
    )


def test_student_t_interval_worked_values() -> None:
    # x = 1, 2, 3, 4: mean 2.5, s = sqrt(5/3) = 1.290994, t(0.975, 3) = 3.182446,
    # half width 3.182446 * 1.290994 / 2 = 2.054260.
    s = mean_interval([1.0, 2.0, 3.0, 4.0])
    assert s.n == 4 and s.mean == 2.5
    assert s.ci_low == pytest.approx(0.445740, abs=1e-6)
    assert s.ci_high == pytest.approx(4.554260, abs=1e-6)
    # n = 30 of 0/1 with 6 ones: mean 0.2, s = 0.406838, t(0.975, 29) = 2.045230.
    s = mean_interval([1.0] * 6 + [0.0] * 24)
    assert s.mean == pytest.approx(0.2)
    assert s.ci_high - s.mean == pytest.approx(2.045230 * 0.406838 / math.sqrt(30), abs=1e-6)
    one = mean_interval([3.0, float("nan")])  # nulls and NaN left out
    assert (one.n, one.mean, one.ci_low, one.ci_high) == (1, 3.0, None, None)
    const = mean_interval([2.0, 2.0, 2.0])
    assert (const.ci_low, const.ci_high) == (2.0, 2.0)
    assert mean_interval([]).mean is None
