"""BlueSky .scn import/export and the ISA CAS <-> TAS conversion (DESIGN 8.3)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.cli import main as cli_main
from hasim.cli.importer import register
from hasim.io import UserError
from hasim.scenarios import build_scenario, example_path, load_scenario
from hasim.scenarios.bluesky_scn import export_scn, import_scn
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.traffic import cas_to_tas, generate_airspace, isa, mach_to_tas, tas_to_cas
from hasim.units import FPM, FT, KT

if not any(g.name == "import" for g in cli_main.app.registered_groups):
    register(cli_main.app)  # until hasim.cli.main registers it itself


def cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        cli_main.main(args)
    out, err = capsys.readouterr()
    return (0 if info.value.code is None else int(info.value.code)), out, err


# --- ISA and CAS <-> TAS ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("h_m", "p_pa", "t_k"),
    [
        (0.0, 101325.0, 288.15),
        (35000 * FT, 23842.27, 218.808),  # FL350 (ICAO table: 238.42 hPa, -54.34 C)
        (11000.0, 22632.04, 216.65),  # tropopause (226.32 hPa)
        (20000.0, 5474.88, 216.65),  # top of the isothermal layer (54.75 hPa)
    ],
)
def test_isa_table_values(h_m: float, p_pa: float, t_k: float) -> None:
    p, rho, t = isa(h_m)
    assert float(p) == pytest.approx(p_pa, abs=0.01)
    assert float(t) == pytest.approx(t_k, abs=1e-9)
    assert float(rho) == pytest.approx(p_pa / (287.05287 * t_k), rel=1e-6)


def mach_route_tas_kt(cas_kt: float, fl: float) -> float:
    """Hand computation through the Mach number (not the code's density form)."""
    h = fl * 100 * FT
    t = 288.15 - 0.0065 * h if h <= 11000 else 216.65
    p = 101325.0 * (min(t, 288.15 - 0.0065 * 11000) / 288.15 if h > 11000 else t / 288.15) ** (
        9.80665 / (0.0065 * 287.05287)
    )
    if h > 11000:
        p *= math.exp(-9.80665 * (h - 11000) / (287.05287 * 216.65))
    a0 = math.sqrt(1.4 * 287.05287 * 288.15)
    qc = 101325.0 * ((1 + 0.2 * (cas_kt * KT / a0) ** 2) ** 3.5 - 1)
    mach = math.sqrt(5 * ((qc / p + 1) ** (2 / 7) - 1))
    return mach * math.sqrt(1.4 * 287.05287 * t) / KT


@pytest.mark.parametrize(
    ("cas_kt", "fl", "tas_kt"),
    [
        (300.0, 0, 300.0),  # CAS = TAS at ISA sea level
        (250.0, 100, 288.702),  # the familiar "about +2 % per 1000 ft" at FL100
        (250.0, 350, 427.240),  # Mach 0.7412
        (300.0, 300, 465.941),  # Mach 0.7906: a jet's CAS/Mach crossover near FL300
        (200.0, 450, 429.139),  # stratosphere, Mach 0.7482
    ],
)
def test_cas_to_tas_worked_values(cas_kt: float, fl: float, tas_kt: float) -> None:
    h = fl * 100 * FT
    got = float(cas_to_tas(cas_kt * KT, h)) / KT
    assert got == pytest.approx(tas_kt, abs=5e-4)
    assert got == pytest.approx(mach_route_tas_kt(cas_kt, fl), rel=1e-12)
    assert float(tas_to_cas(got * KT, h)) / KT == pytest.approx(cas_kt, rel=1e-12)


def test_mach_to_tas_worked_value() -> None:
    # a = sqrt(1.4 * 287.05287 * 218.808) = 296.535 m/s at FL350: M 0.78 -> 449.607 kt.
    assert float(mach_to_tas(0.78, 35000 * FT)) / KT == pytest.approx(449.607, abs=5e-4)


@settings(max_examples=200, deadline=None)
@given(st.floats(50.0, 600.0), st.floats(-1000.0, 19900.0))
def test_cas_tas_inverse_and_tas_grows_with_altitude(cas_kt: float, h: float) -> None:
    tas = float(cas_to_tas(cas_kt * KT, h))
    assert float(tas_to_cas(tas, h)) == pytest.approx(cas_kt * KT, rel=1e-10)
    assert float(cas_to_tas(cas_kt * KT, h + 100.0)) > tas


def test_isa_rejects_altitudes_above_its_layers() -> None:
    with pytest.raises(ValueError, match="20 km"):
        isa(20001.0)


# --- round trip ---------------------------------------------------------------------------


def assert_same_aircraft(a: ScenarioConfig, b: ScenarioConfig) -> None:
    """Stated rounding: position 5 mm, speed 1e-3 kt, heading/pitch 1e-7 rad, altitude 1e-3 ft."""
    ba, bb = build_scenario(a), build_scenario(b)
    assert [i.upper() for i in ba.ids] == list(bb.ids)  # BlueSky upper-cases ids
    sa, sb = ba.state, bb.state
    assert np.array_equal(sa.kind, sb.kind)
    assert np.abs(sa.pos[..., :2] - sb.pos[..., :2]).max() < 5e-3
    assert np.abs(sa.pos[..., 2] - sb.pos[..., 2]).max() < 1e-3 * FT
    assert np.abs(sa.speed - sb.speed).max() < 1e-3 * KT
    dpsi = np.angle(np.exp(1j * (sa.psi - sb.psi)))
    assert np.abs(dpsi).max() < 1e-7 and np.abs(sa.theta - sb.theta).max() < 1e-7
    assert np.abs(sa.vel[..., 2] - sb.vel[..., 2]).max() < 1e-3 * FPM
    assert np.array_equal(ba.plan.n_waypoints, bb.plan.n_waypoints)
    assert np.abs(ba.plan.waypoints[..., :2] - bb.plan.waypoints[..., :2]).max() < 5e-3
    assert np.abs(ba.plan.waypoints[..., 2] - bb.plan.waypoints[..., 2]).max() < 1e-3 * FT
    assert [x.pilot for x in a.aircraft] == [x.pilot for x in b.aircraft]
    assert (a.box.width_km, a.box.length_km) == pytest.approx((b.box.width_km, b.box.length_km))


@pytest.mark.parametrize("seed", [0, 11])
def test_round_trip_synthetic_airspace(seed: int, tmp_path: Path) -> None:
    cfg = generate_airspace(seed)
    text = export_scn(cfg)
    path = tmp_path / "a.scn"
    path.write_text(text)
    back, rep = import_scn(path)
    assert rep.imported == [a.id for a in cfg.aircraft] and not rep.excluded and not rep.clipped
    assert (rep.centre_lat_deg, rep.centre_lon_deg) == (39.0, -105.5)  # the # hasim: comment
    assert_same_aircraft(cfg, back)
    assert text.count("CRE ") == 191 and text.count(",GLHK,") == 3


def test_round_trip_of_a_frameless_example_via_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scn, toml = tmp_path / "c.scn", tmp_path / "c.toml"
    assert cli(["export-scn", str(example_path("climbing")), "--out", str(scn)], capsys)[0] == 0
    assert cli(["import", "scn", str(scn), "--out", str(toml)], capsys)[0] == 0
    cfg = load_scenario(example_path("climbing"))
    assert_same_aircraft(cfg, load_scenario(toml))
    assert "ALT " in scn.read_text()  # the climbing aircraft keeps its vertical rate


def test_export_lines() -> None:
    cfg = generate_airspace(2)
    lines = export_scn(cfg).splitlines()
    assert lines[2] == "# hasim: frame 39.0 -105.5 box 600.0 300.0"
    cre = [ln for ln in lines if ">CRE " in ln]
    assert all(ln.startswith("00:00:00.00>CRE ") for ln in cre)
    uas = next(ln for ln in cre if ln.split()[1].startswith("UAS1,"))
    fields = uas.split(" ", 1)[1].split(",")
    assert fields[1] == "GLHK"
    a = next(x for x in cfg.aircraft if x.id == "UAS1")
    alt_ft = float(fields[5]) if not fields[5].startswith("FL") else 100 * float(fields[5][2:])
    assert alt_ft == pytest.approx(a.alt_ft, abs=5e-4)
    assert float(fields[6]) == pytest.approx(
        float(tas_to_cas(340 * KT, a.alt_ft * FT)) / KT, abs=1e-4
    )
    assert sum(">ADDWPT UAS1," in ln for ln in lines) == len(a.waypoints or [])


# --- import of BlueSky-style files ----------------------------------------------------------

BLUESKY = """\
# a BlueSky-style file: mixed separators, FL and ft, CAS and Mach, other commands
 0:00:00.00>ASAS ON
 0:00:00.00>PAN EHAM
00:00:00.00>CRE KL204, B744, 52.0, 4.0, 90.0, FL200, 250
00:00:00.00>CRE MS841 B737  52.1   4.2 118.4 30000 M0.78
0:00:00.00>CRE LY620,B747,52.2,4.3,335.4,FL320,0.80
00:00:00.00>DEST MS841, EKKA
00:00:00.00>VS KL204, 1500
00:00:00.00>CRE GH1,GLHK,52.05,4.05,10,FL400,300
00:00:00.00>ADDWPT GH1, 52.5, 4.5, FL380
00:00:00.00>ADDWPT GH1 52.6 4.1
00:00:30.00>ALT KL204, FL250
00:00:30.00>CRE LATE,A320,52.3,4.4,0,FL300,280
"""


def test_import_bluesky_style_file(tmp_path: Path) -> None:
    path = tmp_path / "b.scn"
    path.write_text(BLUESKY)
    cfg, rep = import_scn(path, box_km=(400.0, 400.0))
    ac = {a.id: a for a in cfg.aircraft}
    assert list(ac) == ["KL204", "MS841", "LY620", "GH1", "LATE"]
    assert ac["KL204"].speed_kt == pytest.approx(
        float(cas_to_tas(250 * KT, 20000 * FT)) / KT, rel=1e-12
    )
    assert ac["MS841"].speed_kt == pytest.approx(
        0.78 * float(mach_to_tas(1.0, 30000 * FT)) / KT, rel=1e-12
    )
    assert ac["LY620"].speed_kt == pytest.approx(
        float(mach_to_tas(0.80, 32000 * FT)) / KT, rel=1e-12
    )
    # VS alone (its ALT comes after creation) is a stored rate: BlueSky stays level
    assert ac["KL204"].vertical_rate_fpm == 0.0
    assert ac["KL204"].alt_ft == pytest.approx(20000.0) and ac["MS841"].alt_ft == pytest.approx(
        30000.0
    )
    gh = ac["GH1"]
    assert gh.kind == "uas" and gh.speed_kt == 360.0  # 300 kt CAS at FL400 = 523 kt TAS: clipped
    assert [w.alt_ft for w in gh.waypoints or []] == pytest.approx([38000.0, 40000.0])
    assert rep.clipped and "GH1" in next(
        iter(v for k, v in rep.clipped.items() if "UAS speed" in k)
    )
    assert rep.rows == {
        "ignored command ASAS": 1,
        "ignored command PAN": 1,
        "ignored command DEST to a named point": 1,
        "ignored command ALT after creation": 1,
        "ignored command VS without ALT (a stored rate, not flown, as in BlueSky)": 1,
    }
    assert any("created after t = 0" in n for n in rep.notes)
    cfg2, rep2 = import_scn(path, box_km=(400.0, 400.0), until_s=10.0)
    assert (
        "LATE" not in {a.id for a in cfg2.aircraft}
        and rep2.rows["ignored command CRE after --until-s"] == 1
    )


def test_import_outside_box_and_negative_altitude(tmp_path: Path) -> None:
    path = tmp_path / "o.scn"
    path.write_text(
        "CRE A,B738,52.0,4.0,90,-500,250\n"
        "CRE B,B738,52.0,4.1,90,FL300,250\n"
        "CRE FAR,B738,60.0,4.0,90,FL300,250\n"
    )
    cfg, rep = import_scn(path, centre_deg=(52.0, 4.05))
    assert [a.id for a in cfg.aircraft] == ["A", "B"]
    assert list(rep.excluded["outside the box"]) == ["FAR"]
    assert cfg.aircraft[0].alt_ft == 0.0 and any("altitude" in k for k in rep.clipped)


MALFORMED = {
    "bad number": ("CRE A,B738,52.0,4.0,abc,FL300,250", "line 2: CRE hdg: 'abc' is not a number"),
    "missing fields": (
        "CRE A,B738,52.0,4.0,90,FL300",
        "line 2: CRE : needs acid, type, lat, lon, hdg, alt, spd (6 given)",
    ),
    "empty field": ("CRE A,B738,52.0,,90,FL300,250", "line 2: CRE lon: missing"),
    "huge altitude": ("CRE A,B738,52.0,4.0,90,1e308,250", "line 2: CRE alt: 1e308 is outside"),
    "huge speed": ("CRE A,B738,52.0,4.0,90,FL300,1e308", "line 2: CRE spd: 1e308 is outside"),
    "nan latitude": ("CRE A,B738,nan,4.0,90,FL300,250", "line 2: CRE lat: 'nan' is not a number"),
    "lat 500": ("CRE A,B738,500,4.0,90,FL300,250", "line 2: CRE lat: 500 is outside"),
    "bad flight level": (
        "CRE A,B738,52.0,4.0,90,FLxyz,250",
        "line 2: CRE alt: 'FLxyz' is not a flight level",
    ),
    "supersonic": ("CRE A,B738,52.0,4.0,90,FL300,M1.5", "line 2: CRE spd"),
    "unknown aircraft": ("ADDWPT NOPE,52,4", "line 2: ADDWPT acid: unknown aircraft NOPE"),
    "created twice": (
        "CRE B,B738,52.0,4.0,90,FL300,250\nCRE B,B738,52.0,4.0,90,FL300,250",
        "line 3: CRE acid: B is created twice",
    ),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_scn_one_line_error_exit_2_nothing_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    body, expected = MALFORMED[case]
    path = tmp_path / "m.scn"
    path.write_text("# header\n" + body + "\n")
    with pytest.raises(
        UserError, match="m.scn: " + expected.replace("(", r"\(").replace(")", r"\)")
    ):
        import_scn(path)
    out = tmp_path / "out.toml"
    code, _, err = cli(["import", "scn", str(path), "--out", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: ")
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["m.scn"]


def test_empty_and_missing_scn(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "e.scn").write_text("# nothing\n00:00:00.00>ASAS ON\n")
    with pytest.raises(UserError, match="no CRE line"):
        import_scn(tmp_path / "e.scn")
    code, _, err = cli(
        ["import", "scn", str(tmp_path / "none.scn"), "--out", str(tmp_path / "x.toml")], capsys
    )
    assert code == 2 and "file not found" in err and not (tmp_path / "x.toml").exists()
    code, _, err = cli(
        ["export-scn", str(tmp_path / "none.toml"), "--out", str(tmp_path / "x.scn")], capsys
    )
    assert code == 2 and not (tmp_path / "x.scn").exists()


SEMANTICS = """\
00:00:00.00>cre klm102,A320,46.5,8.0,90,FL180,250
00:00:00.00>CRE AFR7,A320,46.6,8.2,90,FL300,250
00:00:00.00>VS AFR7,-1500
00:00:00.00>CRE EZY1,A320,46.4,8.4,90,FL180,250
00:00:00.00>ALT EZY1,FL200
00:00:00.00>CRE BAW9,A320,46.3,8.6,90,FL300,250
00:00:00.00>VS BAW9,-1000
00:00:00.00>ALT BAW9,FL250
00:00:00.00>CRE DLH4,A320,46.2,8.8,90,FL300,250
00:00:00.00>VS DLH4,1000
00:00:00.00>ALT DLH4,FL250
"""


def test_scn_reads_as_bluesky_does(tmp_path: Path) -> None:
    """The cases as BlueSky 1.1.1 reads them (benchmarks/bluesky_scn_semantics.py run in
    BlueSky's venv: at 60 s KLM102 is the id, AFR7 level at 30000 ft, EZY1 at +1500
    ft/min, BAW9 at -1000, DLH4 at -1500): ids upper case; a VS alone stores a rate and
    does not move the aircraft; ALT without a rate flies the stored VS when it points
    at the target, else BlueSky's 1500 ft/min."""
    path = tmp_path / "s.scn"
    path.write_text(SEMANTICS)
    cfg, rep = import_scn(path, centre_deg=(46.5, 8.3), box_km=(400.0, 400.0))
    ac = {a.id: a for a in cfg.aircraft}
    assert list(ac) == ["KLM102", "AFR7", "EZY1", "BAW9", "DLH4"]  # `cre klm102` -> KLM102
    afr = ac["AFR7"]  # VS alone: level at FL300, its plan too
    assert afr.vertical_rate_fpm == 0.0 and afr.destination is not None
    assert afr.destination.alt_ft == pytest.approx(30000.0)
    assert ac["EZY1"].vertical_rate_fpm == pytest.approx(1500.0)  # no rate, no VS
    assert ac["BAW9"].vertical_rate_fpm == pytest.approx(-1000.0)  # the stored VS
    assert ac["DLH4"].vertical_rate_fpm == pytest.approx(-1500.0)  # a VS the wrong way
    assert rep.rows["ignored command VS without ALT (a stored rate, not flown, as in BlueSky)"] == 1
    from hasim.scenarios.build import build_scenario
    from hasim.sim.engine import simulate

    short = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"duration_s": 600.0})})
    built = build_scenario(short)
    res = simulate(built.state, built.plan, built.params, built.pilots, np.random.default_rng(0))
    k = list(built.ids).index("AFR7")  # flown level (before: descending at 1500 ft/min)
    assert float(res.final_state.pos[0, k, 2]) == pytest.approx(30000.0 * FT, abs=1e-6)
    # ALT levels off at its target, as BlueSky does (there at 600 s: EZY1 20000 ft, BAW9
    # and DLH4 25000 ft; before, EZY1 climbed on past FL200), within |vz| dt / 2
    for ident, target, rate in (("EZY1", 20000.0, 1500.0), ("BAW9", 25000.0, 1000.0),
                                ("DLH4", 25000.0, 1500.0)):  # fmt: skip
        assert ac[ident].level_off_ft == pytest.approx(target)
        assert ac[ident].destination is not None
        assert ac[ident].destination.alt_ft == pytest.approx(target)  # the cleared level
        k = list(built.ids).index(ident)
        z, vz = res.final_state.pos[0, k, 2], res.final_state.vel[0, k, 2]
        assert abs(z / FT - target) <= 0.5 * rate / 60.0 + 1e-6 and abs(vz) < 1e-6
