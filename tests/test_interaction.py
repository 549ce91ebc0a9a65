"""Manned-UAS encounters and their figures (issue 14, items 1-2)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.dynamics.state import MANNED, AircraftState
from hasim.kernels import kernels_available
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.scenarios.build import build_scenario
from hasim.scenarios.loader import parse_scenario
from hasim.sim.engine import simulate
from hasim.sim.recorder import FanOut
from hasim.studies.airspace.interaction import (
    EncounterTracker,
    encounter_figures,
    encounter_tracker,
)
from hasim.studies.airspace.reference import InteractionParams, ReferenceMemo, simplify
from hasim.studies.airspace.run import parse_airspace_run, simulate_airspace
from hasim.types import BoolArray
from hasim.units import ft_to_m, kt_to_mps, m_to_ft, m_to_nm, nm_to_m

KT = kt_to_mps(1.0)


def _scenario(
    uas_y_nm: float,
    manned_alt_ft: float = 20000.0,
    equipped: str = "uas",
    uas_alt_ft: float = 20000.0,
) -> Any:
    """A UAS flying east and a manned aircraft flying west towards it, 40 nm apart."""
    return parse_scenario(
        {
            "name": "pair",
            "sim": {"duration_s": 600.0},
            "saa": {"resolver": "mvp", "equipped": equipped},
            "aircraft": [
                {
                    "id": "u",
                    "kind": "uas",
                    "x_nm": -20.0,
                    "y_nm": uas_y_nm,
                    "alt_ft": uas_alt_ft,
                    "waypoints": [{"x_nm": 60.0, "y_nm": uas_y_nm, "alt_ft": uas_alt_ft}],
                },
                {
                    "id": "m",
                    "kind": "manned",
                    "x_nm": 20.0,
                    "y_nm": 0.0,
                    "alt_ft": manned_alt_ft,
                    "speed_kt": 300.0,
                    "destination": {"x_nm": -60.0, "y_nm": 0.0, "alt_ft": manned_alt_ft},
                },
            ],
        }
    )


def _level0(built: Any) -> PilotSet:
    return PilotSet((Level0(),), np.where(built.state.kind == MANNED, 0, -1))


def _run(cfg: Any, horizon_nm: float = 10.0) -> tuple[Any, EncounterTracker, Any]:
    b = build_scenario(cfg)
    tr = encounter_tracker(b.state, b.plan, b.params, horizon_nm, [cfg.sim.duration_s])
    res = simulate(b.state, b.plan, b.params, _level0(b), np.random.default_rng(0), tr)
    return b, tr, res


def test_head_on_encounter_window_and_figures_agree_with_the_engine() -> None:
    b, tr, res = _run(_scenario(uas_y_nm=0.0))
    (row,) = tr.world(0, b.ids)
    assert (row["manned"], row["uas"]) == ("m", "u")
    # Reference: closing at 300 kt + the UAS's cruise speed from 40 nm; the pilots' 10 nm
    # horizon is crossed first (the UAS zone is 6.5 nm): t_in = the first step at <= 10 nm.
    v_uas = float(b.state.speed[0, 0])
    closing = 300.0 * KT + v_uas
    t_in = math.ceil((nm_to_m(40.0) - nm_to_m(10.0)) / closing)
    assert row["ref_t_in_s"] == pytest.approx(t_in, abs=1.0)
    assert row["ref_min_separation_norm"] < 0.05  # head on at one level: the reference collides
    # The run's figures are the engine's own pair metrics (an independent computation).
    m = res.metrics
    assert m.pair_i.size == 1
    assert row["min_horizontal_nm"] == pytest.approx(m_to_nm(float(m.pair_min_h_m[0])), abs=1e-6)
    assert row["min_vertical_ft"] == pytest.approx(m_to_ft(float(m.pair_min_v_m[0])), abs=1e-6)
    assert row["los"] == bool(m.pair_los_events[0] > 0) and row["nmac"] == bool(
        m.pair_nmac_events[0] > 0
    )
    assert row["time_in_los_s"] == pytest.approx(float(m.time_in_los_s.sum()))
    assert not row["los"]  # the UAS resolved (MVP)
    assert row["min_separation_norm"] >= 1.0 and row["intrusion"] == 0.0
    assert row["uas_max_deviation_nm"] > 0.5 and row["uas_off_track_s"] > 0.0  # it manoeuvred
    norm = max(row["uas_max_deviation_nm"] / 5.0, row["uas_max_vertical_deviation_ft"] / 1000.0)
    assert row["uas_deviation_norm"] == pytest.approx(norm, rel=1e-5)
    assert row["manned_max_deviation_nm"] == 0.0 and row["manned_off_track_s"] == 0.0  # level-0
    assert row["manned_level"]


def test_unresolved_run_is_its_own_reference() -> None:
    """Nobody resolving and level-0 pilots: the run is the reference (no deviation)."""
    b, tr, _ = _run(_scenario(uas_y_nm=0.0, equipped="none"))
    (row,) = tr.world(0, b.ids)
    assert row["min_separation_norm"] == pytest.approx(row["ref_min_separation_norm"])
    for who in ("manned", "uas"):
        assert row[f"{who}_max_deviation_nm"] == 0.0
        assert row[f"{who}_max_vertical_deviation_ft"] == 0.0
        assert row[f"{who}_off_track_s"] == 0.0
    assert row["los"] and row["nmac"] and row["intrusion"] > 0.95
    assert row["time_in_zone_s"] > row["time_in_los_s"] > 0.0


SIX_NM_FT = m_to_ft(nm_to_m(6.0))


@pytest.mark.parametrize(
    ("uas_y_nm", "alt_ft", "uas_alt_ft", "hit"),
    [
        (9.5, 20000.0, 20000.0, True),  # passes at 9.5 nm: inside the 10 nm horizon
        (10.5, 20000.0, 20000.0, False),  # outside the horizon and the zone
        (7.5, 5000.0 + SIX_NM_FT, 5000.0, True),  # 6 nm above, 7.5 nm aside: 9.6 nm in 3D
        (8.5, 5000.0 + SIX_NM_FT, 5000.0, False),  # 8.5 nm aside: 10.4 nm, outside
        (6.0, 21000.0, 20000.0, True),  # inside the zone (and the horizon)
    ],
)
def test_encounter_volume(uas_y_nm: float, alt_ft: float, uas_alt_ft: float, hit: bool) -> None:
    b, tr, _ = _run(_scenario(uas_y_nm, alt_ft, equipped="none", uas_alt_ft=uas_alt_ft))
    assert len(tr.world(0, b.ids)) == (1 if hit else 0)


def test_zone_without_the_horizon() -> None:
    """A 1 nm horizon: only the UAS zone (6.5 nm / 1800 ft ellipsoid) defines encounters."""
    for y, hit in ((6.4, True), (6.6, False)):
        b, tr, _ = _run(_scenario(y, equipped="none"), horizon_nm=1.0)
        assert len(tr.world(0, b.ids)) == (1 if hit else 0)


def test_encounters_are_the_same_in_every_mode() -> None:
    from hasim.studies.responsibility.study import QUICK_TRAFFIC

    traffic = QUICK_TRAFFIC
    keys = []
    for mode in ("manned", "shared", "uas"):
        cfg = parse_airspace_run(
            {"mode": mode, "resolver": "fasano", "duration_s": 900.0, "pilots": "level0",
             "traffic": traffic},
            "test",
        )  # fmt: skip
        s = simulate_airspace(cfg, 3).summary
        keys.append([(r["manned"], r["uas"], r["ref_t_in_s"], r["ref_t_out_s"])
                     for r in s["encounters"]])  # fmt: skip
        assert s["n_encounters"] == len(s["encounters"])
    assert keys[0] == keys[1] == keys[2] and len(keys[0]) > 0


def _row(**kw: Any) -> dict[str, Any]:
    base: dict[str, Any] = {
        "los": False,
        "nmac": False,
        "time_in_los_s": 0.0,
        "time_in_zone_s": 0.0,
        "intrusion": 0.0,
        "manned_level": True,
        "min_separation_norm": 2.0,
        "manned_deviation_norm": 0.0,
        "uas_deviation_norm": 0.0,
        "manned_max_deviation_nm": 0.0,
        "manned_max_vertical_deviation_ft": 0.0,
        "manned_off_track_s": 0.0,
        "uas_max_deviation_nm": 0.0,
        "uas_max_vertical_deviation_ft": 0.0,
        "uas_off_track_s": 0.0,
    }
    return {**base, **kw}


def test_encounter_figures_worked() -> None:
    rows = [
        _row(los=True, time_in_los_s=4.0, time_in_zone_s=9.0, intrusion=0.25,
             min_separation_norm=0.75, manned_max_vertical_deviation_ft=1000.0),
        _row(nmac=False, time_in_zone_s=1.0, min_separation_norm=1.25, uas_max_deviation_nm=1.0,
             manned_max_vertical_deviation_ft=500.0),
        _row(manned_level=False, manned_max_vertical_deviation_ft=9000.0, min_separation_norm=4.0),
    ]  # fmt: skip
    f = encounter_figures(rows)
    assert (f["n_encounters"], f["n_encounters_level"], f["enc_los"], f["enc_nmac"]) == (3, 2, 1, 0)
    assert f["enc_time_in_los_s"] == 4.0 and f["enc_time_in_zone_s"] == 10.0
    assert f["enc_max_intrusion"] == 0.25
    assert f["enc_mean_min_separation_norm"] == pytest.approx(2.0)  # over all three
    assert f["enc_mean_manned_max_vertical_deviation_ft"] == 750.0  # the level ones only
    assert f["enc_mean_uas_max_deviation_nm"] == pytest.approx(1.0 / 3.0)
    empty = encounter_figures([])
    assert empty["n_encounters"] == 0 and empty["enc_mean_min_separation_norm"] is None
    assert empty["enc_max_intrusion"] is None


class _Count:
    def __init__(self, every_s: float) -> None:
        self.every_s = every_s
        self.t: list[float] = []

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        self.t.append(state.t)

    def close(self) -> None:
        pass


def test_fan_out_gives_each_child_its_own_period() -> None:
    b = build_scenario(_scenario(0.0, equipped="none"))
    alone, a, c = _Count(10.0), _Count(10.0), _Count(1.0)
    pilots = _level0(b)
    simulate(b.state, b.plan, b.params, pilots, np.random.default_rng(0), alone)
    simulate(b.state, b.plan, b.params, pilots, np.random.default_rng(0), FanOut([a, c], 1.0))
    assert a.t == alone.t and len(alone.t) == 61 and len(c.t) == 601


def test_interaction_params_from_the_run() -> None:
    b = build_scenario(_scenario(0.0))
    p = InteractionParams.of(b.params, 7.5)
    assert p.horizon_m == nm_to_m(7.5) and p.pre_s == b.params.saa.lookahead_s
    assert p.zone_v_m == pytest.approx(ft_to_m(1800.0)) and p.los_h_m == pytest.approx(nm_to_m(5.0))


def test_saa_overrides_reach_the_scenario_and_keep_old_ids() -> None:
    from hasim.runner.runs import run_id
    from hasim.scenarios.loader import ScenarioError
    from hasim.studies.airspace.run import expand

    base = {"mode": "shared", "resolver": "mvp", "pilots": "level0", "duration_s": 60.0}
    cfg = parse_airspace_run({**base, "saa": {"lookahead_s": 20.0}}, "test")
    saa = expand(cfg, 0).scenario.saa
    assert (saa.lookahead_s, saa.resolver, saa.equipped) == (20.0, "mvp", "uas")
    assert saa.zone_horizontal_nm == 6.5  # the fields not given keep the defaults
    plain = parse_airspace_run(base, "test")
    assert "saa" not in plain.model_dump(exclude_none=True)  # old run ids unchanged
    assert run_id(plain.model_dump(mode="json", exclude_none=True), 0, "airspace") != run_id(
        cfg.model_dump(mode="json", exclude_none=True), 0, "airspace"
    )
    with pytest.raises(ScenarioError, match=r"saa\.lookahead_s"):
        parse_airspace_run({**base, "saa": {"lookahead_s": 0.0}}, "test")
    with pytest.raises(ScenarioError, match=r"saa\.resolver"):
        parse_airspace_run({**base, "saa": {"resolver": "mvp"}}, "test")  # the mode's field


def test_presets() -> None:
    from hasim.runner.sweep import SweepError
    from hasim.studies.responsibility.study import PRESETS, preset_config, study_base_config

    assert set(PRESETS) == {"paper", "interaction"}
    from hasim.scenarios.schema import SaaConfig

    saa = preset_config("interaction")["saa"]
    assert saa == {"lookahead_s": 7.0, "zone_horizontal_nm": 6.5, "zone_vertical_ft": 1800.0}
    assert preset_config("interaction")["traffic"] == {"uas": {"count": 30}}
    # the stated zone is the SAA's default (the paper's): only the look-ahead differs
    default = SaaConfig()
    assert (default.zone_horizontal_nm, default.zone_vertical_ft) == (6.5, 1800.0)
    assert study_base_config(preset="paper") == study_base_config()  # the default, same ids
    inter = study_base_config({"saa": {"zone_horizontal_nm": 7.0}}, preset="interaction")
    assert inter["saa"] == {**saa, "zone_horizontal_nm": 7.0}  # merged
    with pytest.raises(SweepError, match="--preset 'nope': unknown"):
        study_base_config(preset="nope")


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.tuples(*(st.floats(-1e4, 1e4, allow_nan=False),) * 3), min_size=2, max_size=30),
    st.floats(0.5, 500.0),
)
def test_simplified_track_stays_within_tolerance(pts: list[tuple[float, ...]], tol: float) -> None:
    line = np.asarray(pts, dtype=float)
    out = simplify(line, tol)
    assert np.array_equal(out[0], line[0]) and np.array_equal(out[-1], line[-1])
    assert all(any(np.array_equal(v, w) for w in line) for v in out)  # a subset of vertices
    # every dropped vertex is within tol (3D) of the simplified polyline
    seg_a, seg_b = out[:-1], out[1:]
    d = seg_b - seg_a
    rel = line[:, None, :] - seg_a[None]
    length2 = np.einsum("sk,sk->s", d, d)
    u = np.clip(np.einsum("psk,sk->ps", rel, d) / np.where(length2 > 0, length2, 1.0), 0, 1)
    dist = np.linalg.norm(rel - u[..., None] * d[None], axis=-1).min(axis=1)
    assert np.all(dist <= tol * (1 + 1e-9) + 1e-6)


@pytest.mark.skipif(not kernels_available(), reason="numba not installed")
@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(*(st.floats(-1e5, 1e5, allow_nan=False),) * 3), min_size=3, max_size=40),
    st.floats(0.0, 500.0),
    st.integers(0, 3),
)
def test_compiled_simplify_keeps_the_numpy_vertices(
    pts: list[tuple[float, ...]], tol: float, repeat: int
) -> None:
    """The kernel keeps the vertices numpy keeps, on any polyline: repeated and
    collinear points (equal distances, zero-length spans), a zero tolerance."""
    from hasim.kernels import import_kernels

    kern = import_kernels("hasim.studies.airspace.encounter_kernel")
    line = np.asarray(pts, dtype=float)
    if repeat:  # repeated vertices and a straight run through the first
        line = np.concatenate([line, np.repeat(line[:1], repeat, axis=0), line[:1] * 2.0])
    a, b = simplify(line, tol), simplify(line, tol, kern)
    assert a.tobytes() == b.tobytes()


def test_a_straight_track_keeps_its_ends() -> None:
    line = np.linspace([0.0, 0.0, 0.0], [1e5, 2e4, 300.0], 200)
    assert simplify(line, 1.0).shape == (2, 3)


def test_memoised_references_give_the_same_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    import hasim.sim.engine as engine

    cfg = _scenario(uas_y_nm=0.0)
    b = build_scenario(cfg)
    memo = ReferenceMemo(4)
    calls: list[int] = []
    real = engine.fly_worlds

    def counted(*args: Any, **kw: Any) -> Any:
        calls.append(1)
        return real(*args, **kw)

    monkeypatch.setattr(engine, "fly_worlds", counted)
    rows = []
    for _ in range(2):
        tr = encounter_tracker(b.state, b.plan, b.params, 10.0, [600.0], ["k"], memo)
        simulate(b.state, b.plan, b.params, _level0(b), np.random.default_rng(0), tr)
        rows.append(tr.world(0, b.ids))
    assert len(calls) == 1 and rows[0] == rows[1]  # the second came from the memo
    fresh = encounter_tracker(b.state, b.plan, b.params, 10.0, [600.0], None, None)
    simulate(b.state, b.plan, b.params, _level0(b), np.random.default_rng(0), fresh)
    assert fresh.world(0, b.ids) == rows[0] and len(calls) == 2
    small = ReferenceMemo(1)
    small.put("a", memo.get("k"))  # type: ignore[arg-type]
    small.put("b", memo.get("k"))  # type: ignore[arg-type]
    assert small.get("a") is None and small.get("b") is not None  # least recently used out


@pytest.mark.skipif(not kernels_available(), reason="numba not installed")
@pytest.mark.parametrize("mode", ["shared", "manned"])
def test_compiled_recorders_give_the_numpy_bits(mode: str) -> None:
    """The encounter kernels (kernels = "compiled") repeat the numpy recorders exactly:
    the reference's windows and minima, and every figure of the tracker, on two worlds
    of the interaction preset's traffic (30 UAS) with the pilots and UAS resolving."""
    import dataclasses

    from hasim.scenarios.build import build_batch
    from hasim.sim.engine import simulate_worlds
    from hasim.studies.airspace.run import expand
    from hasim.studies.responsibility.study import QUICK_TRAFFIC

    traffic = {**QUICK_TRAFFIC, "uas": {**QUICK_TRAFFIC.get("uas", {}), "count": 30}}
    run = {"mode": mode, "resolver": "fasano", "pilots": "level0", "duration_s": 400.0}
    cfg = parse_airspace_run({**run, "saa": {"lookahead_s": 7.0}, "traffic": traffic})
    built = build_batch([expand(cfg, s).scenario for s in (4, 5)], own_durations=True)
    got = {}
    for k in ("numpy", "compiled"):
        params = dataclasses.replace(built.params, kernels=k)
        tr = encounter_tracker(built.state, built.plan, params, 10.0, [400.0, 300.0], None, None)
        simulate_worlds(
            built.state, built.plan, params, built.pilots, np.random.default_rng(0),
            [400.0, 300.0], tr,
        )  # fmt: skip
        assert (tr.kernels is None) == (k == "numpy")
        got[k] = [tr.t_in, tr.t_out, tr.ref_min_sep, tr.mins, tr.flags, tr.times, tr.dev]
    n, c = got["numpy"], got["compiled"]
    assert n[0].size > 20 and n[5][1].any()  # encounters, some in the UAS zone
    if mode == "shared":
        assert (n[6][0, n[0].size :] > 0).sum() > 10  # UAS that resolved left their tracks
    else:
        assert n[4][0].any()  # nobody resolves: LoS
    for a, b in zip(n, c, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.skipif(not kernels_available(), reason="numba not installed")
def test_compiled_reference_scan_gives_every_pair_the_numpy_bits() -> None:
    """The reference scan's kernel skips pairs that cannot change anything (far, and not
    closer than their minimum so far); every (manned, UAS) pair's window and minimum,
    not only the encounters', must still be numpy's."""
    import dataclasses

    from hasim.scenarios.build import build_batch
    from hasim.sim.engine import simulate_worlds
    from hasim.studies.airspace.reference import ReferenceScan, reference_inputs
    from hasim.studies.airspace.run import expand

    cfg = parse_airspace_run(
        {"mode": "uas", "resolver": "fasano", "pilots": "level0", "duration_s": 900.0,
         "saa": {"lookahead_s": 7.0}, "traffic": {"uas": {"count": 30}}}
    )  # fmt: skip
    built = build_batch([expand(cfg, s).scenario for s in (6, 7)], own_durations=True)
    p = InteractionParams.of(built.params, 10.0)
    scans = {}
    for k in ("numpy", "compiled"):
        params = dataclasses.replace(built.params, kernels=k)
        kern = None
        if k == "compiled":
            from hasim.kernels import import_kernels

            kern = import_kernels("hasim.studies.airspace.encounter_kernel")
        scan = ReferenceScan(built.state, built.plan, p, kern)
        ref_params, ref_pilots = reference_inputs(params, built.state)
        simulate_worlds(
            built.state, built.plan, ref_params, ref_pilots, np.random.default_rng(0),
            [900.0, 900.0], scan,
        )  # fmt: skip
        scans[k] = scan
    a, b = scans["numpy"], scans["compiled"]
    for name in ("t_in", "t_out", "min_sep"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    valid = a.valid
    far = valid & np.isnan(a.t_in) & np.isfinite(a.min_sep)
    assert far.sum() > 1000  # pairs that never met, each with its exact minimum
    assert (valid & ~np.isnan(a.t_in)).sum() > 20  # and encounters
