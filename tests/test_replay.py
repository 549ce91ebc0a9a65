"""``hasim replay`` without a browser: embedded data, downsampling, errors, self-containment.

The page's data block is decoded here independently of the page's JavaScript (a
cumulative sum per aircraft) and compared with ``trajectories.parquet``.
Tolerances are the quantisation half-steps of ``hasim.viz.replay`` (5 m horizontally,
0.5 ft, 0.5 kt, 0.5 degree, 5 ft/min) plus float slack.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from browser.synth import in_los_flags, synthetic_tracks, write_synthetic_run, write_tracks
from hasim.cli.main import main
from hasim.io import UserError
from hasim.runner.rundir import run_scenario
from hasim.scenarios import apply_overrides, example_path, load_scenario, resolved_config_toml
from hasim.units import FT, NM, m_to_ft, mps_to_fpm, mps_to_kt
from hasim.viz import build_replay, select_frames
from hasim.viz.replay import VS_QUANT_FPM, XY_QUANT_M

DATA_RE = re.compile(r'<script type="application/json" id="hasim-data">(.*?)</script>', re.S)


def page_data(path: Path) -> dict[str, Any]:
    """The JSON data block of a replay page."""
    m = DATA_RE.search(path.read_text(encoding="utf-8"))
    assert m is not None
    data: dict[str, Any] = json.loads(m.group(1))
    return data


def undelta(flat: list[int], n: int, f: int) -> np.ndarray:
    """Invert the aircraft-major delta coding: (n, f) integers."""
    return np.cumsum(np.asarray(flat, np.int64).reshape(n, f), axis=1)


def decoded(d: dict[str, Any]) -> dict[str, np.ndarray]:
    """Every channel of the data block, decoded to display units (m, ft, kt, deg, ft/min)."""
    n, f = d["nAircraft"], d["nFrames"]
    st_ = undelta(d["st"], n, f)
    return {
        "t": np.cumsum(d["t_ms"]) / 1000.0,
        "x": undelta(d["x"], n, f) * d["scale"]["xy_m"],
        "y": undelta(d["y"], n, f) * d["scale"]["xy_m"],
        "z_ft": undelta(d["z"], n, f).astype(float),
        "spd_kt": undelta(d["spd"], n, f).astype(float),
        "hdg_deg": undelta(d["hdg"], n, f) % 360,
        "vs_fpm": undelta(d["vs"], n, f) * d["scale"]["vs_fpm"],
        "active": (st_ & 1).astype(bool),
        "in_los": ((st_ >> 1) & 1).astype(bool),
        "level": (st_ >> 2) - 1,
    }


def expected(run_dir: Path, ids: list[str], times: np.ndarray, world: int = 0) -> dict[str, Any]:
    """Dense (aircraft, frame) arrays straight from the Parquet file at ``times``."""
    cols = pq.read_table(run_dir / "trajectories.parquet").to_pydict()
    arr = {k: np.asarray(v) for k, v in cols.items()}
    keep = (arr["world"] == world) & np.isin(arr["t_s"], times) & np.isin(arr["id"], ids)
    a = np.searchsorted(np.asarray(ids), arr["id"][keep], sorter=np.argsort(ids))
    a = np.argsort(ids)[a]
    k = np.searchsorted(times, arr["t_s"][keep])
    out: dict[str, Any] = {}
    for name in ("x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "heading_rad", "level"):
        m = np.zeros((len(ids), times.size))
        m[a, k] = arr[name][keep]
        out[name] = m
    for name in ("active", "in_los", "kind"):
        b = np.zeros((len(ids), times.size), arr[name].dtype)
        b[a, k] = arr[name][keep]
        out[name] = b
    return out


def assert_round_trip(run_dir: Path, html: Path) -> dict[str, Any]:
    """The data block decodes to the trajectories within the quantisation."""
    d = page_data(html)
    dec = decoded(d)
    ids = d["ids"]
    exp = expected(run_dir, ids, dec["t"])
    act = exp["active"]
    np.testing.assert_array_equal(dec["active"], act)
    np.testing.assert_array_equal(dec["in_los"], exp["in_los"] & act)
    np.testing.assert_array_equal(dec["level"][act], exp["level"][act])
    kind = np.where(act.any(axis=1), exp["kind"][np.arange(len(ids)), np.argmax(act, axis=1)], -9)
    np.testing.assert_array_equal(d["kind"], kind)
    assert np.all(np.abs(dec["x"] - exp["x_m"])[act] <= XY_QUANT_M / 2 + 1e-6)
    assert np.all(np.abs(dec["y"] - exp["y_m"])[act] <= XY_QUANT_M / 2 + 1e-6)
    assert np.all(np.abs(dec["z_ft"] - m_to_ft(exp["z_m"]))[act] <= 0.5 + 1e-6)
    speed = np.sqrt(exp["vx_mps"] ** 2 + exp["vy_mps"] ** 2 + exp["vz_mps"] ** 2)
    assert np.all(np.abs(dec["spd_kt"] - mps_to_kt(speed))[act] <= 0.5 + 1e-6)
    dh = (dec["hdg_deg"] - np.degrees(exp["heading_rad"]) + 180) % 360 - 180
    assert np.all(np.abs(dh)[act] <= 0.5 + 1e-6)
    dvs = np.abs(dec["vs_fpm"] - mps_to_fpm(exp["vz_mps"]))
    assert np.all(dvs[act] <= VS_QUANT_FPM / 2 + 1e-6)
    return d


def brute_force_pairs(run_dir: Path, d: dict[str, Any]) -> set[tuple[int, int, int]]:
    """(frame, i, j) with both in LoS and within 5 nm / 1000 ft at the exact positions."""
    dec = decoded(d)
    exp = expected(run_dir, d["ids"], dec["t"])
    flag = exp["in_los"].astype(bool) & exp["active"].astype(bool)
    out = set()
    n = len(d["ids"])
    for i in range(n):
        for j in range(i + 1, n):
            h = np.hypot(exp["x_m"][i] - exp["x_m"][j], exp["y_m"][i] - exp["y_m"][j])
            v = np.abs(exp["z_m"][i] - exp["z_m"][j])
            hit = flag[i] & flag[j] & (h < 5 * NM) & (v < 1000 * FT)
            out |= {(int(k), i, j) for k in np.flatnonzero(hit)}
    return out


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The head-on example without SAA: 2 aircraft, one LoS (and NMAC) event."""
    root = tmp_path_factory.mktemp("sim")
    cfg = apply_overrides(load_scenario(example_path("head_on")), {"saa.equipped": "none"})
    scenario = root / "head_on_nosaa.toml"
    scenario.write_text(resolved_config_toml(cfg))
    run_scenario(scenario, root / "run")
    return root / "run"


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """12 synthetic aircraft over 300 s: late starts, 2 never active, a planted LoS pair."""
    tr = synthetic_tracks(n_aircraft=12, duration_s=300.0, n_uas=2, n_never_active=2, seed=3)
    t = tr["t"]
    off = np.stack([np.abs(t - 150.0) * 120.0 + 2 * NM, np.zeros_like(t), np.full_like(t, 90.0)], 1)
    tr["pos"][:, 3] = tr["pos"][:, 2] + off  # closest 2 nm / 300 ft at t = 150 s
    tr["active"][:, 2:4] = True
    tr["in_los"] = in_los_flags(tr["pos"], tr["active"])
    assert tr["in_los"][:, 2].any()
    return write_tracks(tmp_path_factory.mktemp("small") / "run", tr, "small")


def test_sim_run_round_trip(sim_run: Path, tmp_path: Path) -> None:
    d = assert_round_trip(sim_run, build_replay(sim_run, tmp_path / "r.html"))
    assert d["ids"] == ["uas1", "manned1"] and d["kind"] == [1, 0]
    assert d["nFrames"] == 451 and d["meta"]["scenario"] == "head_on"
    assert d["summary"]["los_events"] == 1
    pairs = np.asarray(d["pairs"]).reshape(-1, 3)
    assert pairs.shape[0] > 0 and {tuple(p) for p in pairs} == brute_force_pairs(sim_run, d)


def test_synthetic_round_trip_drops_never_active(small_run: Path, tmp_path: Path) -> None:
    d = assert_round_trip(small_run, build_replay(small_run, tmp_path / "r.html"))
    assert d["nAircraft"] == 10 and d["nFrames"] == 301
    assert d["ids"] == [f"uas{i}" for i in (1, 2)] + [f"m{i:03d}" for i in range(3, 11)]
    got = {tuple(p) for p in np.asarray(d["pairs"]).reshape(-1, 3)}
    assert (150, 2, 3) in got and got == brute_force_pairs(small_run, d)


def test_downsampling_keeps_first_and_last(small_run: Path, tmp_path: Path) -> None:
    d = assert_round_trip(small_run, build_replay(small_run, tmp_path / "r.html", max_frames=40))
    t = decoded(d)["t"]
    assert d["nFrames"] == 40 and t[0] == 0.0 and t[-1] == 300.0
    gaps = np.diff(t)
    assert gaps.min() >= 7.0 and gaps.max() <= 8.0  # 300 s / 39 = 7.7 s, on a 1 s grid


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 500),
    m=st.integers(2, 300),
    uneven=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_select_frames_properties(n: int, m: int, uneven: bool, seed: int) -> None:
    rng = np.random.default_rng(seed)
    steps = rng.exponential(1.0, n) if uneven else np.ones(n)
    times = np.cumsum(steps) - steps[0]
    idx = select_frames(times, m)
    assert idx[0] == 0 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)
    assert idx.size <= m
    if n <= m:
        assert idx.size == n
    elif not uneven:
        gaps = np.diff(idx)
        assert idx.size == m and gaps.max() - gaps.min() <= 1


def test_airspace_hour_size(tmp_path_factory: pytest.TempPathFactory) -> None:
    run = write_synthetic_run(tmp_path_factory.mktemp("hour") / "run")
    out = build_replay(run, run.parent / "replay.html")
    size_mb = out.stat().st_size / 1e6
    d = page_data(out)
    assert d["nAircraft"] == 191 and d["nFrames"] == 1800
    assert d["meta"]["n_recorded_frames"] == 3601
    t = decoded(d)["t"]
    assert t[0] == 0.0 and t[-1] == 3600.0
    assert size_mb < 15.0, f"{size_mb:.1f} MB"


def test_page_is_self_contained(sim_run: Path, tmp_path: Path) -> None:
    text = build_replay(sim_run, tmp_path / "r.html").read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text
    assert not re.search(r"<(link|iframe|img|object|embed)\b", text, re.I)
    assert not re.search(r"\b(src|href)\s*=", text, re.I)
    assert not re.search(r"@import|url\(|fetch\(|XMLHttpRequest|import\(", text)
    assert len(re.findall(r"<script\b", text)) == 2 and text.count("</script>") == 2


def test_ids_cannot_break_out_of_the_script(small_run: Path, tmp_path: Path) -> None:
    table = pq.read_table(small_run / "trajectories.parquet")
    ids = np.asarray(table["id"].to_pylist(), dtype=object)
    ids[ids == "m003"] = "m3</script><b>&amp;"
    table = table.set_column(table.schema.get_field_index("id"), "id", pa.array(ids, pa.string()))
    run = tmp_path / "run"
    run.mkdir()
    pq.write_table(table, run / "trajectories.parquet")
    out = build_replay(run, tmp_path / "r.html")
    text = out.read_text(encoding="utf-8")
    assert text.count("</script>") == 2 and "<b>" not in text
    assert "m3</script><b>&amp;" in page_data(out)["ids"]


def _drop_columns(src: Path, dst: Path, drop: list[str]) -> None:
    table = pq.read_table(src / "trajectories.parquet")
    dst.mkdir()
    pq.write_table(table.drop_columns(drop), dst / "trajectories.parquet")


def _inactive(src: Path, dst: Path) -> None:
    table = pq.read_table(src / "trajectories.parquet")
    i = table.schema.get_field_index("active")
    dst.mkdir()
    pq.write_table(
        table.set_column(i, "active", pa.array(np.zeros(table.num_rows, bool))),
        dst / "trajectories.parquet",
    )


BAD_INPUTS = {
    "missing dir": (lambda src, dst: None, {}, "no such run directory"),
    "no parquet": (lambda src, dst: dst.mkdir(), {}, "trajectories.parquet: no such file"),
    "not parquet": (
        lambda src, dst: (dst.mkdir(), (dst / "trajectories.parquet").write_bytes(b"PAR1 no")),
        {},
        "not a readable Parquet file",
    ),
    "missing columns": (
        lambda src, dst: _drop_columns(src, dst, ["in_los", "z_m"]),
        {},
        "missing column(s) z_m, in_los",
    ),
    "no such world": (
        lambda src, dst: _drop_columns(src, dst, []),
        {"world": 3},
        "--world 3: ",
    ),
    "never active": (_inactive, {}, "no aircraft is ever active"),
    "bad config": (
        lambda src, dst: (_drop_columns(src, dst, []), (dst / "config.toml").write_text("[x")),
        {},
        "config.toml",
    ),
    "max frames": (lambda src, dst: _drop_columns(src, dst, []), {"max_frames": 1}, "at least 2"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line_user_error(case: str, small_run: Path, tmp_path: Path) -> None:
    make, kwargs, message = BAD_INPUTS[case]
    run = tmp_path / "run"
    make(small_run, run)
    out = tmp_path / "out" / "replay.html"
    with pytest.raises(UserError) as info:
        build_replay(run, out, **kwargs)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "out").exists()


def test_cli(small_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "page.html"
    with pytest.raises(SystemExit) as info:
        main(["replay", str(small_run), "--out", str(out), "--max-frames", "25"])
    assert info.value.code in (0, None)
    assert page_data(out)["nFrames"] == 25 and "page.html" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["page.html"]  # no temporary left behind
    bad = tmp_path / "bad.html"
    with pytest.raises(SystemExit) as info:
        main(["replay", str(tmp_path / "nowhere"), "--out", str(bad)])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.startswith("error:") and err.count("\n") == 1
    assert not bad.exists()
    with pytest.raises(SystemExit) as info:
        main(["replay", str(small_run), "--out", str(tmp_path)])
    assert info.value.code == 2 and "is a directory" in capsys.readouterr().err
