"""``hasim run``: result files, summary content, determinism, --json, --force (DESIGN 9, 11)."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from hasim import __version__
from hasim.cli.main import main
from hasim.scenarios import apply_overrides, example_path, load_scenario, resolved_config_toml
from hasim.units import FT, NM

EXAMPLES = ("climbing", "crossing", "head_on", "overtaking")
FILES = ["config.toml", "summary.json", "trajectories.parquet"]


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run the CLI in-process: (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as info:
        main(args)
    out, err = capsys.readouterr()
    code = info.value.code
    return (0 if code is None else int(code)), out, err


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Every example run once with SAA (as shipped) and once with nobody avoiding."""
    root = tmp_path_factory.mktemp("runs")
    dirs: dict[str, Path] = {}
    for name in EXAMPLES:
        for variant in ("saa", "nosaa"):
            path = example_path(name)
            if variant == "nosaa":
                cfg = apply_overrides(load_scenario(path), {"saa.equipped": "none"})
                path = root / f"{name}_nosaa.toml"
                path.write_text(resolved_config_toml(cfg))
            out = root / f"{name}_{variant}"
            with pytest.raises(SystemExit) as info:
                main(["run", str(path), "--out", str(out)])
            assert info.value.code in (0, None)
            dirs[f"{name}_{variant}"] = out
    return dirs


@pytest.fixture
def short(tmp_path: Path) -> str:
    """The crossing example cut to 60 s: for tests of the CLI's mechanics, not physics."""
    cfg = apply_overrides(load_scenario(example_path("crossing")), {"sim.duration_s": 60.0})
    path = tmp_path / "short.toml"
    path.write_text(resolved_config_toml(cfg))
    return str(path)


def summary(out: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / "summary.json").read_text())
    return data


@pytest.mark.parametrize("name", EXAMPLES)
def test_run_writes_the_three_files(name: str, results: dict[str, Path]) -> None:
    out = results[f"{name}_saa"]
    assert sorted(p.name for p in out.iterdir()) == FILES
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]
    s = summary(out)
    assert s["scenario"] == name and s["hasim_version"] == __version__
    cfg = load_scenario(example_path(name))
    assert s["seed"] == cfg.sim.seed
    for key in ("los_events", "nmac_events", "los_events_manned_uas", "time_in_los_s"):
        assert isinstance(s[key], int | float), key
    (pair,) = s["pairs"]
    assert {pair["a"], pair["b"]} == {"uas1", "manned1"}
    assert pair["min_horizontal_nm"] >= 0 and pair["min_vertical_ft"] >= 0
    resolved = load_scenario(out / "config.toml")
    assert resolved == cfg  # the examples set record_every_s, so nothing else changes
    assert "lookahead_s = 120.0" in (out / "config.toml").read_text()
    table = pq.read_table(out / "trajectories.parquet")
    n_snap = int(cfg.sim.duration_s / 1.0) + 1
    assert table.num_rows == 2 * n_snap
    t = table.column("t_s").to_pylist()
    assert t[0] == 0.0 and t[-1] == cfg.sim.duration_s
    assert set(table.column("id").to_pylist()) == {"uas1", "manned1"}


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_conflict_without_saa(name: str, results: dict[str, Path]) -> None:
    """Nobody avoiding: the straight-line NMAC of each example happens, once."""
    bare = summary(results[f"{name}_nosaa"])
    assert bare["los_events"] == 1 and bare["nmac_events"] == 1
    assert bare["los_events_manned_uas"] == 1
    (p,) = bare["pairs"]
    assert p["min_horizontal_nm"] < 500 * FT / NM and p["min_vertical_ft"] < 100


SAA_RESOLVES = ["climbing", "crossing", "head_on", "overtaking"]


@pytest.mark.parametrize("name", SAA_RESOLVES)
def test_saa_keeps_separation_in_examples(name: str, results: dict[str, Path]) -> None:
    """With SAA1 (Fasano), as shipped: the first detection leaves room, so no LoS."""
    s = summary(results[f"{name}_saa"])
    assert s["nmac_events"] == 0
    assert s["los_events"] == 0


@pytest.mark.parametrize("run_id", [f"{n}_{v}" for n in EXAMPLES for v in ("saa", "nosaa")])
def test_summary_agrees_with_trajectories(run_id: str, results: dict[str, Path]) -> None:
    """Oracle from the recorded positions (every dt): LoS flags, LoS entries and the pair's
    minimum separations. A minimum between samples is at most |v_rel| dt / 2 below the
    sampled one (distance is |v_rel|-Lipschitz in time)."""
    out = results[run_id]
    t = pq.read_table(out / "trajectories.parquet").to_pydict()
    ids = np.array(t["id"])
    col = {k: np.array(t[k]) for k in ("x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps")}
    u, m = ids == "uas1", ids == "manned1"
    h = np.hypot(col["x_m"][u] - col["x_m"][m], col["y_m"][u] - col["y_m"][m])
    v = np.abs(col["z_m"][u] - col["z_m"][m])
    los = (h < 5 * NM) & (v < 1000 * FT)
    in_los = np.array(t["in_los"])
    assert np.array_equal(los, in_los[u]) and np.array_equal(los, in_los[m])
    entries = int(los[0]) + int(np.sum(los[1:] & ~los[:-1]))
    s = summary(out)
    assert s["los_events"] == entries
    (pair,) = s["pairs"]
    vh = np.hypot(col["vx_mps"][u] - col["vx_mps"][m], col["vy_mps"][u] - col["vy_mps"][m])
    vv = np.abs(col["vz_mps"][u] - col["vz_mps"][m])
    dt = 1.0
    h_nm, v_ft = float(h.min()) / NM, float(v.min()) / FT
    assert pair["min_horizontal_nm"] <= h_nm + 1e-6
    assert h_nm - pair["min_horizontal_nm"] <= float(vh.max()) * dt / 2 / NM + 1e-6
    assert pair["min_vertical_ft"] <= v_ft + 1e-6
    assert v_ft - pair["min_vertical_ft"] <= float(vv.max()) * dt / 2 / FT + 1e-6


def test_json_prints_the_summary(tmp_path: Path, short: str) -> None:
    """Through the real entry point: stdout is exactly summary.json."""
    out = tmp_path / "o"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hasim.cli.main",
            "run",
            short,
            "--out",
            str(out),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == summary(out)
    assert proc.stdout == (out / "summary.json").read_text()
    assert "Traceback" not in proc.stderr


def test_same_seed_same_bits(
    tmp_path: Path, short: str, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    scen = str(example_path("head_on"))
    for out in (a, b):
        assert run(["run", scen, "--out", str(out), "--seed", "11"], capsys)[0] == 0
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()
    assert (a / "config.toml").read_bytes() == (b / "config.toml").read_bytes()
    ta, tb = pq.read_table(a / "trajectories.parquet"), pq.read_table(b / "trajectories.parquet")
    assert ta.equals(tb)
    assert summary(a)["seed"] == 11
    assert tomllib.loads((a / "config.toml").read_text())["sim"]["seed"] == 11
    code, _, _ = run(["run", short, "--out", str(c), "--record-every-s", "5"], capsys)
    assert code == 0
    tc = pq.read_table(c / "trajectories.parquet")
    assert tc.num_rows == 2 * (60 // 5 + 1)
    assert tomllib.loads((c / "config.toml").read_text())["sim"]["record_every_s"] == 5.0


def test_force(tmp_path: Path, short: str, capsys: pytest.CaptureFixture[str]) -> None:
    scen = short
    out = tmp_path / "o"
    out.mkdir()  # an existing empty directory is fine
    assert run(["run", scen, "--out", str(out)], capsys)[0] == 0
    before = {f: (out / f).read_bytes() for f in FILES}
    code, stdout, err = run(["run", scen, "--out", str(out), "--seed", "5"], capsys)
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and "not empty (use --force" in err and "Traceback" not in err
    assert {f: (out / f).read_bytes() for f in FILES} == before  # untouched
    (out / "notes.txt").write_text("mine")
    code, _, _ = run(["run", scen, "--out", str(out), "--seed", "5", "--force"], capsys)
    assert code == 0
    assert summary(out)["seed"] == 5
    assert (out / "notes.txt").read_text() == "mine"  # --force replaces only our files
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILES, "notes.txt"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "short.toml"]  # no temporary
    afile = tmp_path / "file"
    afile.write_text("x")
    code, _, err = run(["run", scen, "--out", str(afile), "--force"], capsys)
    assert code == 2 and "not a directory" in err


def test_human_output(tmp_path: Path, short: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = run(["run", short, "-o", str(tmp_path / "o")], capsys)
    assert code == 0
    assert "crossing" in stdout and "LoS events" in stdout and "uas1 / manned1" in stdout


def test_atomic_write(tmp_path: Path) -> None:
    from hasim.io.atomic import atomic_write_bytes, atomic_write_text

    f = tmp_path / "a.txt"
    atomic_write_text(f, "one\n")
    atomic_write_text(f, "two é\n")
    assert f.read_bytes() == "two é\n".encode()
    atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin"]  # no temporaries
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask  # not mkstemp's 0o600


def test_atomic_dir(tmp_path: Path) -> None:
    from hasim.io.atomic import atomic_dir

    final = tmp_path / "deep" / "er" / "res"
    with pytest.raises(RuntimeError), atomic_dir(final) as tmp:
        (tmp / "x").write_text("partial")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []  # temp dir and the parents it made are gone
    with atomic_dir(final) as tmp:
        assert tmp.parent == final.parent and not final.exists()
        (tmp / "x").write_text("1")
        (tmp / "sub").mkdir()
        (tmp / "sub" / "y").write_text("1")
    assert (final / "x").read_text() == "1" and (final / "sub" / "y").read_text() == "1"
    with pytest.raises(FileExistsError), atomic_dir(final) as tmp:
        (tmp / "x").write_text("2")
    assert (final / "x").read_text() == "1"
    (final / "keep").write_text("k")
    with atomic_dir(final, overwrite=True) as tmp:
        (tmp / "x").write_text("2")
        (tmp / "sub").mkdir()
        (tmp / "sub" / "z").write_text("2")
    assert (final / "x").read_text() == "2" and (final / "keep").read_text() == "k"
    assert sorted(p.name for p in (final / "sub").iterdir()) == ["z"]  # subdir replaced whole
    assert sorted(p.name for p in final.parent.iterdir()) == ["res"]
    with pytest.raises(NotADirectoryError), atomic_dir(final / "x"):
        pass


def test_a_killed_runs_temporary_directory_is_removed_by_the_next(tmp_path: Path) -> None:
    """SIGKILL leaves ``.<name>.<pid>-<hex>.tmp``; the next run into the same place deletes
    it when that pid is gone, and keeps a live process's (a run in progress)."""
    import os
    import signal
    import subprocess
    import sys

    from hasim.io.atomic import atomic_dir

    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    dead = tmp_path / f".res.{proc.pid}-0123456789ab.tmp"
    live = tmp_path / f".res.{os.getpid()}-ba9876543210.tmp"
    other = tmp_path / ".other.1-00.tmp"  # another result's: not ours to judge
    for d in (dead, live, other):
        d.mkdir()
        (d / "partial").write_text("x")
    with atomic_dir(tmp_path / "res") as tmp:
        assert tmp.name.startswith(f".res.{os.getpid()}-")
        (tmp / "x").write_text("1")
    assert not dead.exists() and live.is_dir() and other.is_dir()
    assert (tmp_path / "res" / "x").read_text() == "1"


def test_check_can_create_leaves_nothing(tmp_path: Path) -> None:
    from hasim.io import UserError
    from hasim.io.atomic import check_can_create

    check_can_create(tmp_path / "a" / "b" / "c")
    assert list(tmp_path.iterdir()) == []  # probed, then removed with its parents
    (tmp_path / "f").write_text("x")
    with pytest.raises(UserError, match=r"^--out .*f/sub: cannot create a directory here"):
        check_can_create(tmp_path / "f" / "sub")
    check_can_create(tmp_path)  # an existing directory passes


def test_trajectories_carry_the_map_position_when_the_run_has_a_frame(tmp_path: Path) -> None:
    """lat_deg/lon_deg are the inverse of the frame's projection of x_m/y_m (projected
    back to 1e-6 m), alt_ft is z_m in feet; a frame-less run keeps the SI columns only."""
    import copy

    import pyarrow.parquet as pq

    from hasim.geometry.frames import latlon_to_local
    from hasim.runner.rundir import run_scenario
    from hasim.scenarios.tomlw import dumps
    from hasim.sim.recorder import GEO_SCHEMA, SCHEMA
    from hasim.units import FT
    from hostile import GOOD

    doc = copy.deepcopy(GOOD)
    doc["frame"] = {"lat0_deg": 46.5, "lon0_deg": 8.0}
    (tmp_path / "geo.toml").write_text(dumps(doc), encoding="utf-8")
    (tmp_path / "flat.toml").write_text(dumps(GOOD), encoding="utf-8")
    run_scenario(tmp_path / "geo.toml", tmp_path / "geo")
    run_scenario(tmp_path / "flat.toml", tmp_path / "flat")
    geo = pq.read_table(tmp_path / "geo" / "trajectories.parquet")
    flat = pq.read_table(tmp_path / "flat" / "trajectories.parquet")
    assert geo.schema.equals(GEO_SCHEMA) and flat.schema.equals(SCHEMA)
    assert geo.select(SCHEMA.names).equals(flat)  # the frame changes nothing else
    x, y = latlon_to_local(geo["lat_deg"].to_numpy(), geo["lon_deg"].to_numpy(), 46.5, 8.0)
    assert np.abs(x - geo["x_m"].to_numpy()).max() < 1e-6
    assert np.abs(y - geo["y_m"].to_numpy()).max() < 1e-6
    assert np.array_equal(geo["alt_ft"].to_numpy(), geo["z_m"].to_numpy() / FT)
    assert 46.4 < float(np.min(geo["lat_deg"].to_numpy())) < 46.6


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_export_to_traffic_layout_imports_back_to_the_run(
    suffix: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`hasim export` of a run with a frame, then `hasim import opensky` of that file at
    t = 30 s: every aircraft where the run had it then (1e-9 deg, 1e-6 ft), with its ground
    speed, true track and vertical rate."""
    import copy
    import datetime as dt

    import pyarrow.parquet as pq

    from hasim.scenarios.opensky import import_opensky
    from hasim.scenarios.tomlw import dumps
    from hasim.units import FPM, KT
    from hostile import GOOD, call

    doc = copy.deepcopy(GOOD)
    doc["frame"] = {"lat0_deg": 46.5, "lon0_deg": 8.0}
    doc["aircraft"][1]["vertical_rate_fpm"] = 800.0
    (tmp_path / "geo.toml").write_text(dumps(doc), encoding="utf-8")
    assert call(["run", "geo.toml", "-o", "run"], tmp_path, monkeypatch) == 0
    out = f"t{suffix}"
    argv = ["export", "run", "-o", out, "--start-utc", "2018-08-01T11:00:00Z"]
    assert call(argv, tmp_path, monkeypatch) == 0
    t0 = dt.datetime(2018, 8, 1, 11, tzinfo=dt.UTC).timestamp()
    cfg, _ = import_opensky(tmp_path / out, time_s=t0 + 30.0, centre_deg=(46.5, 8.0))
    traj = pq.read_table(tmp_path / "run" / "trajectories.parquet").to_pylist()
    at = {r["id"]: r for r in traj if r["t_s"] == 30.0}
    assert sorted(a.id for a in cfg.aircraft) == sorted(at)
    for a in cfg.aircraft:
        r = at[a.id]
        assert a.lat_deg == pytest.approx(r["lat_deg"], abs=1e-9)
        assert a.lon_deg == pytest.approx(r["lon_deg"], abs=1e-9)
        assert a.alt_ft == pytest.approx(r["alt_ft"], abs=1e-6)
        gs = float(np.hypot(r["vx_mps"], r["vy_mps"]))
        assert a.speed_kt is not None
        assert a.speed_kt * KT == pytest.approx(float(np.hypot(gs, r["vz_mps"])), rel=1e-9)
        assert a.vertical_rate_fpm * FPM == pytest.approx(r["vz_mps"], abs=1e-9)
        # the exported true track, turned back to the grid by the importer, is the run's
        # grid direction of flight
        grid = float(np.degrees(np.arctan2(r["vx_mps"], r["vy_mps"])))
        assert a.heading_deg is not None
        assert abs((a.heading_deg - grid + 180.0) % 360.0 - 180.0) < 1e-6


def test_export_refuses_a_run_without_a_frame(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from hasim.scenarios.tomlw import dumps
    from hostile import GOOD, call

    (tmp_path / "flat.toml").write_text(dumps(GOOD), encoding="utf-8")
    assert call(["run", "flat.toml", "-o", "run"], tmp_path, monkeypatch) == 0
    capsys.readouterr()
    assert call(["export", "run", "-o", "t.parquet"], tmp_path, monkeypatch) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no [frame]" in err[0]
    assert not (tmp_path / "t.parquet").exists()
