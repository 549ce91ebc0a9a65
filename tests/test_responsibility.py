"""Responsibility modes, the airspace run kind, the claims and a small study (DESIGN 8.3, 9.3).

Paper IV-B: in ``uas`` mode the manned aircraft keep their path (never change heading),
in ``manned`` mode the UAS fly their plan (SAA off), in ``shared`` mode both act. The
runs use the synthetic airspace of ``hasim.scenarios.traffic``; seed 0 over 300 s has a
manned-UAS conflict (a LoS when nobody avoids), so the modes are seen to matter.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.dynamics.state import MANNED
from hasim.runner.results import FigureStats
from hasim.runner.runs import RunSpec, execute_run, get_run_kind, run_id
from hasim.scenarios.build import build_scenario
from hasim.scenarios.loader import ScenarioError, parse_scenario
from hasim.sim.engine import simulate
from hasim.sim.metrics import polyline_distance
from hasim.sim.recorder import ParquetRecorder
from hasim.studies.airspace.levels import MODES, LevelMix, apply_mode, assign_levels, level_counts
from hasim.studies.airspace.run import (
    AirspaceRunConfig,
    expand,
    parse_airspace_run,
    simulate_airspace,
    trained_pilots_available,
)
from hasim.studies.responsibility.claims import (
    ALL_CLAIMS,
    CLAIMS,
    ENCOUNTER_CLAIMS,
    combine,
    compare_less,
    evaluate_claims,
    paired_differences,
    paired_verdict,
)
from hasim.studies.responsibility.report import write_responsibility_docs
from hasim.studies.responsibility.study import (
    plan_responsibility,
    run_responsibility_study,
    study_base_config,
)
from hasim.units import NM, m_to_nm

TRAINED = trained_pilots_available()
PILOTS = "trained" if TRAINED else "level0"
SEED = 0


def cfg_of(mode: str, duration_s: float = 300.0, **extra: Any) -> AirspaceRunConfig:
    return parse_airspace_run(
        {"mode": mode, "pilots": PILOTS, "duration_s": duration_s, "record_every_s": 1.0, **extra}
    )


def tracks(cfg: AirspaceRunConfig, tmp: Path, seed: int = SEED) -> tuple[Any, dict[str, Any]]:
    """Simulate with every step recorded; (trajectory table as numpy columns, summary)."""
    path = tmp / f"{cfg.mode}_{seed}.parquet"
    out = simulate_airspace(cfg, seed, trajectory_path=path)
    t = pq.read_table(path).to_pydict()
    cols = {k: np.asarray(v) for k, v in t.items()}
    return cols, out.summary


# ---------------------------------------------------------------- level assignment


def test_paper_level_counts() -> None:
    # 188 x (0.1, 0.6, 0.3) = (18.8, 112.8, 56.4): largest remainders round up levels 0 and 1.
    assert level_counts(188, (0.1, 0.6, 0.3)) == (19, 113, 56)
    assert level_counts(10, (0.1, 0.6, 0.3)) == (1, 6, 3)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(0, 500),
    raw=st.tuples(*[st.floats(0.0, 1.0) for _ in range(3)]).filter(lambda r: sum(r) > 0.01),
)
def test_level_counts_exact(n: int, raw: tuple[float, float, float]) -> None:
    shares = [r / sum(raw) for r in raw]
    counts = level_counts(n, shares)
    assert sum(counts) == n
    for c, s in zip(counts, shares, strict=True):
        assert abs(c - n * s) < 1.0 + 1e-9


def test_assignment_is_seeded_permutation() -> None:
    a = assign_levels(188, (0.1, 0.6, 0.3), np.random.default_rng(5))
    b = assign_levels(188, (0.1, 0.6, 0.3), np.random.default_rng(5))
    c = assign_levels(188, (0.1, 0.6, 0.3), np.random.default_rng(6))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.bincount(a, minlength=3).tolist() == [19, 113, 56]


def test_bad_level_mix() -> None:
    with pytest.raises(ValueError, match="summing to 1"):
        LevelMix(shares=[0.5, 0.6, 0.3])
    with pytest.raises(ScenarioError, match=r"levels\.horizon_nm"):
        parse_airspace_run({"levels": {"horizon_nm": 8.0}})


# ---------------------------------------------------------------- modes on the config


@pytest.mark.parametrize("mode", MODES)
def test_apply_mode_sets_pilots_and_saa(mode: str) -> None:
    exp = expand(parse_airspace_run({"mode": mode, "duration_s": 60.0}), 3)
    sc = exp.scenario
    manned = [a for a in sc.aircraft if a.kind == "manned"]
    assert len(manned) == 188 and sum(a.kind == "uas" for a in sc.aircraft) == 3
    assert sc.saa.equipped == ("none" if mode == "manned" else "uas")
    assert np.bincount(exp.assigned_levels, minlength=3).tolist() == [19, 113, 56]
    for ac, lvl in zip(manned, exp.assigned_levels, strict=True):
        if mode == "uas" or lvl == 0:
            assert ac.pilot == "level0"
        else:
            assert (ac.pilot, ac.pilot_base_level, ac.pilot_horizon_nm) == ("dynamic", lvl, 10.0)
            assert ac.pilot_dynamic_variant == "belief"
    # The same seed draws the same traffic and levels in every mode.
    other = expand(parse_airspace_run({"mode": "shared", "duration_s": 60.0}), 3)
    assert np.array_equal(other.assigned_levels, exp.assigned_levels)
    assert [a.x_nm for a in other.scenario.aircraft] == [a.x_nm for a in sc.aircraft]


def test_static_levels_and_stand_in() -> None:
    exp = expand(parse_airspace_run({"levels": {"dynamic": False}, "duration_s": 60.0}), 1)
    pilots = {a.pilot for a in exp.scenario.aircraft if a.kind == "manned"}
    assert pilots == {"level0", "level1", "level2"}
    stand = expand(parse_airspace_run({"pilots": "level0", "duration_s": 60.0}), 1)
    assert {a.pilot for a in stand.scenario.aircraft if a.kind == "manned"} == {"level0"}
    assert np.array_equal(stand.assigned_levels, exp.assigned_levels)
    assert not stand.flown_levels.any()


def test_apply_mode_rejects_bad_input() -> None:
    sc = expand(parse_airspace_run({"duration_s": 60.0}), 0).scenario
    with pytest.raises(ValueError, match="responsibility mode"):
        apply_mode(sc, "nobody", "fasano", [0] * 188)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="levels for 188"):
        apply_mode(sc, "shared", "fasano", [0])


# ---------------------------------------------------------------- modes in flight


def test_uas_mode_manned_never_turn(tmp_path: Path) -> None:
    cols, summary = tracks(cfg_of("uas"), tmp_path)
    man = (cols["kind"] == MANNED) & cols["active"]
    for ident in np.unique(cols["id"][man]):
        h = cols["heading_rad"][man & (cols["id"] == ident)]
        assert np.max(np.abs(h - h[0])) <= 1e-12, ident
    assert summary["mean_deviation_nm_manned"] == 0.0
    # ...while the UAS did resolve: the conflict that gives a LoS in "manned" mode is avoided.
    assert summary["mean_deviation_nm_uas"] > 0.1
    assert summary["los_events_manned_uas"] == 0


def test_manned_mode_uas_fly_their_plan(tmp_path: Path) -> None:
    cfg = cfg_of("manned", 600.0)
    cols, _ = tracks(cfg, tmp_path)
    # Not vacuous: with the same traffic, UAS that resolve have to deviate.
    assert simulate_airspace(cfg_of("uas"), SEED).summary["mean_deviation_nm_uas"] > 0.1
    # Oracle: the same UAS alone in the sky (every manned aircraft removed) fly identically.
    exp = expand(cfg, SEED)
    data = exp.scenario.model_dump(mode="json", exclude_none=True)
    data["aircraft"] = [a for a in data["aircraft"] if a["kind"] == "uas"]
    alone = build_scenario(parse_scenario(data, "uas alone"))
    rec = ParquetRecorder(tmp_path / "alone.parquet", alone.ids, 1.0)
    res = simulate(alone.state, alone.plan, alone.params, alone.pilots, np.random.default_rng(0),
                   rec)  # fmt: skip
    rec.close()
    solo = {
        k: np.asarray(v) for k, v in pq.read_table(tmp_path / "alone.parquet").to_pydict().items()
    }
    built = build_scenario(exp.scenario)
    for ident in alone.ids:
        mine = cols["id"] == ident
        xyz = np.column_stack([cols[c][mine] for c in ("x_m", "y_m", "z_m")])
        ref = np.column_stack([solo[c][solo["id"] == ident] for c in ("x_m", "y_m", "z_m")])
        np.testing.assert_allclose(xyz, ref, rtol=0, atol=1e-6)
        # On the plan polyline within the capture radius plus the 1 s velocity lag at 340 kt.
        n = built.ids.index(ident)
        verts = np.vstack([built.plan.start[0, n], built.plan.waypoints[0, n]])
        act = cols["active"][mine]
        d, _ = polyline_distance(xyz[act], np.broadcast_to(verts, (int(act.sum()), *verts.shape)))
        assert m_to_nm(float(d.max())) < 0.5 + 200.0 / NM
    assert int(res.final_state.wp_index[0].max()) >= 1  # a waypoint was passed (a corner flown)


def test_shared_mode_uas_act(tmp_path: Path) -> None:
    _, shared = tracks(cfg_of("shared"), tmp_path)
    _, manned = tracks(cfg_of("manned"), tmp_path)
    assert manned["mean_deviation_nm_uas"] == 0.0  # first legs are straight: no SAA, no deviation
    assert shared["mean_deviation_nm_uas"] > 0.05


@pytest.mark.skipif(not TRAINED, reason="trained level-k policies not shipped yet")
@pytest.mark.parametrize("mode", ["shared", "manned"])
def test_manned_pilots_act(mode: str, tmp_path: Path) -> None:
    cols, summary = tracks(cfg_of(mode), tmp_path)
    man = (cols["kind"] == MANNED) & cols["active"]
    turned = 0
    for ident in np.unique(cols["id"][man]):
        h = cols["heading_rad"][man & (cols["id"] == ident)]
        turned += int(np.max(np.abs(np.angle(np.exp(1j * (h - h[0]))))) > 0.1)
    assert turned >= 1
    assert summary["mean_deviation_nm_manned"] > 0.0


# ---------------------------------------------------------------- determinism and run kind


def _strip(s: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in s.items() if k != "timings"}


def test_same_seed_same_summary() -> None:
    cfg = cfg_of("shared", record_every_s=None)
    a = simulate_airspace(cfg, 4).summary
    b = simulate_airspace(cfg, 4).summary
    c = simulate_airspace(cfg, 5).summary
    assert _strip(a) == _strip(b)
    assert a["aircraft"][0] != c["aircraft"][0]
    assert a["n_level1_assigned"] == 113 and a["timings"]["sim_s_per_wall_s"] > 0


def test_run_kind_ids_and_execution() -> None:
    kind = get_run_kind("airspace")
    base = kind.validate({"mode": "uas", "pilots": "level0", "duration_s": 30.0}, "t")
    assert base["resolver"] == "fasano" and base["traffic"]["n_manned"] == 188
    ids = {run_id(base, 1, "airspace"), run_id(base, 2, "airspace")}
    ids.add(run_id({**base, "mode": "shared"}, 1, "airspace"))
    ids.add(run_id(base, 1, "other"))
    assert len(ids) == 4 and run_id(base, 1, "airspace") == run_id(dict(base), 1, "airspace")
    plan = plan_responsibility(base, [0], ["uas"], ["fasano"])
    spec = plan.runs[0]
    assert spec.kind == "airspace" and spec.params == {"mode": "uas", "resolver": "fasano"}
    summary = execute_run(spec)
    assert summary["mode"] == "uas" and summary["duration_s"] == 30.0
    forged = RunSpec("0" * 20, spec.seed, spec.params, spec.config_json, spec.kind)
    with pytest.raises(ScenarioError, match="hashes to"):
        execute_run(forged)


# ---------------------------------------------------------------- the claims


def fs(lo: float, hi: float, n: int = 10) -> FigureStats:
    return FigureStats(n, 0.5 * (lo + hi), lo, hi)


def test_compare_less() -> None:
    assert compare_less(fs(1, 2), fs(3, 4)) == "holds"
    assert compare_less(fs(3, 4), fs(1, 2)) == "does not hold"
    assert compare_less(fs(1, 3), fs(2, 4)) == "inconclusive"
    assert compare_less(fs(1, 2), fs(2, 3)) == "inconclusive"  # touching intervals
    assert compare_less(fs(0, 0), fs(0, 0)) == "inconclusive"  # identical constants
    assert compare_less(FigureStats(1, 1.0, None, None), fs(5, 6)) == "inconclusive"
    assert compare_less(FigureStats(0, None, None, None), fs(5, 6)) == "inconclusive"
    assert paired_verdict(fs(0.1, 0.3)) == "holds"
    assert paired_verdict(fs(-0.3, -0.1)) == "does not hold"
    assert paired_verdict(fs(-0.1, 0.3)) == "inconclusive"
    assert paired_verdict(fs(0.0, 0.3)) == "inconclusive"  # touching 0
    assert paired_verdict(FigureStats(1, 0.2, None, None)) == "inconclusive"
    assert combine(["holds", "holds"]) == "holds"
    assert combine(["holds", "inconclusive"]) == "inconclusive"
    assert combine(["inconclusive", "does not hold"]) == "does not hold"
    assert combine([]) == "inconclusive"


def test_evaluate_claims_on_hand_made_numbers() -> None:
    r = "fasano"
    stats = {
        ("manned", r): {
            "mean_deviation_nm_manned": fs(2.0, 3.0),
            "mean_deviation_nm_uas": fs(0.0, 0.1),
            "mean_uas_flight_time_s": fs(100, 110),
            "los_events_manned_uas": fs(1.0, 3.0),
        },
        ("shared", r): {
            "mean_deviation_nm_manned": fs(1.0, 1.5),  # below manned: claim 1 holds
            "mean_deviation_nm_uas": fs(0.5, 1.5),  # overlaps uas: claim 2 inconclusive
            "mean_uas_flight_time_s": fs(120, 130),
            "los_events_manned_uas": fs(0.5, 2.0),  # overlaps manned: claim 4 inconclusive
        },
        ("uas", r): {
            "mean_deviation_nm_manned": fs(0.0, 0.0),
            "mean_deviation_nm_uas": fs(1.0, 2.0),
            "mean_uas_flight_time_s": fs(90, 95),  # below manned: claim 3 does not hold
            "los_events_manned_uas": fs(4.0, 5.0),
        },
    }
    got = {c.claim.key: c.verdict for c in evaluate_claims(stats, [r])}
    assert got == {
        "manned_deviation": "holds",
        "uas_deviation": "inconclusive",
        "uas_flight_time": "does not hold",
        "los": "inconclusive",
        **{c.key: "inconclusive" for c in ENCOUNTER_CLAIMS},  # no encounter figures given
    }
    assert [c.key for c in ALL_CLAIMS] == list(got) and ALL_CLAIMS[:4] == CLAIMS
    stats[("shared", r)]["los_events_manned_uas"] = fs(0.0, 0.5)
    assert evaluate_claims(stats, [r])[3].verdict == "holds"
    # Paired verdicts use the per-seed differences (higher - lower), not the marginals.
    paired = {
        ("mean_deviation_nm_uas", "uas", "shared", r): fs(0.1, 0.2),  # claim 2: holds
        ("mean_uas_flight_time_s", "shared", "manned", r): fs(5.0, 9.0),
        ("mean_uas_flight_time_s", "uas", "manned", r): fs(-9.0, -5.0),  # claim 3: does not
    }
    res = evaluate_claims(stats, [r], paired)
    assert [c.paired_verdict for c in res[:4]] == [
        "inconclusive",  # no paired data given for claim 1
        "holds",
        "does not hold",
        "inconclusive",
    ]
    assert [c.verdict for c in res[:4]] == ["holds", "inconclusive", "does not hold", "holds"]
    assert res[2].comparisons[1]["paired_verdict"] == "does not hold"
    del stats[("uas", r)]  # a mode not in the study: no data, never "holds"
    assert {c.verdict for c in evaluate_claims(stats, [r])[1:]} == {"inconclusive"}


def test_a_separation_claim_favours_the_larger_figure() -> None:
    """sense -1 (enc_separation): shared must have the widest closest approach."""
    r = "fasano"
    sep = "enc_mean_min_separation_norm"
    stats = {
        ("shared", r): {sep: fs(5.0, 6.0)},
        ("manned", r): {sep: fs(3.0, 4.0)},
        ("uas", r): {sep: fs(4.0, 4.5)},
    }
    rows = [
        {"mode": m, "resolver": r, "seed": s, sep: v + 0.1 * s}
        for s in range(5)
        for m, v in (("shared", 5.5), ("manned", 3.5), ("uas", 6.0))
    ]
    paired = paired_differences(rows, [r])
    # sense x (higher - lower): manned - shared = -2 -> +2 in the claim's favour
    assert paired[(sep, "manned", "shared", r)].mean == pytest.approx(2.0)
    assert paired[(sep, "uas", "shared", r)].mean == pytest.approx(-0.5)
    (res,) = [c for c in evaluate_claims(stats, [r], paired) if c.claim.key == "enc_separation"]
    assert res.verdict == "holds"  # shared's interval lies above both
    assert [c["paired_verdict"] for c in res.comparisons] == ["holds", "does not hold"]
    assert res.paired_verdict == "does not hold"


# ---------------------------------------------------------------- a small study


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


def test_small_study_runs_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "study"
    res = run_responsibility_study(out, quick=True, resolvers=["fasano"], pilots=PILOTS, n_jobs=1)
    assert (res.run.n_runs, res.run.n_done, res.run.n_failed) == (6, 6, 0)
    assert len(res.figures) == 4
    for path in res.figures.values():
        assert png_size(path) == (960, 600) and path.stat().st_size > 10_000
    doc = json.loads((out / "summary.json").read_text())
    assert doc["seeds"] == [0, 1] and doc["modes"] == list(MODES) and doc["n_complete"] == 6
    for g in doc["groups"]:
        assert g["n_runs"] == 2
        for f in (
            "mean_deviation_nm_manned",
            "mean_deviation_nm_uas",
            "mean_uas_flight_time_s",
            "los_events_manned_uas",
            "los_events_manned_manned",
        ):
            assert set(g["figures"][f]) == {"n", "mean", "ci95_low", "ci95_high"}
    assert [c["key"] for c in doc["claims"]] == [c.key for c in ALL_CLAIMS]
    verdicts = ("holds", "does not hold", "inconclusive")
    assert all(c["verdict"] in verdicts and c["paired_verdict"] in verdicts for c in doc["claims"])
    table = (out / "responsibility_table.md").read_text()
    assert table.count("| SAA1 |") == len(ALL_CLAIMS) + 3 and "**" in table
    # docs/results.md: only the "responsibility" section is written, figures copied.
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "results.md").write_text(
        "# Results\n\n<!-- BEGIN other -->\nkeep\n<!-- END other -->\n"
    )
    text = write_responsibility_docs(out, docs).read_text()
    assert "<!-- BEGIN other -->\nkeep\n<!-- END other -->" in text
    assert "<!-- BEGIN responsibility -->" in text and table.strip() in text
    assert len(list((docs / "figures").glob("responsibility_fig*.png"))) == 4
    # Resumable: a rerun computes nothing and reports the same numbers.
    again = run_responsibility_study(out, quick=True, resolvers=["fasano"], pilots=PILOTS, n_jobs=1)
    assert (again.run.n_skipped, again.run.n_done) == (6, 0)
    assert again.report["groups"] == doc["groups"]


def test_study_base_config_quick_and_overrides() -> None:
    base = study_base_config({"mode": "uas", "traffic": {"n_manned": 30}}, quick=True)
    assert "mode" not in base and "resolver" not in base
    assert base["traffic"]["n_manned"] == 30  # an explicit value beats --quick
    assert base["traffic"]["box_width_km"] == 300.0 and base["duration_s"] == 300.0
    assert study_base_config(None, duration_s=50.0)["duration_s"] == 50.0
    assert study_base_config(None, pilots="level0")["pilots"] == "level0"
    with pytest.raises(ScenarioError, match=r"traffic\.n_mannd"):
        study_base_config({"traffic": {"n_mannd": 3}})


# ---------------------------------------------------------------- sensitivity (--set)


def test_plan_with_sets_sweeps_configurations() -> None:
    from hasim.runner.sweep import SweepError

    base = study_base_config(None, quick=True, pilots="level0")
    plain = plan_responsibility(base, [0, 1], ["shared", "manned"], ["fasano"])
    again = plan_responsibility(base, [0, 1], ["shared", "manned"], ["fasano"], sets={})
    assert [r.run_id for r in plain.runs] == [r.run_id for r in again.runs]  # ids unchanged
    swept = plan_responsibility(
        base, [0, 1], ["shared", "manned"], ["fasano"], sets={"saa.lookahead_s": [20.0, 60.0]}
    )
    assert len(swept.runs) == 2 * 2 * 2 and len({r.run_id for r in swept.runs}) == 8
    assert list(swept.sets) == ["saa.lookahead_s", "mode", "resolver"]
    assert swept.runs[0].params == {"saa.lookahead_s": 20.0, "mode": "shared", "resolver": "fasano"}
    assert json.loads(swept.runs[-1].config_json)["saa"] == {"lookahead_s": 60.0}
    assert not {r.run_id for r in swept.runs} & {r.run_id for r in plain.runs}
    with pytest.raises(SweepError, match=r"saa\.lookahead_s=-1\.0.*lookahead_s"):
        plan_responsibility(base, [0], sets={"saa.lookahead_s": [-1.0]})
    with pytest.raises(SweepError, match="--set mode"):
        plan_responsibility(base, [0], sets={"mode": ["shared"]})
    with pytest.raises(SweepError, match="no values"):
        plan_responsibility(base, [0], sets={"traffic.uas.count": []})


def test_one_at_a_time_varies_each_path_around_the_base() -> None:
    from hasim.runner.sweep import SweepError
    from hasim.studies.responsibility.study import oat_combos

    base = study_base_config(None, quick=True, pilots="level0", preset="interaction")
    look, uas = base["saa"]["lookahead_s"], base["traffic"]["uas"]["count"]
    assert (look, uas) == (7.0, 30)
    sets = {"saa.lookahead_s": [20.0, 7.0, 60.0], "traffic.uas.count": [10]}
    plan = plan_responsibility(base, [0], ["shared"], ["fasano"], sets=sets, one_at_a_time=True)
    labels = [{k: v for k, v in r.params.items() if "." in k} for r in plan.runs]
    # the base first, then each path alone (the base's own 7.0 is not repeated)
    assert labels == [
        {"saa.lookahead_s": 7.0, "traffic.uas.count": 30},
        {"saa.lookahead_s": 20.0, "traffic.uas.count": 30},
        {"saa.lookahead_s": 60.0, "traffic.uas.count": 30},
        {"saa.lookahead_s": 7.0, "traffic.uas.count": 10},
    ]
    cfgs = [json.loads(r.config_json) for r in plan.runs]
    assert [(c["saa"]["lookahead_s"], c["traffic"]["uas"]["count"]) for c in cfgs] == [
        (7.0, 30), (20.0, 30), (60.0, 30), (7.0, 10)
    ]  # fmt: skip
    # the base configuration's runs are the plain study's runs (same ids)
    plain = plan_responsibility(base, [0], ["shared"], ["fasano"])
    assert plan.runs[0].run_id == plain.runs[0].run_id
    assert plan.sets["saa.lookahead_s"][0] == 7.0 and plan.sets["traffic.uas.count"][0] == 30
    product = plan_responsibility(base, [0], ["shared"], ["fasano"], sets=sets)
    assert len(product.runs) == 3 * 1
    assert oat_combos({"a": {"b": 1}}, ["a.b"], [[1, 2, 2]]) == [(1,), (2,)]
    with pytest.raises(SweepError, match=r"--set a\.c: the base config has no value"):
        oat_combos({"a": {"b": 1}}, ["a.c"], [[1]])


def test_sensitivity_study_judges_every_configuration(tmp_path: Path) -> None:
    kw: dict[str, Any] = {"quick": True, "resolvers": ["fasano"], "pilots": PILOTS, "n_jobs": 1}
    sens = run_responsibility_study(
        tmp_path / "sens", sets={"saa.lookahead_s": [20.0, 120.0]}, **kw
    )
    one = run_responsibility_study(tmp_path / "one", base={"saa": {"lookahead_s": 20.0}}, **kw)
    doc = json.loads((tmp_path / "sens" / "summary.json").read_text())
    assert [c["labels"] for c in doc["sensitivity"]] == [
        {"saa.lookahead_s": 20.0},
        {"saa.lookahead_s": 120.0},
    ]
    assert all(len(c["claims"]) == len(ALL_CLAIMS) * 1 and c["n_runs"] == 6
               for c in doc["sensitivity"])  # fmt: skip
    # the main table and figures are the first configuration's: the same as its own study
    strip = [{k: v for k, v in c.items()} for c in sens.report["claims"]]
    assert strip == one.report["claims"] and doc["configuration"] == {"saa.lookahead_s": 20.0}
    first = doc["sensitivity"][0]["claims"]
    assert [c["paired_verdict"] for c in first] == [
        c["paired_verdict"] for c in one.report["claims"]
    ]
    table = (tmp_path / "sens" / "sensitivity_table.md").read_text()
    assert table.count("| saa.lookahead_s=20.0 |") == len(ALL_CLAIMS)
    assert table.count("| saa.lookahead_s=120.0 |") == len(ALL_CLAIMS)
    assert png_size(tmp_path / "sens" / "sensitivity.png")[0] > 300
