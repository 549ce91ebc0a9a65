"""DO-365 well clear (hasim.geometry.wellclear; issue 17 item 1).

Against DAIDALUS v2.0.4 on H1 (``DaidalusqAlerting-no_sum.csv``, 6 printed decimals:
we allow 1e-6): the time to each alert level's volume, modified tau (blank where
DAIDALUS prints none) and the horizontal miss distance, every one of the 230 seconds.
Properties: with TTHR = TCOA = 0 the volume is the cylinder; symmetry in the pair;
monotone in DTHR and TTHR; the interval is where sampled states violate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.geometry.cylinder import cylinder_entry_exit
from hasim.geometry.wellclear import (
    DO365_PHASE_I,
    WellClearVolume,
    horizontal_miss_distance,
    tau_mod,
    wcv,
    wcv_interval,
)
from hasim.units import FT, KT, NM
from test_daidalus_oracle import H1

TOL = 1e-6


def csv_column(oracle: Path, name: str) -> np.ndarray:
    """A column of DaidalusqAlerting-no_sum.csv: "infty" -> inf, blank -> NaN."""
    lines = (oracle / "DaidalusqAlerting-no_sum.csv").read_text().splitlines()
    head = [h.strip() for h in lines[0].split(",")]
    k = head.index(name)
    cells = [ln.split(",")[k].strip() for ln in lines[2:] if ln.strip()]
    return np.array([np.inf if c == "infty" else np.nan if c == "" else float(c) for c in cells])


@pytest.fixture
def oracle(shared_dir: Path) -> Path:
    return shared_dir / "oracles" / "daidalus"


@pytest.mark.parametrize(("level", "zthr_ft"), [(1, 700.0), (2, 450.0), (3, 450.0)])
def test_time_to_volume_matches_daidalus(oracle: Path, level: int, zthr_ft: float) -> None:
    h1 = H1(oracle)
    r, v = h1.relative()
    vol = WellClearVolume(0.66 * NM, zthr_ft * FT, 35.0, 0.0)
    t_in, t_out = wcv_interval(r, v, vol, 180.0)
    ttv = np.where(t_in < t_out, t_in, np.inf)
    gold = csv_column(oracle, f"Time to Volume of Alert({level})")
    assert np.array_equal(np.isinf(ttv), np.isinf(gold))  # t = 204..229: none
    fin = np.isfinite(gold)
    assert np.abs(ttv[fin] - gold[fin]).max() < TOL
    assert (gold == 0.0).sum() == 39 and np.array_equal(gold == 0.0, ttv == 0.0)  # in LoWC


def test_tau_mod_and_hmd_match_daidalus(oracle: Path) -> None:
    h1 = H1(oracle)
    r, v = h1.relative()
    tm = tau_mod(r[:, :2], v[:, :2], 0.66 * NM)
    gold = csv_column(oracle, "Projected TAUMOD (WCV*)")
    assert np.array_equal(np.isnan(gold), tm < 0)  # blank inside DTHR and once diverging
    ok = ~np.isnan(gold)
    assert np.abs(tm[ok] - gold[ok]).max() < TOL
    hmd = horizontal_miss_distance(r[:, :2], v[:, :2], 180.0) / NM
    assert np.abs(hmd - csv_column(oracle, "Projected HMD")).max() < TOL
    assert hmd[0] == pytest.approx(4.55919, abs=TOL)  # CPA beyond the look-ahead: at 180 s


def test_worked_head_on() -> None:
    """Head-on at 800 kt closure, 10 nmi, co-altitude: tau_mod = TTHR when |s| solves
    |s|^2 - TTHR w |s| - DTHR^2 = 0 (w the closure rate); the exit is at DTHR beyond."""
    w = 800.0 * KT
    s = np.array([10.0 * NM, 0.0, 0.0])
    v = np.array([-w, 0.0, 0.0])
    d, tt = 0.66 * NM, 35.0
    r_in = 0.5 * (tt * w + np.sqrt((tt * w) ** 2 + 4 * d * d))
    t_in, t_out = wcv_interval(s, v, DO365_PHASE_I, 180.0)
    assert float(t_in) == pytest.approx((10.0 * NM - r_in) / w, rel=1e-12)
    assert float(t_out) == pytest.approx((10.0 * NM + d) / w, rel=1e-12)
    assert float(tau_mod(s[:2], v[:2], d)) == pytest.approx(
        (d * d - (10 * NM) ** 2) / (-10 * NM * w)
    )


finite = st.floats(-2e4, 2e4, allow_nan=False)
speed = st.floats(-300.0, 300.0, allow_nan=False)
vectors = st.tuples(finite, finite, st.floats(-1500.0, 1500.0), speed, speed, st.floats(-30, 30))


@settings(max_examples=300, deadline=None)
@given(vectors)
def test_cylinder_is_the_zero_time_threshold_case(x: tuple[float, ...]) -> None:
    s, v = np.array(x[:3]), np.array(x[3:])
    d, h = 5.0 * NM / 4.0, 300.0
    t_in, t_out = wcv_interval(s, v, WellClearVolume(d, h, 0.0, 0.0), 120.0)
    c_in, c_out, hit = cylinder_entry_exit(s, v, d, h)
    lo, hi = max(float(c_in), 0.0), min(float(c_out), 120.0)
    if bool(hit) and hi - lo > 1e-6:
        assert float(t_in) < float(t_out)
        assert float(t_in) == pytest.approx(lo, abs=1e-6) and float(t_out) == pytest.approx(
            hi, abs=1e-6
        )
    elif not bool(hit) or hi < lo - 1e-6:
        assert not float(t_in) < float(t_out)


@settings(max_examples=300, deadline=None)
@given(vectors, st.floats(0.2, 1.5), st.floats(0.0, 60.0))
def test_symmetric_monotone_and_sampled(x: tuple[float, ...], dthr_nm: float, tthr: float) -> None:
    s, v = np.array(x[:3]), np.array(x[3:])
    vol = WellClearVolume(dthr_nm * NM, 450.0 * FT, tthr, 0.0)
    a = np.array(wcv_interval(s, v, vol, 150.0))
    assert np.array(wcv_interval(-s, -v, vol, 150.0)) == pytest.approx(a)  # either's view
    now = bool(wcv(s, v, vol))
    assert now == bool(wcv(-s, -v, vol))
    bigger = WellClearVolume(dthr_nm * NM * 1.5, 450.0 * FT, tthr + 10.0, 0.0)
    if now:
        assert bool(wcv(s, v, bigger))  # monotone in DTHR and TTHR
    t = np.linspace(0.0, 150.0, 301)
    inside = wcv(s[None] + t[:, None] * v[None], np.broadcast_to(v, (t.size, 3)), vol)
    t_in, t_out = float(a[0]), float(a[1])
    margin = 1e-6 + 1e-9 * np.abs(t)
    if t_in < t_out:
        assert inside[(t > t_in + 1e-6) & (t < t_out - 1e-6)].all()
        assert not inside[(t < t_in - margin) | (t > t_out + margin)].any()
    else:
        assert not inside[(t > 1e-6) & (t < 150.0 - 1e-6)].any() or t_out - t_in < 1e-6


def _same_as_the_kernels(s: np.ndarray, v: np.ndarray, vols: list[WellClearVolume]) -> int:
    """wellclear_kernel against wcv_interval and wcv, bit for bit; the violations seen."""
    from hasim.geometry.wellclear_kernel import wcv_intervals, wcv_now

    rows = np.array([[x.dthr_m, x.zthr_m, x.tthr_s, x.tcoa_s] for x in vols])
    out = wcv_intervals(s, v, rows, 180.0)
    seen = 0
    for k, vol in enumerate(vols):
        t_in, t_out = wcv_interval(s, v, vol, 180.0)
        assert t_in.tobytes() == out[k, 0].tobytes() and t_out.tobytes() == out[k, 1].tobytes()
        assert np.array_equal(wcv_now(s, v, rows[k]), wcv(s, v, vol))
        seen += int((t_in < t_out).sum())
    return seen


_VOLS = [DO365_PHASE_I, WellClearVolume(0.5 * NM, 250.0 * FT, 0.0, 20.0)]


@settings(max_examples=200, deadline=None)
@given(vectors)
def test_compiled_well_clear_equals_the_reference(x: tuple[float, ...]) -> None:
    """The well-clear kernels on hypothesis states (level, still, inside, passing)."""
    pytest.importorskip("numba")
    s, v = np.array([x[:3]]), np.array([x[3:]])
    _same_as_the_kernels(s, v, _VOLS)


def test_compiled_well_clear_equals_the_reference_on_seeded_pairs() -> None:
    """The same on 20000 seeded pairs with level, horizontally still, motionless and
    coincident rows, for a time-threshold volume and a TCOA one."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(0)
    s, v = rng.normal(0, 5000.0, (20000, 3)), rng.normal(0, 150.0, (20000, 3))
    s[:2000, 2] = rng.normal(0, 100.0, 2000)
    v[2000:3000, 2] = 0.0
    v[3000:3500, :2] = 0.0
    v[3500:3600] = 0.0
    s[4000:4100] = 0.0
    assert _same_as_the_kernels(s, v, _VOLS) > 500
