"""``hasim airspace`` and ``hasim study responsibility`` on the command line (DESIGN 7, 8.3, 11).

The commands are registered on a fresh typer app (as ``hasim.cli.main`` does with
``register(app)``). Checked: the run directory (resolved scenario that ``hasim run``
reproduces, summary.json with the DESIGN 7 figures, trajectories, the plan view), the
auto duration on a worked case, and bad input (one line, exit 2, nothing written).
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import typer
from typer.testing import CliRunner

from hasim.cli import airspace as airspace_cli
from hasim.cli import study as study_cli
from hasim.dynamics.state import MANNED, UAS
from hasim.runner.rundir import run_scenario
from hasim.scenarios.loader import parse_scenario
from hasim.studies.airspace.run import (
    auto_duration_s,
    expand,
    parse_airspace_run,
    trained_pilots_available,
)
from hasim.studies.responsibility.claims import ALL_CLAIMS
from hasim.viz.airspace_plot import highest_uas, plot_airspace

TRAINED = trained_pilots_available()


@pytest.fixture(scope="module")
def app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """hasim (test)."""

    airspace_cli.register(app)
    study_cli.register(app)
    return app


def invoke(app: typer.Typer, args: list[str]) -> tuple[int, str, str]:
    res = CliRunner().invoke(app, args)
    return res.exit_code, res.stdout, res.stderr


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


DESIGN7_KEYS = [
    "los_events",
    "los_events_manned_manned",
    "los_events_manned_uas",
    "nmac_events",
    "nmac_events_manned_manned",
    "nmac_events_manned_uas",
    "time_in_los_s",
    "time_in_los_s_manned_uas",
    "mean_deviation_nm_manned",
    "mean_deviation_nm_uas",
    "mean_extra_path_nm_manned",
    "mean_extra_path_nm_uas",
    "mean_uas_flight_time_s",
    "uas_completed",
    "uas_completion",
    "n_level0",
    "n_level1",
    "n_level2",
    "n_level0_assigned",
    "n_level1_assigned",
    "n_level2_assigned",
    "duration_s",
    "duration_rule",
]


def test_airspace_run_directory(app: typer.Typer, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["airspace", "--pilots", "level0", "--seed", "2", "--responsibility", "shared"]
    args += ["--resolver", "mujumdar", "--duration-s", "120", "--record-every-s", "10"]
    code, stdout, stderr = invoke(app, [*args, "--snapshot-s", "60", "--out", str(out)])
    assert code == 0, stderr
    assert "sim-s/wall-s" in stdout
    names = {"config.toml", "airspace.toml", "summary.json", "trajectories.parquet"}
    assert {p.name for p in out.iterdir()} == names | {"airspace.png"}
    s = json.loads((out / "summary.json").read_text())
    for key in DESIGN7_KEYS:
        assert key in s, key
    assert (s["mode"], s["resolver"], s["seed"], s["pilots"]) == ("shared", "mujumdar", 2, "level0")
    assert (s["n_manned"], s["n_uas"], s["duration_s"], s["duration_rule"]) == (
        188,
        3,
        120,
        "given",
    )
    assert s["n_level1_assigned"] == 113 and s["n_level0"] == 188  # the stand-in flies level 0
    assert s["timings"]["sim_s_per_wall_s"] > 0
    traj = pq.read_table(out / "trajectories.parquet").to_pydict()
    assert sorted(set(traj["t_s"])) == [10.0 * k for k in range(13)]
    assert len(traj["t_s"]) == 13 * 191
    assert png_size(out / "airspace.png") == (1200, 675)
    # config.toml is the run's whole scenario: `hasim run` reproduces the figures.
    again = run_scenario(out / "config.toml", tmp_path / "again")
    for key in ("los_events", "time_in_los_s", "mean_deviation_nm_uas", "uas_completed"):
        assert again[key] == s[key]
    dev = [a["deviation_nm"] for a in s["aircraft"]]
    assert [a["deviation_nm"] for a in again["aircraft"]] == dev and len(dev) == 191


def test_airspace_json_and_default_out(
    app: typer.Typer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = invoke(
        app, ["airspace", "--pilots", "level0", "--duration-s", "20", "--json"]
    )
    assert code == 0, stderr
    assert json.loads(stdout)["mode"] == "shared"
    assert (tmp_path / "airspace_shared_fasano_seed0" / "airspace.png").is_file()
    assert not (tmp_path / "airspace_shared_fasano_seed0" / "trajectories.parquet").exists()


BAD = [
    (["--responsibility", "nobody"], "--responsibility nobody"),
    (["--resolver", "saa9"], "unknown resolver"),
    (["--duration-s", "-5"], "--duration-s"),
    (["--pilots", "human"], "--pilots"),
    (["--seed", "-1"], "--seed -1"),
    (["--snapshot-s", "7.5", "--record-every-s", "5"], "--snapshot-s 7.5"),
    (["--snapshot-s", "100000"], "--snapshot-s"),
    (["--config", "MISSING"], "file not found"),
    (["--config", "BADTOML"], "not valid TOML"),
    (["--config", "UNKNOWN"], "colour: unknown field"),
    (["--config", "BADTRAFFIC"], "traffic.n_manned"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_input(app: typer.Typer, tmp_path: Path, extra: list[str], message: str) -> None:
    files = {
        "MISSING": tmp_path / "absent.toml",
        "BADTOML": tmp_path / "bad.toml",
        "UNKNOWN": tmp_path / "unknown.toml",
        "BADTRAFFIC": tmp_path / "traffic.toml",
    }
    files["BADTOML"].write_text("mode = [\n")
    files["UNKNOWN"].write_text('mode = "uas"\ncolour = 1\n')
    files["BADTRAFFIC"].write_text('[traffic]\nn_manned = "many"\n')
    extra = [str(files[x]) if x in files else x for x in extra]
    out = tmp_path / "out"
    args = ["airspace", "--pilots", "level0", "--duration-s", "30", "--out", str(out), *extra]
    code, _, stderr = invoke(app, args)
    assert code == 2
    assert stderr.startswith("error: ") and stderr.count("\n") == 1 and message in stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_bad_output_dir_and_unavailable_pilots(app: typer.Typer, tmp_path: Path) -> None:
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    code, _, stderr = invoke(
        app, ["airspace", "--pilots", "level0", "--duration-s", "10", "--out", str(out)]
    )
    assert code == 2 and "not empty" in stderr
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    if not TRAINED:
        code, _, stderr = invoke(app, ["airspace", "--duration-s", "10", "--out", str(out)])
        assert code == 2 and "--pilots level0" in stderr


def test_auto_duration_worked_case() -> None:
    # One UAS at 340 kt: legs of 50 nm (3-4-5 triangle) and 40 nm, 90 nm in all:
    # 90 / 340 h = 952.94 s; x 1.25 + 300 s = 1491.2 s -> 1500 s (whole minutes).
    sc = parse_scenario(
        {
            "sim": {"duration_s": 10.0},
            "aircraft": [
                {
                    "id": "u",
                    "kind": "uas",
                    "x_nm": 0.0,
                    "y_nm": 0.0,
                    "alt_ft": 30000.0,
                    "waypoints": [
                        {"x_nm": 30.0, "y_nm": 40.0, "alt_ft": 30000.0},
                        {"x_nm": 30.0, "y_nm": 0.0, "alt_ft": 30000.0},
                    ],
                }
            ],
        }
    )
    assert auto_duration_s(sc) == 1500.0
    exp = expand(parse_airspace_run({"pilots": "level0"}), 7)
    assert exp.duration_rule == "auto"
    assert exp.scenario.sim.duration_s == auto_duration_s(exp.scenario)
    assert 1800.0 < exp.scenario.sim.duration_s < 7200.0


def test_highest_uas_and_plot(tmp_path: Path) -> None:
    pos = np.array([[0.0, 0.0, 9000.0], [1e4, 0.0, 5000.0], [2e4, 0.0, 7000.0], [0, 1e4, 8e3]])
    kind = np.array([MANNED, UAS, UAS, UAS], dtype=np.int8)
    active = np.array([True, True, True, False])
    assert highest_uas(pos, kind, active) == 2  # UAS 3 is higher but has left
    assert highest_uas(pos, kind, np.array([True, False, False, False])) == 3  # none active
    assert highest_uas(pos, np.full(4, MANNED, np.int8), active) is None
    wps = np.repeat(pos[:, None, :] + 1e4, 2, axis=1)
    path = plot_airspace(
        tmp_path / "p.png", pos, kind, active, pos, wps, np.full(4, 2), (3e5, 1.5e5)
    )
    assert png_size(path) == (1200, 675)


def test_study_cli_quick(app: typer.Typer, tmp_path: Path) -> None:
    out = tmp_path / "study"
    args = ["study", "responsibility", "--quick", "--resolvers", "mvp", "--seeds", "0"]
    code, stdout, stderr = invoke(app, [*args, "--pilots", "level0", "-j", "1", "--out", str(out)])
    assert code == 0, stderr
    assert "3 runs: 0 already complete, 3 done, 0 failed" in stdout
    # one seed: no interval, so no verdict either way (4 claims + 4 per-encounter, x 2 verdicts)
    assert stdout.count("inconclusive") == 2 * len(ALL_CLAIMS)
    for name in ("summary.json", "responsibility_table.md", "fig21_los_manned_uas.png"):
        assert (out / name).is_file()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--modes", "manned,nobody"], "--modes: unknown 'nobody'"),
        (["--resolvers", "fasano,fasano"], "given twice"),
        (["--seeds", "3-1"], "empty range"),
        (["--backend", "spark"], "--backend 'spark'"),
        (["--duration-s", "0"], "duration_s"),
    ],
)
def test_study_cli_bad_input(
    app: typer.Typer, tmp_path: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "study"
    args = ["study", "responsibility", "--quick", "--pilots", "level0", "--out", str(out), *extra]
    code, _, stderr = invoke(app, args)
    assert code == 2 and stderr.startswith("error: ") and message in stderr
    assert not out.exists()


def test_study_cli_bad_set_exits_2_with_one_line(app: typer.Typer, tmp_path: Path) -> None:
    out = tmp_path / "study"
    for bad in ("saa.lookahead_s=-5", "mode=shared", "saa.lookahead_s=20,20", "nope"):
        code, stdout, stderr = invoke(
            app, ["study", "responsibility", "--quick", "--set", bad, "--out", str(out)]
        )
        assert code == 2, (bad, stdout, stderr)
        assert "--set" in stderr and len(stderr.strip().splitlines()) == 1, stderr
        assert not out.exists()
