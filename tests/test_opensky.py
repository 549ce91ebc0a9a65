"""OpenSky state-vector import: the real Swiss sample, hygiene, malformed files (DESIGN 8.3)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from hasim.cli import main as cli_main
from hasim.cli.importer import register
from hasim.geometry.frames import EARTH_MEAN_RADIUS_M, great_circle_destination, latlon_to_local
from hasim.io import UserError
from hasim.scenarios import build_scenario, load_scenario
from hasim.scenarios.opensky import import_opensky
from hasim.scenarios.statevectors import REQUIRED_COLUMNS
from hasim.units import FPM, FT, KT, NM

if not any(g.name == "import" for g in cli_main.app.registered_groups):
    register(cli_main.app)  # until hasim.cli.main registers it itself

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "opensky"
SNAPSHOT = DATA / "swiss_snapshot_opensky.csv"
HALF_HOUR = DATA / "swiss_2018-08-01_1125-1155_opensky.csv"
HEADER = "time,icao24,callsign,lat,lon,baroaltitude,velocity,heading,vertrate,onground"
GOOD = [
    "1533123640,aaaaa1,AAA1,46.8,8.3,10363.2,246.7,323.9,0.0,False",
    "1533123640,aaaaa2,BBB2,46.7,7.7,11277.6,246.2,70.0,0.0,False",
    "1533123640,aaaaa3,CCC3,46.4,7.5,10965.1,249.8,16.3,-2.0,False",
]

needs_data = pytest.mark.skipif(not SNAPSHOT.is_file(), reason="shared/data/opensky not present")


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def write(tmp: Path, lines: list[str], name: str = "s.csv") -> Path:
    p = tmp / name
    p.write_text("\n".join(lines) + ("\n" if lines else ""))
    return p


def cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        cli_main.main(args)
    out, err = capsys.readouterr()
    return (0 if info.value.code is None else int(info.value.code)), out, err


@needs_data
def test_snapshot_all_47_imported_and_the_impossible_vertical_rate_reported() -> None:
    cfg, rep = import_opensky(SNAPSHOT)
    src = rows(SNAPSHOT)
    assert len(src) == 47
    assert len(rep.aircraft_in_source) == 47 and rep.excluded == {}
    assert sorted(a.id for a in cfg.aircraft) == sorted(r["callsign"].strip() for r in src)
    assert all(a.kind == "manned" and a.pilot == "level0" for a in cfg.aircraft)
    # HFY312P reports -83.88096 m/s = -16512 ft/min: clipped to -6000 ft/min and reported.
    (what, clipped), *_ = rep.clipped.items()
    assert "vertical rate" in what and list(clipped) == ["HFY312P"]
    assert clipped["HFY312P"] == pytest.approx(-83.88096 / FPM, rel=1e-12)
    hfy = next(a for a in cfg.aircraft if a.id == "HFY312P")
    assert hfy.vertical_rate_fpm == pytest.approx(-6000.0, rel=1e-12)
    assert "HFY312P" in "\n".join(rep.summary_lines())
    others = [a for a in cfg.aircraft if a.id != "HFY312P"]
    by_id = {r["callsign"].strip(): r for r in src}
    for a in others:  # unclipped: altitude, ground speed and vertical rate as reported
        r = by_id[a.id]
        assert a.alt_ft == pytest.approx(float(r["baroaltitude"]) / FT, rel=1e-12, abs=1e-9)
        gs, vz = float(r["velocity"]), float(r["vertrate"])
        assert a.speed_kt == pytest.approx(math.hypot(gs, vz) / KT, rel=1e-12)  # 3-D
        assert a.vertical_rate_fpm == pytest.approx(float(r["vertrate"]) / FPM, abs=1e-9)


def haversine_xy(lat: float, lon: float, lat0: float, lon0: float) -> tuple[float, float, float]:
    """Hand computation: great-circle distance and initial bearing from the centre."""
    p1, p2 = math.radians(lat0), math.radians(lat)
    dl = math.radians(lon - lon0)
    a = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    d = 2 * EARTH_MEAN_RADIUS_M * math.asin(math.sqrt(a))
    b = math.atan2(
        math.sin(dl) * math.cos(p2),
        math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl),
    )
    return d * math.sin(b), d * math.cos(b), d


@needs_data
@pytest.mark.parametrize("ident", ["ROT382W", "AMC101", "THY12", "VLG62VE"])
def test_positions_land_where_the_projection_puts_them(ident: str) -> None:
    cfg, rep = import_opensky(SNAPSHOT)
    src = rows(SNAPSHOT)
    lat = np.array([float(r["lat"]) for r in src])
    lon = np.array([float(r["lon"]) for r in src])
    lat0 = float(np.mean(lat))  # default centre: mean latitude, circular-mean longitude
    lon0 = math.degrees(
        math.atan2(np.mean(np.sin(np.radians(lon))), np.mean(np.cos(np.radians(lon))))
    )
    assert (rep.centre_lat_deg, rep.centre_lon_deg) == pytest.approx((lat0, lon0), abs=1e-12)
    r = next(r for r in src if r["callsign"].strip() == ident)
    x, y, d = haversine_xy(float(r["lat"]), float(r["lon"]), lat0, lon0)
    built = build_scenario(cfg)
    k = built.ids.index(ident)
    pos = built.state.pos[0, k]
    assert d > 30e3  # far enough from the centre for the check to mean something
    assert math.hypot(pos[0] - x, pos[1] - y) <= 1e-6 * d
    assert pos[2] == pytest.approx(float(r["baroaltitude"]), rel=1e-12)
    # Heading: moving 1 km along the true track moves the projection along the grid heading.
    la1, lo1 = great_circle_destination(
        float(r["lat"]), float(r["lon"]), math.radians(float(r["heading"])), 1000.0
    )
    x1, y1 = latlon_to_local(la1, lo1, lat0, lon0)
    assert math.atan2(float(x1) - pos[0], float(y1) - pos[1]) == pytest.approx(
        built.state.psi[0, k], abs=1e-4
    )


@needs_data
def test_destinations_lie_50_nm_past_the_box_edge_on_the_track() -> None:
    cfg, _ = import_opensky(SNAPSHOT)
    built = build_scenario(cfg)
    hx, hy = 300e3, 150e3
    for k in range(len(built.ids)):
        p, psi = built.state.pos[0, k], built.state.psi[0, k]
        dest = built.plan.waypoints[0, k, 0]
        u = np.array([math.sin(psi), math.cos(psi)])
        t_exit = min(
            ((hx if u[0] > 0 else -hx) - p[0]) / u[0] if u[0] else math.inf,
            ((hy if u[1] > 0 else -hy) - p[1]) / u[1] if u[1] else math.inf,
        )
        assert dest[:2] == pytest.approx(p[:2] + (t_exit + 50 * NM) * u, abs=1e-6)


@needs_data
def test_half_hour_file_at_a_chosen_time_matches_the_snapshot() -> None:
    snap, _ = import_opensky(SNAPSHOT)
    cfg, rep = import_opensky(HALF_HOUR, time_s=1533123640.0)
    assert rep.time_s == 1533123640.0
    assert len(rep.aircraft_in_source) == 93
    imported, excluded = set(rep.imported), {i for v in rep.excluded.values() for i in v}
    assert imported.isdisjoint(excluded) and imported | excluded == set(rep.aircraft_in_source)
    assert sorted(a.id for a in cfg.aircraft) == sorted(a.id for a in snap.aircraft)
    ref = {a.id: a for a in snap.aircraft}
    for a in cfg.aircraft:  # the half-hour file rounds lat/lon to 1e-6 deg
        b = ref[a.id]
        assert (a.lat_deg, a.lon_deg) == pytest.approx((b.lat_deg, b.lon_deg), abs=6e-7)
        assert a.alt_ft == pytest.approx(b.alt_ft, abs=0.5)
    stale = next(v for k, v in rep.excluded.items() if k.startswith("stale"))
    assert len(stale) == 24 and all(int(age.split()[0]) > 60 for age in stale.values())
    assert len(rep.excluded["first report after the import time"]) == 22


@needs_data
def test_half_hour_file_default_time_is_the_latest_and_low_speed_is_clipped() -> None:
    cfg, rep = import_opensky(HALF_HOUR)
    assert rep.time_s == 1533124490.0
    assert len(rep.imported) + sum(len(v) for v in rep.excluded.values()) == 93
    (what, clipped), *_ = rep.clipped.items()
    # the 3-D speed of 135.52 kt ground speed and its vertical rate, sqrt(gs^2 + vz^2)
    assert "speed" in what and clipped["VLG64MN"] == pytest.approx(135.53822568, rel=1e-8)
    assert next(a for a in cfg.aircraft if a.id == "VLG64MN").speed_kt == 150.0


def test_hygiene_counts_without_errors(tmp_path: Path) -> None:
    lines = [
        HEADER,
        *GOOD,
        GOOD[0],  # exact duplicate row
        GOOD[0],
        "1533123600,aaaaa1,AAA1,46.7,8.2,10363.2,246.7,323.9,0.0,False",  # older report of AAA1
        "1533123640,bbbbb1,GND1,46.5,8.0,400.0,5.0,10.0,0.0,True",  # on ground
        "1533123640,bbbbb2,NOV,46.5,8.1,10000.0,,10.0,0.0,False",  # velocity missing
        "1533123640,bbbbb3,,46.5,8.2,10000.0,200.0,10.0,,False",  # no callsign, vertrate missing
        "1533123640,bbbbb4,AAA1,46.6,8.2,16000.0,200.0,10.0,0.0,",  # dup callsign, alt high
        "1533123640,bbbbb5,FAST,46.6,8.4,10000.0,300.0,10.0,40.0,False",  # 600 kt, +7874 ft/min
        "1533123640,bbbbb6,FAR,50.0,8.4,10000.0,200.0,10.0,0.0,False",  # 350 km north
        "1533123630,bbbbb7,OLD,46.6,8.4,10000.0,200.0,10.0,0.0,False",  # 10 s old: kept
        "1533123500,bbbbb8,STALE,46.6,8.4,10000.0,200.0,10.0,0.0,False",  # 140 s old
        ",bbbbb9,NOTIME,46.6,8.4,10000.0,200.0,10.0,0.0,False",  # no time
        "1533123640,,NOICAO,46.6,8.4,10000.0,200.0,10.0,0.0,False",  # no icao24: row unusable
    ]
    cfg, rep = import_opensky(write(tmp_path, lines))
    ids = set(rep.aircraft_in_source)
    assert ids == {
        "AAA1_aaaaa1",
        "BBB2",
        "CCC3",
        "GND1",
        "NOV",
        "bbbbb3",
        "AAA1_bbbbb4",
        "FAST",
        "FAR",
        "OLD",
        "STALE",
        "NOTIME",
    }
    assert rep.renamed == {"aaaaa1": "AAA1_aaaaa1", "bbbbb4": "AAA1_bbbbb4"}
    assert rep.rows["exact duplicate rows dropped"] == 2
    assert rep.rows["rows without icao24 or time (unusable)"] == 2
    assert rep.excluded["no report has a time"] == {"NOTIME": None}
    assert rep.excluded["on ground"] == {"GND1": None}
    assert rep.excluded["missing fields"] == {"NOV": "velocity"}
    assert list(rep.excluded["outside the box"]) == ["FAR"]
    assert list(next(v for k, v in rep.excluded.items() if k.startswith("stale"))) == ["STALE"]
    assert set(rep.imported) == {
        "AAA1_aaaaa1",
        "BBB2",
        "CCC3",
        "bbbbb3",
        "AAA1_bbbbb4",
        "FAST",
        "OLD",
    }
    assert rep.filled == {
        "vertrate missing: set to 0": ["bbbbb3"],
        "onground missing: taken as airborne": ["AAA1_bbbbb4"],
    }
    clip = {k.split(" to ")[0]: v for k, v in rep.clipped.items()}
    assert clip["altitude"] == {"AAA1_bbbbb4": pytest.approx(16000.0 / FT)}
    assert clip["speed"] == {"FAST": pytest.approx(math.hypot(300.0, 40.0) / KT)}
    assert clip["vertical rate"] == {"FAST": pytest.approx(40.0 / FPM)}
    ac = {a.id: a for a in cfg.aircraft}
    assert ac["AAA1_aaaaa1"].lat_deg == 46.8  # the latest report, not the older one
    assert ac["AAA1_bbbbb4"].alt_ft == 45000.0 and ac["FAST"].speed_kt == 550.0
    assert ac["FAST"].vertical_rate_fpm == pytest.approx(6000.0)
    assert ac["bbbbb3"].vertical_rate_fpm == 0.0
    text = "\n".join(rep.summary_lines())
    for ident in ("GND1", "NOV", "FAR", "STALE", "FAST", "bbbbb3"):
        assert ident in text
    json.dumps(rep.as_dict())  # JSON-able


def test_conflicting_duplicates_keep_the_last_line(tmp_path: Path) -> None:
    lines = [HEADER, GOOD[0], GOOD[0].replace("46.8,", "46.9,")]
    cfg, rep = import_opensky(write(tmp_path, lines))
    assert cfg.aircraft[0].lat_deg == 46.9
    assert any("other values" in k for k in rep.rows)


def test_no_airborne_aircraft_is_a_user_error(tmp_path: Path) -> None:
    lines = [HEADER, GOOD[0].replace("False", "True")]
    with pytest.raises(UserError, match=r"no airborne aircraft.*on ground"):
        import_opensky(write(tmp_path, lines))


MALFORMED = {
    "missing column": (
        [HEADER.replace(",velocity", ""), "1,a,A,46,8,1,10,1,False"],
        "line 1: missing column",
    ),
    "text in lat": (
        [HEADER, *GOOD[:2], GOOD[2].replace("46.4", "abc")],
        "line 4: column lat: 'abc' is not a number",
    ),
    "empty file": ([], "empty file"),
    "header only": ([HEADER], "no data rows"),
    "huge velocity": (
        [HEADER, GOOD[0].replace("246.7", "1e308")],
        "line 2: column velocity: 1e+308 is outside",
    ),
    "infinite altitude": (
        [HEADER, GOOD[0].replace("10363.2", "inf")],
        "column baroaltitude: 'inf' is not a number",
    ),
    "lat 500": (
        [HEADER, GOOD[0], GOOD[1].replace("46.7", "500")],
        "line 3: column lat: 500 is outside",
    ),
    "ragged row": ([HEADER, GOOD[0] + ",extra"], "line 2: 11 fields, header has 10"),
    "bad onground": ([HEADER, GOOD[0].replace("False", "maybe")], "column onground: 'maybe'"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_csv_one_line_error_exit_2_nothing_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines, expected = MALFORMED[case]
    path = write(tmp_path, lines)
    with pytest.raises(UserError, match=expected.replace("(", r"\(").replace("+", r"\+")):
        import_opensky(path)
    out = tmp_path / "out.toml"
    code, _, err = cli(["import", "opensky", str(path), "--out", str(out)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and str(path) in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["s.csv"]


def test_parquet_matches_csv_and_reports_rows(tmp_path: Path) -> None:
    csv_path = write(tmp_path, [HEADER, *GOOD])
    table = pacsv.read_csv(
        csv_path, convert_options=pacsv.ConvertOptions(column_types={"icao24": pa.string()})
    )
    pq.write_table(table, tmp_path / "s.parquet")
    a, _ = import_opensky(csv_path)
    b, _ = import_opensky(tmp_path / "s.parquet")
    assert a.aircraft == b.aircraft
    bad = table.set_column(3, "lat", pa.array(["46.8", "x", "46.4"]))
    pq.write_table(bad, tmp_path / "bad.parquet")
    with pytest.raises(UserError, match=r"bad\.parquet: row 2: column lat: 'x' is not a number"):
        import_opensky(tmp_path / "bad.parquet")
    (tmp_path / "junk.parquet").write_bytes(b"not parquet")
    with pytest.raises(UserError, match="not a readable Parquet file"):
        import_opensky(tmp_path / "junk.parquet")


def test_required_columns_are_the_readme_columns() -> None:
    assert set(REQUIRED_COLUMNS) | {"callsign"} == set(HEADER.split(","))


@needs_data
def test_cli_writes_a_loadable_scenario_and_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, rep_path = tmp_path / "sub" / "snap.toml", tmp_path / "rep.json"
    code, stdout, _ = cli(
        ["import", "opensky", str(SNAPSHOT), "--out", str(out), "--report", str(rep_path)], capsys
    )
    assert code == 0 and "HFY312P" in stdout and "47 imported" in stdout
    cfg = load_scenario(out)
    ref, _ = import_opensky(SNAPSHOT)
    assert cfg == ref
    assert "HFY312P" in out.read_text().split("name =")[0]  # the report heads the file
    assert json.loads(rep_path.read_text())["clipped"]
    code, _, err = cli(["import", "opensky", str(SNAPSHOT), "--out", str(out)], capsys)
    assert code == 2 and "exists" in err  # no overwrite without --force
    code, _, _ = cli(
        ["import", "opensky", str(SNAPSHOT), "--out", str(out), "--force", "--time", "1533123640"],
        capsys,
    )
    assert code == 0


def test_a_climbing_aircraft_keeps_its_reported_ground_speed(tmp_path: Path) -> None:
    """OpenSky's velocity is a ground speed: 200 m/s at 10 m/s of climb is a 3-D speed of
    sqrt(200^2 + 10^2) = 200.2498 m/s, whose horizontal part is the reported 200 m/s."""
    line = "1533123640,aaaaa9,CLB9,46.8,8.3,6000.0,200.0,90.0,10.0,False"
    cfg, _ = import_opensky(write(tmp_path, [HEADER, line]), centre_deg=(46.8, 8.3))
    ac = cfg.aircraft[0]
    assert ac.speed_kt is not None
    assert ac.speed_kt * KT == pytest.approx(math.hypot(200.0, 10.0), rel=1e-12)
    assert ac.vertical_rate_fpm * FPM == pytest.approx(10.0, rel=1e-12)
    st = build_scenario(cfg).state
    horizontal = float(np.hypot(st.vel[0, 0, 0], st.vel[0, 0, 1]))
    assert horizontal == pytest.approx(200.0, rel=1e-9)  # was 199.75 (gs cos pitch)
    assert float(st.vel[0, 0, 2]) == pytest.approx(10.0, rel=1e-9)


@needs_data
@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_a_traffic_library_file_imports_like_the_opensky_one(fmt: str, tmp_path: Path) -> None:
    """The snapshot rewritten in the `traffic` library's layout (timestamp as a UTC
    datetime, latitude/longitude, altitude in ft, groundspeed in kt, track, vertical_rate
    in ft/min; no onground column, as traffic's own exports often have) imports to the
    same scenario as the OpenSky CSV."""
    import datetime as dt

    src = rows(SNAPSHOT)
    table = {
        "timestamp": [dt.datetime.fromtimestamp(int(r["time"]), tz=dt.UTC) for r in src],
        "icao24": [r["icao24"] for r in src],
        "callsign": [r["callsign"] for r in src],
        "latitude": [float(r["lat"]) for r in src],
        "longitude": [float(r["lon"]) for r in src],
        "altitude": [float(r["baroaltitude"]) / FT for r in src],
        "groundspeed": [float(r["velocity"]) / KT for r in src],
        "track": [float(r["heading"]) for r in src],
        "vertical_rate": [float(r["vertrate"]) / FPM for r in src],
    }
    path = tmp_path / f"t.{fmt}"
    if fmt == "parquet":
        pq.write_table(pa.table(table), path)
    else:
        table["timestamp"] = [t.isoformat() for t in table["timestamp"]]  # 2018-...+00:00
        pacsv.write_csv(pa.table(table), path)
    cfg_t, rep_t = import_opensky(path)
    cfg_o, _ = import_opensky(SNAPSHOT)
    assert [a.id for a in cfg_t.aircraft] == [a.id for a in cfg_o.aircraft]
    for a, b in zip(cfg_t.aircraft, cfg_o.aircraft, strict=True):
        assert a.lat_deg == pytest.approx(b.lat_deg, abs=1e-12)
        assert a.lon_deg == pytest.approx(b.lon_deg, abs=1e-12)
        assert a.alt_ft == pytest.approx(b.alt_ft, rel=1e-12)
        assert a.speed_kt == pytest.approx(b.speed_kt, rel=1e-12)
        assert a.heading_deg == pytest.approx(b.heading_deg, abs=1e-9)
        assert a.vertical_rate_fpm == pytest.approx(b.vertical_rate_fpm, rel=1e-9, abs=1e-9)
    filled = {k: v for k, v in rep_t.filled.items() if "onground" in k}
    assert filled and len(next(iter(filled.values()))) == 47  # no onground column: airborne


def test_implausible_reports_are_flagged_and_missing_fields_counted(tmp_path: Path) -> None:
    """The issue's case: airborne at 26950 ft and 82 kt is imported as reported but
    flagged with its figures; every missing field of the file is counted, also those of
    rows that are excluded or not the aircraft's last."""
    slow = f"1533123640,bbbbb1,SLOW1,46.6,8.4,{26950 * FT:.3f},{82 * KT:.6f},10.0,0.0,False"
    rows_ = [
        HEADER,
        *GOOD,
        slow,
        "1533123630,aaaaa1,AAA1,46.8,8.3,,246.7,323.9,,False",  # older row: no alt, no vz
        "1533123640,bbbbb2,NOLAT,,8.1,10000.0,200.0,10.0,0.0,",  # excluded: missing lat
    ]
    cfg, rep = import_opensky(write(tmp_path, rows_))
    assert "SLOW1" in {a.id for a in cfg.aircraft}
    ((what, flags),) = rep.flagged.items()
    assert "implausible" in what and list(flags) == ["SLOW1"]
    assert flags["SLOW1"] == "82 kt at 26950 ft (at least 150 kt above 20000 ft)"
    assert "flagged implausible" in "\n".join(rep.summary_lines())
    assert rep.rows["rows with baroaltitude missing"] == 1
    assert rep.rows["rows with vertrate missing"] == 1
    assert rep.rows["rows with lat missing"] == 1
    assert rep.rows["rows with onground missing"] == 1
    assert "NOLAT" in rep.excluded["missing fields"]
    # a plausible climb-out (140 kt at 3000 ft) is not flagged
    ok = f"1533123640,bbbbb3,LOW1,46.6,8.4,{3000 * FT:.3f},{140 * KT:.6f},10.0,5.0,False"
    _, rep2 = import_opensky(write(tmp_path, [HEADER, *GOOD, ok], "b.csv"))
    assert rep2.flagged == {}
