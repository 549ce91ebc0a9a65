"""DO-365 alerting in runs: ``hasim import daa`` then ``hasim run`` (issue 17 items 3, 5, 6).

H1 through the real CLI: the ownship's ``alert_level`` in trajectories.parquet is
DAIDALUS's in all 230 seconds, and daa.parquet's times to the three volumes, modified
tau, HMD, separation, TCPA and DCPA agree with DaidalusqAlerting-no_sum.csv to its
printed precision (1e-6); the summary's ``daa`` block counts what the CSV shows.
Recorded tracks are flown exactly (the file's positions at every sample); bad ``.daa``
files and track rows give one line and exit code 2.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from hasim.cli.main import main
from hasim.scenarios import parse_scenario
from hasim.scenarios.build import build_scenario
from hasim.scenarios.loader import ScenarioError
from hasim.sim.engine import simulate
from hasim.units import FT, NM
from test_wellclear import csv_column


def cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


@pytest.fixture
def oracle(shared_dir: Path) -> Path:
    return shared_dir / "oracles" / "daidalus"


@pytest.fixture
def h1_run(oracle: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    scen, run = tmp_path / "h1.toml", tmp_path / "run"
    assert cli(["import", "daa", str(oracle / "H1.daa"), "--out", str(scen)], capsys)[0] == 0
    assert cli(["run", str(scen), "--out", str(run)], capsys)[0] == 0
    return run


def column(path: Path, name: str) -> np.ndarray:
    return pq.read_table(path, columns=[name]).column(name).to_numpy(zero_copy_only=False)


def test_h1_alert_level_every_second(oracle: Path, h1_run: Path) -> None:
    traj = h1_run / "trajectories.parquet"
    own = column(traj, "id") == "Ownship"
    alert = column(traj, "alert_level")[own]
    gold = csv_column(oracle, "Alert Level").astype(np.int64)
    assert alert.size == 230 and np.array_equal(alert, gold)
    assert set(column(traj, "alert_level")[~own]) == {-1}  # the intruder is no DAA ownship


def test_h1_daa_table_matches_daidalus(oracle: Path, h1_run: Path) -> None:
    daa = h1_run / "daa.parquet"
    assert column(daa, "t_s").tolist() == list(range(230))
    assert set(column(daa, "ownship")) == {"Ownship"} and set(column(daa, "intruder")) == {
        "Intruder"
    }
    pairs = [
        ("time_to_volume_1_s", "Time to Volume of Alert(1)", 1.0),
        ("time_to_volume_2_s", "Time to Volume of Alert(2)", 1.0),
        ("time_to_volume_3_s", "Time to Volume of Alert(3)", 1.0),
        ("tau_mod_s", "Projected TAUMOD (WCV*)", 1.0),
        ("hmd_m", "Projected HMD", NM),
        ("horizontal_sep_m", "Horizontal Separation", NM),
        ("vertical_sep_m", "Vertical Separation", FT),
        ("tcpa_s", "Projected TCPA", 1.0),
        ("dcpa_m", "Projected DCPA", NM),
    ]
    for ours_name, gold_name, unit in pairs:
        ours = column(daa, ours_name) / unit
        gold = csv_column(oracle, gold_name)
        assert np.array_equal(np.isinf(ours), np.isinf(gold)), ours_name
        assert np.array_equal(np.isnan(ours), np.isnan(gold)), ours_name
        fin = np.isfinite(gold)
        assert np.abs(ours[fin] - gold[fin]).max() < 1e-6, ours_name
    assert np.array_equal(
        column(daa, "lowc"), csv_column(oracle, "Time to Volume of Alert(2)") == 0
    )


def test_h1_summary_counts_the_alerts(h1_run: Path) -> None:
    summary = json.loads((h1_run / "summary.json").read_text())
    (own,) = summary["daa"]["ownships"]
    assert summary["daa"]["alerting"] == "DO_365B_no_SUM" and own["id"] == "Ownship"
    assert own["seconds_at_level"] == {"0": 136.0, "1": 0.0, "2": 30.0, "3": 64.0}
    assert own["first_alert_s"] == {"1": 112.0, "2": 112.0, "3": 142.0} and own["max_alert"] == 3
    assert own["lowc_s"] == 39.0 and own["lowc_events"] == 1 and own["first_lowc_s"] == 165.0
    assert own["alert_lead_s"] == 53.0  # corrective alert 53 s before losing well clear
    # severity: the closest horizontal approach while in LoWC is DAIDALUS's at t = 200 s
    assert abs(own["lowc_min_horizontal_m"] / NM - 0.145264) < 1e-6
    assert own["lowc_min_vertical_m"] == 0.0


def test_recorded_tracks_are_flown_exactly(oracle: Path, tmp_path: Path, capsys: Any) -> None:
    """C1 (a crossing in lat/lon): every aircraft is at its file position at every sample."""
    from hasim.scenarios.daa_file import import_daa

    cfg, rep = import_daa(oracle / "C1_0_120.daa")
    assert rep.imported == rep.aircraft_in_source == ["Ownship", "Intruder"] and cfg.daa is not None
    run = tmp_path / "c1"
    scen = tmp_path / "c1.toml"
    assert cli(["import", "daa", str(oracle / "C1_0_120.daa"), "--out", str(scen)], capsys)[0] == 0
    assert cli(["run", str(scen), "--out", str(run)], capsys)[0] == 0
    traj = run / "trajectories.parquet"
    ids, t = column(traj, "id"), column(traj, "t_s")
    for ac in cfg.aircraft:
        assert ac.track is not None
        rows = np.array(ac.track)
        mine = ids == ac.id
        assert np.array_equal(t[mine], rows[: mine.sum(), 0])
        assert np.abs(column(traj, "lat_deg")[mine] - rows[: mine.sum(), 1]).max() < 1e-9
        assert np.abs(column(traj, "lon_deg")[mine] - rows[: mine.sum(), 2]).max() < 1e-9
        assert np.abs(column(traj, "alt_ft")[mine] - rows[: mine.sum(), 3]).max() < 1e-6


def test_a_track_is_open_loop_among_resolving_traffic() -> None:
    """A UAS against a recorded-track intruder head-on: without SAA the UAS is alerted
    (corrective, then warning) and flies on; with SAA it turns away, and is never
    alerted (its 6.5 nm zone keeps it far from the DAA volume); either way the intruder
    keeps its track exactly (open loop: no SAA, no envelope)."""
    track = [[float(t), 0.0, 0.2 - t * 1e-4, 20000.0, -360.0, 0.0, 0.0] for t in range(0, 301, 10)]
    data: dict[str, Any] = {
        "name": "tr",
        "sim": {"duration_s": 300.0},
        "frame": {"lat0_deg": 0.0, "lon0_deg": 0.0},
        "daa": {"projection": "local"},
        "aircraft": [
            {"id": "U", "kind": "uas", "lat_deg": 0.0, "lon_deg": -0.2, "alt_ft": 20000.0,
             "speed_kt": 340.0, "waypoints": [{"lat_deg": 0.0, "lon_deg": 0.5, "alt_ft": 20000.0}]},
            {"id": "T", "kind": "manned", "lat_deg": 0.0, "lon_deg": 0.2, "alt_ft": 20000.0,
             "speed_kt": 360.0, "track": track},
        ],
    }  # fmt: skip
    out = {}
    for equipped in ("none", "uas"):
        data["saa"] = {"equipped": equipped}
        built = build_scenario(parse_scenario(data))
        rng = np.random.default_rng(0)
        res = simulate(built.state, built.plan, built.params, built.pilots, rng)
        tracks = built.plan.tracks
        assert tracks is not None and res.daa is not None
        # t = 300 s is the last sample: the intruder is exactly there
        assert np.abs(res.final_state.pos[0, 1] - tracks.pos[0, 1, -1]).max() < 1e-9
        out[equipped] = (res.daa.first_at[0, 0], res.final_state.pos[0, 0])
    first, pos = out["none"]
    assert first[1] < first[2] and abs(pos[1]) < 1.0  # corrective then warning; straight on
    first, pos = out["uas"]
    assert np.isnan(first).all() and abs(pos[1]) > 1000.0  # resolved sideways, no alert


HEAD = "NAME, lat, lon, alt, vx, vy, vz, time\n"
UNITS = "unitless, [deg], [deg], [ft], [knot], [knot], [fpm], [s]\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("NAME lat lon alt\nunitless [deg] [deg] [ft]\nA 1 2 3\n",
         "missing column(s) time, vx, vy, vz"),
        (HEAD + UNITS.replace("[ft]", "[furlong]") + "A,1,2,3,4,5,6,0\n",
         "column alt: unit [furlong] not supported"),
        (HEAD + UNITS + "A,1,2,x,4,5,6,0\n", ":3: a value is not a number"),
        (HEAD + UNITS + "A,1,2,3,4,5,6,0\nA,1,2,3,4,5,6,1\n",
         "needs an ownship and at least one intruder"),
        (HEAD.replace("lat, lon, alt", "sx, sy, sz") + UNITS + "A,1,2,3,4,5,6,0\n",
         "lat/lon only"),
        (HEAD + UNITS + "A,1,2,3,4,5,6\n", ":3: 7 values for 8 columns"),
    ],
)  # fmt: skip
def test_bad_daa_files_exit_2(
    text: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "bad.daa"
    src.write_text(text)
    code, _, err = cli(["import", "daa", str(src), "--out", str(tmp_path / "s.toml")], capsys)
    assert code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "s.toml").exists()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda tr: tr[:1], "needs at least 2 rows"),
        (lambda tr: [[-1.0, *tr[0][1:]], *tr[1:]], "row 0: t_s must be >= 0"),
        (lambda tr: [tr[1], tr[0], *tr[2:]], "row 1: t_s 0 is not after"),
        (lambda tr: [tr[0], [0.0, *tr[1][1:]], *tr[2:]], "row 1: t_s 0 is not after"),
        (lambda tr: [[*tr[0][:1], 0.5, *tr[0][2:]], *tr[1:]], "row 0 must be the start"),
        (lambda tr: [tr[0], [*tr[1][:6]], *tr[2:]], "row 1: 6 values, need 7"),
    ],
)
def test_bad_track_rows_are_named(oracle: Path, edit: Any, message: str) -> None:
    from hasim.scenarios.daa_file import import_daa

    cfg, _ = import_daa(oracle / "H1.daa")
    data = cfg.model_dump(mode="json", exclude_none=True)
    data["aircraft"][1]["track"] = edit(data["aircraft"][1]["track"])
    with pytest.raises(ScenarioError, match=r"aircraft\[1\]\.track") as info:
        parse_scenario(data)
    assert message in str(info.value)


def test_daa_run_is_deterministic(oracle: Path, h1_run: Path, tmp_path: Path, capsys: Any) -> None:
    again = tmp_path / "again"
    shutil.copy(h1_run / "config.toml", tmp_path / "cfg.toml")
    assert cli(["run", str(tmp_path / "cfg.toml"), "--out", str(again)], capsys)[0] == 0
    for name in ("daa.parquet", "daa_bands.parquet", "trajectories.parquet"):  # same bits
        assert (again / name).read_bytes() == (h1_run / name).read_bytes()


def test_airspace_runs_report_daa_figures_and_batch_equals_one_by_one() -> None:
    """``daa.alerting`` on an airspace run (the responsibility study's run kind): the
    DO-365 figures and per-UAS block appear, the same bits batched or one by one; with
    nobody resolving (level-0 stand-ins, mode "manned": the UAS do not avoid) over the
    run, the counts are consistent (LoWC needs an alert at most as often as it occurs)."""
    from hasim.studies.airspace.batch import simulate_airspace_batch
    from hasim.studies.airspace.run import parse_airspace_run, simulate_airspace
    from hasim.studies.airspace.summary import DAA_FIGURES

    cfg = parse_airspace_run(
        {"mode": "manned", "pilots": "level0", "duration_s": 300.0,
         "daa": {"alerting": "DO_365B_no_SUM"}}
    )  # fmt: skip
    batch = simulate_airspace_batch(cfg, [5, 6])
    for seed, b in zip((5, 6), batch, strict=True):
        one = simulate_airspace(cfg, seed).summary
        b.pop("timings"), one.pop("timings")
        assert b == one
        assert set(DAA_FIGURES) <= set(b) and len(b["daa"]["ownships"]) == b["n_uas"] == 3
        for o in b["daa"]["ownships"]:
            assert sum(o["seconds_at_level"].values()) <= 301.0
            assert o["lowc_events"] <= o["lowc_s"] and (o["lowc_s"] == 0) == (o["lowc_events"] == 0)
    plain = parse_airspace_run({"mode": "manned", "pilots": "level0", "duration_s": 300.0})
    assert not any(k.startswith("daa") for k in simulate_airspace(plain, 5).summary)


def test_opensky_history_replays_real_traffic_as_tracks(shared_dir: Path, tmp_path: Path) -> None:
    """``hasim import opensky --history``: 90 of 93 aircraft (3 with one report) fly their
    reports open loop; each is where OpenSky saw it at every report (1e-9 deg), inactive
    before its first report and after its last; a UAS added with [daa] is alerted against
    this traffic (figures present)."""
    from hasim.scenarios.opensky_history import import_opensky_history

    src = shared_dir / "data" / "opensky" / "swiss_2018-08-01_1125-1155_opensky.csv"
    cfg, rep = import_opensky_history(src)
    assert len(rep.imported) == 90 and sum(len(v) for v in rep.excluded.values()) == 3
    data = cfg.model_dump(mode="json", exclude_none=True)
    data["sim"]["duration_s"] = 600.0
    data["sim"]["record_every_s"] = 10.0
    data["daa"] = {"alerting": "DO_365B_no_SUM", "table": False}
    data["saa"] = {"equipped": "none"}
    lat0, lon0 = data["frame"]["lat0_deg"], data["frame"]["lon0_deg"]
    goal = {"lat_deg": lat0, "lon_deg": lon0 + 1.5, "alt_ft": 36000.0}
    data["aircraft"].append(
        {"id": "UAS1", "kind": "uas", "lat_deg": lat0, "lon_deg": lon0 - 1.5, "alt_ft": 36000.0,
         "speed_kt": 340.0, "waypoints": [goal]}
    )  # fmt: skip
    scen = parse_scenario(data)
    from hasim.runner.rundir import run_scenario
    from hasim.scenarios.tomlw import resolved_config_toml

    path = tmp_path / "h.toml"
    path.write_text(resolved_config_toml(scen))
    summary = run_scenario(path, tmp_path / "run")
    traj = tmp_path / "run" / "trajectories.parquet"
    ids, t, act = column(traj, "id"), column(traj, "t_s"), column(traj, "active")
    lat, lon = column(traj, "lat_deg"), column(traj, "lon_deg")
    checked = 0
    for ac in scen.aircraft:
        if ac.track is None:
            continue
        rows = np.array(ac.track)
        mine = ids == ac.id
        if rows[0, 0] > 600.0:  # enters after the run's end
            assert not act[mine].any()
            continue
        rows = rows[rows[:, 0] <= 600.0]
        at = {float(x): k for k, x in zip(np.flatnonzero(mine), t[mine], strict=True)}
        for r in rows:
            k = at[float(r[0])]  # reports are 10 s apart in whole seconds: recorded instants
            if act[k]:
                assert abs(lat[k] - r[1]) < 1e-9 and abs(lon[k] - r[2]) < 1e-9
                checked += 1
        before = mine & (t < rows[0, 0])
        assert not act[before].any()  # not yet in the airspace
    assert checked > 1500
    assert summary["daa"]["ownships"][0]["id"] == "UAS1"


PHASE_I_LEVELS = [
    {"dthr_nm": 0.66, "zthr_ft": 700.0, "tthr_s": 35.0, "alerting_time_s": 55.0,
     "early_alerting_time_s": 75.0, "region": "NONE"},
    {"dthr_nm": 0.66, "zthr_ft": 450.0, "tthr_s": 35.0, "alerting_time_s": 55.0,
     "early_alerting_time_s": 75.0, "region": "MID"},
    {"dthr_nm": 0.66, "zthr_ft": 450.0, "tthr_s": 35.0, "alerting_time_s": 25.0,
     "early_alerting_time_s": 55.0, "region": "NEAR"},
]  # fmt: skip


def test_a_custom_alerter_in_toml(oracle: Path) -> None:
    """``alerting = "custom"`` with DO-365B Phase I's levels written out is the preset
    (same alerting parameters, same H1 alert levels); a stricter M of N (3 of 4) raises
    each level one second later; bad tables are named."""
    from hasim.saa.alerting import DO_365B_NO_SUM
    from hasim.scenarios.daa_file import import_daa

    cfg, _ = import_daa(oracle / "H1.daa")
    data = cfg.model_dump(mode="json", exclude_none=True)
    data["daa"] = {"alerting": "custom", "projection": "daidalus", "levels": PHASE_I_LEVELS}

    def levels(d: dict[str, Any]) -> np.ndarray:
        built = build_scenario(parse_scenario(d))
        assert built.params.daa is not None
        res = simulate(
            built.state, built.plan, built.params, built.pilots, np.random.default_rng(0)
        )
        assert res.final_state.alert is not None and res.daa is not None
        return np.asarray(res.daa.table()["alert_level"])

    built = build_scenario(parse_scenario(data))
    assert built.params.daa is not None
    custom = built.params.daa.alerting
    assert custom.alerter.levels == DO_365B_NO_SUM.alerter.levels
    assert (custom.lookahead_s, custom.m, custom.n) == (180.0, 2, 4)
    gold = csv_column(oracle, "Alert Level").astype(np.int64)
    assert np.array_equal(levels(data), gold)
    strict = levels({**data, "daa": {**data["daa"], "m": 3}})
    assert np.flatnonzero(strict == 2)[0] == np.flatnonzero(gold == 2)[0] + 1
    for bad, field in (
        ({"alerting": "DO_365B_no_SUM", "levels": PHASE_I_LEVELS}, "daa.levels"),
        ({"alerting": "custom"}, "daa.levels"),
        ({"alerting": "custom", "levels": PHASE_I_LEVELS, "m": 5}, "daa.n"),
        ({"alerting": "custom", "levels": [{**PHASE_I_LEVELS[0], "early_alerting_time_s": 10.0}]},
         "early_alerting_time_s"),
    ):  # fmt: skip
        with pytest.raises(ScenarioError, match=field):
            parse_scenario({**data, "daa": bad})


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["import", "daa", "missing.daa"], "file not found"),
        (["import", "opensky", "OPENSKY", "--until", "1533123000"], "--until goes with --history"),
        (["import", "opensky", "OPENSKY", "--history", "--time", "1533124000", "--until",
          "1533123000"], "is empty"),
        (["import", "opensky", "OPENSKY", "--history", "--until", "-5"], "--until"),
    ],
)  # fmt: skip
def test_bad_import_flags_exit_2(
    args: list[str], message: str, shared_dir: Path, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    src = shared_dir / "data" / "opensky" / "swiss_2018-08-01_1125-1155_opensky.csv"
    argv = [str(src) if a == "OPENSKY" else str(tmp_path / a) if a.endswith(".daa") else a
            for a in args]  # fmt: skip
    out = tmp_path / "s.toml"
    code, _, err = cli([*argv, "--out", str(out)], capsys)
    assert code == 2 and message in err and err.count("\n") == 1 and not out.exists()


def test_ownships_all_measures_well_clear_between_manned_aircraft() -> None:
    """``ownships = "all"``: every aircraft monitors; three level-0 aircraft fly straight
    lines, so the seconds each spends in loss of DAA well clear are the sampled instants
    where the DO-365 volume (corrective level) holds for it and some other aircraft on
    those lines (an independent count with hasim.geometry.wellclear.wcv)."""
    from hasim.geometry.wellclear import wcv
    from hasim.saa.alerting import DO_365B_NO_SUM

    data = {
        "name": "wc", "sim": {"duration_s": 300.0},
        "daa": {"ownships": "all", "table": False},
        "aircraft": [
            {"id": "A", "kind": "manned", "x_nm": -20.0, "y_nm": 0.0, "alt_ft": 20000.0,
             "speed_kt": 300.0, "destination": {"x_nm": 60.0, "y_nm": 0.0, "alt_ft": 20000.0}},
            {"id": "B", "kind": "manned", "x_nm": 20.0, "y_nm": 0.3, "alt_ft": 20200.0,
             "speed_kt": 320.0, "destination": {"x_nm": -60.0, "y_nm": 0.3, "alt_ft": 20200.0}},
            {"id": "C", "kind": "manned", "x_nm": 0.0, "y_nm": -25.0, "alt_ft": 19700.0,
             "speed_kt": 280.0, "destination": {"x_nm": 0.0, "y_nm": 60.0, "alt_ft": 19700.0}},
        ],
    }  # fmt: skip
    built = build_scenario(parse_scenario(data))
    res = simulate(built.state, built.plan, built.params, built.pilots, np.random.default_rng(0))
    assert res.daa is not None
    p0, v0 = built.state.pos[0], built.state.vel[0]
    vol = DO_365B_NO_SUM.alerter.levels[1].volume
    t = np.arange(0.0, 301.0)[:, None, None]
    pos = p0[None] + t * v0[None]  # (T, 3, 3): straight lines
    expect = np.zeros(3)
    for i in range(3):
        hit = np.zeros(t.shape[0], bool)
        for j in range(3):
            if j != i:
                hit |= wcv(
                    pos[:, j] - pos[:, i], np.broadcast_to(v0[j] - v0[i], (t.shape[0], 3)), vol
                )
        expect[i] = hit.sum()
    assert expect.max() > 0  # A and B meet head-on
    assert np.allclose(res.final_state.pos[0], pos[-1], atol=1e-6)  # they did fly straight
    assert np.array_equal(res.daa.lowc_s[0], expect)
    assert res.daa.lowc_s[0, 0] == res.daa.lowc_s[0, 1] > 0  # the pair's two views agree


def test_encounter_study_measures_loss_of_well_clear() -> None:
    """``well_clear``: each case gains ``lowc`` (DO-365 DAA well clear lost at some
    instant). For L0vL0 both aircraft fly their straight lines, so it is the instants
    where the corrective volume holds between the lines while both fly (an independent
    count); an avoiding level-1 pilot loses well clear far less often."""
    from hasim.geometry.wellclear import wcv
    from hasim.saa.alerting import DO_365B_NO_SUM
    from hasim.scenarios.encounters import generate_encounters
    from hasim.studies.encounters.study import run_case

    enc = generate_encounters(400, np.random.default_rng(5))
    duration = 300.0
    out = run_case(enc, 10.0, "L0vL0", duration, 5, well_clear=True)
    assert out.lowc is not None and out.lowc.shape == (400,)
    p0, v0 = enc.state.pos, enc.state.vel  # (W, 2, 3)
    leg = enc.plan.final_target()[..., :2] - enc.plan.start[..., :2]
    t_end = np.linalg.norm(leg, axis=-1) / np.hypot(v0[..., 0], v0[..., 1])  # (W, 2)
    t = np.arange(0.0, duration + 1.0)
    rel = (p0[:, 1] - p0[:, 0])[:, None] + t[None, :, None] * (v0[:, 1] - v0[:, 0])[:, None]
    inside = wcv(rel, np.broadcast_to((v0[:, 1] - v0[:, 0])[:, None], rel.shape),
                 DO_365B_NO_SUM.alerter.levels[1].volume)  # fmt: skip
    flying = t[None, :] < t_end.min(axis=1)[:, None]
    expect = (inside & flying).any(axis=1)
    assert expect.sum() > 10 and np.array_equal(out.lowc, expect)
    assert out.los.all()  # every random encounter is a conflict at 5 nm
    avoid = run_case(enc, 10.0, "L1vL0", duration, 5, well_clear=True)
    assert avoid.lowc is not None and avoid.lowc.sum() < out.lowc.sum() / 2
    assert run_case(enc, 10.0, "L0vL0", duration, 5).lowc is None  # off by default


def test_encounters_cli_well_clear_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["encounters", "--n", "60", "--horizons", "10", "--pairings", "L0vL0,L1vL0"]
    code, out, _ = cli([*args, "--well-clear", "--out", str(tmp_path / "wc")], capsys)
    assert code == 0 and "LoWC" in out
    res = json.loads((tmp_path / "wc" / "summary.json").read_text())["results"]["10"]
    for row in res.values():
        assert 0.0 <= row["lowc_rate"] <= 1.0 and row["lowc_count"] == round(row["lowc_rate"] * 60)
    assert cli([*args, "--out", str(tmp_path / "plain")], capsys)[0] == 0
    plain = json.loads((tmp_path / "plain" / "summary.json").read_text())["results"]["10"]
    assert all("lowc_rate" not in row for row in plain.values())
    for p in ("L0vL0", "L1vL0"):  # the option changes nothing else
        assert {k: v for k, v in res[p].items() if not k.startswith("lowc")} == plain[p]
