"""DAA guidance bands (issue 17 items 4 and 6): DAIDALUS's H1 bands, kinematics, properties.

Against the gold: ``hasim import daa H1.daa`` then ``hasim run`` writes
``daa_bands.parquet``; its horizontal direction, horizontal speed and vertical speed band
pieces (edges to the printed precision and regions) agree with DaidalusBatch-no_sum.out
in 226, 228 and 230 of the 230 seconds (at least 95% each, the issue's bar), and so do
the resolutions and the preferred side; the seconds that differ are the ones docs/daa.md
explains (the recovery cylinder's size at the closest approach). Worked cases for the
manoeuvres, M of N and the edge rule; properties: no traffic gives no bands, a mirrored
intruder gives mirrored direction bands.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import SHARED
from daidalus_batch import FAMILIES, read_batch, same_pieces, same_value
from hasim.cli.main import main
from hasim.saa.alerting import DO_365B_NO_SUM
from hasim.saa.bands import DO_365B_BANDS, BandsParams, Family, family_spec, trajectories
from hasim.saa.bands_filter import Bands, BandsTracker, mofn_colors
from hasim.saa.bands_regions import ORDER, raw_bands
from hasim.saa.bands_resolution import piece_at, resolutions
from hasim.units import FPM, KT, NM

TWO_PI = 2 * np.pi


@pytest.fixture(scope="module")
def h1_bands(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """H1 through the real CLI (the printed report is not what is checked)."""
    if not SHARED.is_dir():
        pytest.skip("shared/ is not beside the checkout")
    oracle = SHARED / "oracles" / "daidalus"
    tmp = tmp_path_factory.mktemp("h1bands")
    scen, run = tmp / "h1.toml", tmp / "run"
    for args in (["import", "daa", str(oracle / "H1.daa"), "--out", str(scen)],
                 ["run", str(scen), "--out", str(run)]):  # fmt: skip
        with pytest.raises(SystemExit) as info:
            main(args)
        assert (info.value.code or 0) == 0
    tab = pq.read_table(run / "daa_bands.parquet").to_pydict()
    return {"tab": tab, "gold": read_batch(oracle / "DaidalusBatch-no_sum.out")}


def _per_second(tab: dict[str, list[Any]]) -> dict[tuple[int, str], dict[str, Any]]:
    out: dict[tuple[int, str], dict[str, Any]] = defaultdict(lambda: {"pieces": []})
    for k in range(len(tab["t_s"])):
        key = (round(tab["t_s"][k]), tab["family"][k])
        row = out[key]
        row["pieces"].append((tab["lo"][k], tab["hi"][k], tab["region"][k]))
        for c in ("current_region", "resolution_low", "resolution_up", "preferred", "unit"):
            row[c] = tab[c][k]
    return out


def test_h1_band_regions_agree_with_daidalus(h1_bands: dict[str, Any]) -> None:
    ours, gold = _per_second(h1_bands["tab"]), h1_bands["gold"]
    assert len(gold) == 230 and {t for t, _ in ours} == set(range(230))
    agree = {f: [same_pieces(ours[(t, f)]["pieces"], g[f].pieces) for t, g in enumerate(gold)]
             for f in FAMILIES}  # fmt: skip
    counts = {f: sum(a) for f, a in agree.items()}
    assert counts == {"hdir": 226, "hs": 228, "vs": 230}, counts
    assert all(c >= 0.95 * 230 for c in counts.values())
    # the seconds that differ are at the closest approach (docs/daa.md), nowhere else
    assert [t for t, a in enumerate(agree["hdir"]) if not a] == [196, 197, 198, 199]
    assert [t for t, a in enumerate(agree["hs"]) if not a] == [198, 199]
    assert {ours[(t, "hdir")]["unit"] for t in range(230)} == {"deg"}


def test_h1_resolutions_and_current_region_agree(h1_bands: dict[str, Any]) -> None:
    ours, gold = _per_second(h1_bands["tab"]), h1_bands["gold"]
    counts = {}
    for f in FAMILIES:
        res = cur = pref = 0
        for t, g in enumerate(gold):
            o = ours[(t, f)]
            circ = f == "hdir"
            res += same_value(o["resolution_low"], g[f].low, circ) and same_value(
                o["resolution_up"], g[f].up, circ
            )
            cur += o["current_region"] == g[f].current
            pref += (o["preferred"] == "up") == g[f].up_preferred
        counts[f] = (res, cur, pref)
    assert counts == {"hdir": (229, 229, 229), "hs": (228, 228, 228), "vs": (230, 230, 230)}


def test_recovery_information_matches_daidalus(shared_dir: Path) -> None:
    """The raw recovery time and cylinder factor where DAIDALUS reports them (the
    bisection to 0.5 s plus 3 s of stability): the speed bands at 110 s (0.66 nmi) and
    the vertical-speed bands from 156 s on."""
    from test_daidalus_oracle import H1, daidalus_state

    oracle = shared_dir / "oracles" / "daidalus"
    h1 = H1(oracle)
    r, v = h1.relative()
    _, vo = daidalus_state(h1.lat0, h1.lon0, *h1.args[0])
    vo3 = np.concatenate([vo, np.zeros((h1.n, 1))], 1)
    gold = read_batch(oracle / "DaidalusBatch-no_sum.out")
    cases: tuple[tuple[int, Family], ...] = (
        (110, "hs"), (156, "vs"), (180, "vs"), (161, "hdir"), (150, "hs"),
    )  # fmt: skip
    for n, fam in cases:
        rb = raw_bands(fam, vo3[n], r[n][None], (vo3[n] + v[n])[None], DO_365B_NO_SUM,
                       DO_365B_BANDS)  # fmt: skip
        assert rb.recovery
        assert abs(rb.recovery_time_s - gold[n][fam].recovery_time_s) < 1e-5, (n, fam)
        assert rb.nfactor == gold[n][fam].nfactor, (n, fam)
        # DaidalusBatch's "Conflict / Peripheral Bands Aircraft" lines at these instants
        expect = {110: ([], [0]), 150: ([0], [])}.get(n)
        if expect is not None and fam == "hs":
            assert (rb.conflict["MID"], rb.peripheral["MID"]) == expect, n


def test_manoeuvres_worked_values() -> None:
    p = DO_365B_BANDS
    v = np.array([0.0, 100.0, 2.0])  # north at 100 m/s, climbing 2 m/s
    spec = family_spec("hdir", v, p)
    assert spec.own == 0.0 and spec.down == spec.up == 180 and spec.tstep == pytest.approx(1 / 3)
    t90 = np.array([30.0])  # 90 deg at 3 deg/s
    pos, vel = trajectories(spec, v, t90, +1, p)
    radius = 100.0 / np.radians(3.0)
    assert pos[0] == pytest.approx([radius, radius, 60.0])
    assert vel[0] == pytest.approx([100.0, 0.0, 2.0], abs=1e-9)
    pos, _ = trajectories(spec, v, t90, -1, p)
    assert pos[0] == pytest.approx([-radius, radius, 60.0])
    hs = family_spec("hs", v, p)
    assert hs.tstep == pytest.approx(5 * KT / 2.0)
    assert hs.down == int(np.ceil((100 - 10 * KT) / (5 * KT)))
    pos, vel = trajectories(hs, v, np.array([10.0]), +1, p)
    assert pos[0] == pytest.approx([0.0, 100 * 10 + 0.5 * 2 * 100, 20.0])
    assert vel[0] == pytest.approx([0.0, 120.0, 2.0])
    vs = family_spec("vs", v, p)
    assert vs.own == 2.0 and vs.tstep == pytest.approx(100 * FPM / (0.25 * 9.80665))
    pos, vel = trajectories(vs, v, np.array([4.0]), -1, p)
    g4 = 0.25 * 9.80665
    assert pos[0] == pytest.approx([0.0, 400.0, 2 * 4 - 0.5 * g4 * 16])
    assert vel[0][2] == pytest.approx(2 - g4 * 4)


def test_mofn_colors_and_edges() -> None:
    none, mid = ORDER["NONE"], ORDER["MID"]
    a = [(0.0, 1.0, none), (1.0, 2.0, mid), (2.0, 3.0, none)]
    b = [(0.0, 3.0, none)]
    # a band must be seen 2 times in 4 (the first slot of a restart repeats the colours)
    assert mofn_colors([None, None, b, a], 2) == [(0.0, 3.0, none)]
    assert mofn_colors([None, b, a, a], 2) == a
    assert mofn_colors([a, b, b, a], 2) == a
    assert mofn_colors([a, b, b, b], 2) == b
    # on an edge the less severe piece holds the value; directions wrap at 0 = 2 pi
    assert piece_at(a, 1.0, False) == 0 and piece_at(a, 2.0, False) == 2
    circ = [(0.0, 1.0, mid), (1.0, 5.0, none), (5.0, TWO_PI, mid)]
    assert piece_at(circ, 0.0, True) == 0 and piece_at(circ, TWO_PI, True) == 0
    low, up, _, _ = resolutions(circ, 0.0, True, mid)
    assert (low, up) == (5.0, 1.0)
    assert np.isnan(resolutions(circ, 3.0, True, mid)[0])


def _bands(s: np.ndarray, vi: np.ndarray, vo: np.ndarray) -> dict[Family, Bands]:
    return BandsTracker(DO_365B_NO_SUM, DO_365B_BANDS).step(0.0, vo, s, vi)


def test_no_traffic_no_bands() -> None:
    out = _bands(np.zeros((0, 3)), np.zeros((0, 3)), np.array([10.0, 60.0, 0.0]))
    for f, b in out.items():
        assert [o for _, _, o in b.colors] == [ORDER["NONE"]], f
        assert np.isnan(b.low) and np.isnan(b.up) and not b.raw.recovery


@settings(max_examples=12, deadline=None)
@given(
    x_nm=st.floats(0.02, 0.4),
    y_nm=st.floats(2.0, 5.0),
    vx=st.floats(-5.0, 5.0),
    dz_ft=st.floats(-300.0, 300.0),
)
def test_mirrored_intruder_mirrors_direction_bands(
    x_nm: float, y_nm: float, vx: float, dz_ft: float
) -> None:
    """Ownship north: an intruder mirrored east-west gives direction bands mirrored
    about north, and the same speed and vertical-speed bands."""
    vo = np.array([0.0, 60.0, 0.0])
    s = np.array([[x_nm * NM, y_nm * NM, dz_ft * 0.3048]])
    vi = np.array([[vx, -120.0, 0.0]])
    a = _bands(s, vi, vo)
    m = np.array([-1.0, 1.0, 1.0])
    b = _bands(s * m, vi * m, vo)

    def mirrored(col: list[tuple[float, float, int]]) -> list[tuple[float, float, int]]:
        out = sorted(((TWO_PI - hi) % TWO_PI or 0.0, (TWO_PI - lo) or TWO_PI, o)
                     for lo, hi, o in col)  # fmt: skip
        return [(lo, hi if hi > lo else TWO_PI, o) for lo, hi, o in out]

    # a conflict (2-5 nm ahead, miss < 0.66 nm): bands somewhere, if only RECOVERY ones
    assert any(o != ORDER["NONE"] for *_, o in a["hdir"].colors)
    got, want = b["hdir"].colors, mirrored(a["hdir"].colors)
    assert [o for *_, o in got] == [o for *_, o in want]
    assert np.allclose([x for lo, hi, _ in got for x in (lo, hi)],
                       [x for lo, hi, _ in want for x in (lo, hi)], atol=1e-9)  # fmt: skip
    for f in ("hs", "vs"):
        assert [o for *_, o in a[f].colors] == [o for *_, o in b[f].colors]
        assert np.allclose(np.array(a[f].colors), np.array(b[f].colors), atol=1e-9)


def test_bands_params_are_validated() -> None:
    with pytest.raises(ValueError, match="steps"):
        BandsParams(step_hdir_rad=0.0)
    with pytest.raises(ValueError, match="ca_factor"):
        BandsParams(ca_factor=1.0)


def test_bands_parameters_from_daidalus_conf_and_toml(tmp_path: Path) -> None:
    """DO_365B_no_SUM.conf's bands keys give the shipped defaults exactly; bad values are
    one-line errors naming the key; the [daa] kinematics reach the run's bands."""
    from hasim.io import UserError
    from hasim.saa.daidalus_conf import load_bands_conf, parse_bands_conf
    from hasim.scenarios.daa_section import DaaConfig, daa_params

    if not SHARED.is_dir():
        pytest.skip("shared/ is not beside the checkout")
    conf = SHARED / "oracles" / "daidalus" / "DO_365B_no_SUM.conf"
    assert load_bands_conf(conf) == DO_365B_BANDS
    text = conf.read_text()
    with pytest.raises(UserError, match="recovery_hdir, _hs, _vs"):
        parse_bands_conf(text.replace("recovery_hs = true", "recovery_hs = false"))
    with pytest.raises(UserError, match="ca_bands: not true or false"):
        parse_bands_conf(text.replace("ca_bands = true", "ca_bands = maybe"))
    with pytest.raises(UserError, match=r"turn_rate: unknown unit \[rpm\]"):
        parse_bands_conf(text.replace("turn_rate = 3.0 [deg/s]", "turn_rate = 3.0 [rpm]"))
    with pytest.raises(UserError, match="missing key step_hs"):
        parse_bands_conf(text.replace("step_hs = 5.0 [knot]", ""))
    p = daa_params(DaaConfig(bands=True, turn_rate_deg_s=1.5, vertical_accel_g=0.5)).bands_params
    assert p.turn_rate_rps == pytest.approx(np.radians(1.5))
    assert p.vertical_accel_mps2 == pytest.approx(0.5 * 9.80665)
    assert p.horizontal_accel_mps2 == DO_365B_BANDS.horizontal_accel_mps2
    assert daa_params(DaaConfig(bands=True)).bands_params == DO_365B_BANDS


def test_a_slower_turn_widens_the_direction_bands(h1_bands: dict[str, Any], tmp_path: Path) -> None:
    """[daa] turn_rate_deg_s = 1 on H1: the run's direction band around the ownship's
    heading at 150 s is wider than with DAIDALUS's 3 deg/s (the turn escapes later)."""
    oracle = SHARED / "oracles" / "daidalus"
    scen, run = tmp_path / "h1.toml", tmp_path / "run"
    with pytest.raises(SystemExit):
        main(["import", "daa", str(oracle / "H1.daa"), "--out", str(scen)])
    text = scen.read_text()
    assert "bands = true" in text and "turn_rate_deg_s = 3.0" in text
    scen.write_text(text.replace("turn_rate_deg_s = 3.0", "turn_rate_deg_s = 1.0"))
    with pytest.raises(SystemExit) as info:
        main(["run", str(scen), "--out", str(run)])
    assert (info.value.code or 0) == 0
    slow = _per_second(pq.read_table(run / "daa_bands.parquet").to_pydict())
    fast = _per_second(h1_bands["tab"])

    def conflict_width(pieces: list[tuple[float, float, str]]) -> float:
        return sum(hi - lo for lo, hi, r in pieces if r in ("MID", "NEAR"))

    assert conflict_width(slow[(150, "hdir")]["pieces"]) > conflict_width(
        fast[(150, "hdir")]["pieces"]
    )
    assert slow[(150, "vs")]["pieces"] == fast[(150, "vs")]["pieces"]  # only turns change
