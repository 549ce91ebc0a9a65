"""The single-encounter study of paper Fig. 5 (issue 5; hasim.studies.encounters.study).

A small study (300 encounters, 10 nm, L0 vs L0 and L1 vs L0) runs in the default suite:
with a stand-in level-1 rule always, with the shipped trained level-1 policy when it can
be loaded. Also: Wilson and bootstrap intervals against published values, determinism,
the figure, the Parquet table, the CLI and the docs section writer.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
import typer
from matplotlib.image import imread
from typer.testing import CliRunner

import hasim.studies.encounters.study as es
from hasim.cli import encounters as enc_cli
from hasim.io import UserError
from hasim.pilots.base import PilotPolicy
from hasim.pilots.level0 import Level0
from hasim.pilots.registry import PilotSpec, PilotUnavailableError, get_pilot
from hasim.pilots.rules import VerticalRule
from hasim.scenarios.encounters import generate_encounters
from hasim.stats import bootstrap_mean_interval, mean_interval, wilson_interval
from hasim.studies.encounters import difficult as D
from hasim.studies.encounters.difficult import REASON_NAMES, DifficultResult
from hasim.studies.encounters.docs import PAPER, encounters_markdown
from hasim.studies.encounters.study import (
    EncounterStudyConfig,
    EncounterStudyResult,
    parse_pairing,
    run_encounter_study,
    study_duration_s,
)
from hasim.studies.encounters.summary import (
    dynamic_effects,
    encounters_table,
    pooled_rates,
    study_summary,
    summary_text,
    write_encounter_study,
)
from hasim.studies.results_doc import compare_rate, update_section
from hasim.units import nm_to_m

N_SMALL = 300


def stand_in(spec: PilotSpec) -> PilotPolicy:
    """Level-0 for level 0, the vertical rule for every other pilot."""
    if spec.name == "level0":
        return Level0()
    return VerticalRule(spec.horizon_nm or 10.0)


def _real_level1_available() -> str | None:
    try:
        get_pilot("level1", horizon_nm=10.0)
    except PilotUnavailableError as exc:
        return str(exc)
    return None


SMALL = EncounterStudyConfig(n=N_SMALL, horizons_nm=(10.0,), pairings=("L0vL0", "L1vL0"), seed=7)


@pytest.fixture(scope="module")
def small() -> EncounterStudyResult:
    return run_encounter_study(SMALL, stand_in)


@pytest.fixture(scope="module")
def small_summary(small: EncounterStudyResult) -> dict[str, Any]:
    return study_summary(small)


# -- intervals


def test_wilson_published_values() -> None:
    # Newcombe (1998), Stat. Med. 17:857, Table I: 81/263 and 15/148; 0/10 and 5/10 standard.
    assert wilson_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)
    assert wilson_interval(15, 148) == pytest.approx((0.0624, 0.1605), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(1.0 - 0.2775, abs=1e-4)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_bootstrap_mean_interval() -> None:
    x = np.random.default_rng(1).normal(size=400)
    a = bootstrap_mean_interval(x, seed=3)
    assert a == bootstrap_mean_interval(x, seed=3)  # a pure function of (values, seed)
    assert a is not None
    mean, lo, hi = a
    assert lo < mean < hi
    t = mean_interval(x)  # Student-t: for a normal sample the two widths agree closely
    assert t.ci_low is not None and t.ci_high is not None
    assert (hi - lo) == pytest.approx(t.ci_high - t.ci_low, rel=0.15)
    assert bootstrap_mean_interval([np.nan]) is None
    assert bootstrap_mean_interval([2.0]) == (2.0, 2.0, 2.0)


# -- configuration


def test_parse_pairing() -> None:
    p = parse_pairing("D2vL2")
    own, intr = p.specs(7.5)
    assert own == PilotSpec("dynamic", 7.5, 2, "belief") and intr == PilotSpec("level2", 7.5)
    assert parse_pairing("L1vL0").specs(5.0)[1] == PilotSpec("level0")
    for bad in ("L3vL0", "D0vL1", "L1-L0", "L1vL0x", ""):
        with pytest.raises(ValueError):
            parse_pairing(bad)
    with pytest.raises(ValueError):
        EncounterStudyConfig(pairings=("L1vL0", "L1vL0"))


def test_duration_covers_every_cpa() -> None:
    enc = generate_encounters(200, np.random.default_rng(0))
    d = study_duration_s(enc, 60.0)
    assert d == np.ceil(enc.t_cpa_s.max() + 60.0)
    assert np.all(enc.t_cpa_s + 60.0 <= d)


# -- the small study


def test_small_study_rates(small: EncounterStudyResult, small_summary: dict[str, Any]) -> None:
    rows = small_summary["results"]["10"]
    base, l1 = rows["L0vL0"], rows["L1vL0"]
    # The generator puts every encounter's horizontal CPA < 5 nm with |VMD| < 1000 ft, so
    # straight flight loses separation at the CPA; only the 1 s sampling can miss it: the
    # vertical gap changes by at most 0.5 s x 4000 ft/min = 17 ft within half a step, so
    # P(miss) <= 17/1000 (and the horizontal part is negligible). At n = 300 a rate below
    # 0.95 would be > 3.7 standard deviations below 0.983.
    assert base["los_rate"] >= 0.95
    # Any avoiding pilot must do clearly better at 10 nm, where every encounter here is
    # detected 13-20 s ahead (docs/difficult.md); the rule's rate is about 0.3.
    assert l1["los_rate"] < 0.8
    assert l1["los_rate"] < base["los_rate"]
    for r in (base, l1):
        lo, hi = r["los_rate_ci95"]
        assert lo <= r["los_rate"] <= hi
        assert r["n"] == N_SMALL
        assert r["los_count"] == round(r["los_rate"] * N_SMALL)
        assert r["n_regular"] + round(r["difficult_rate"] * N_SMALL) == N_SMALL
        if r["n_regular"]:
            reg = r["los_regular_count"] / r["n_regular"]
            assert r["los_rate_regular"] == pytest.approx(reg, abs=1e-6)  # JSON: 6 decimals
        assert 0.0 <= r["nmac_rate"] <= r["los_rate"]  # an NMAC is inside the LoS cylinder


def test_difficult_never_above_l0_vs_l0(
    small: EncounterStudyResult, small_summary: dict[str, Any]
) -> None:
    lab = small.labels[10.0]
    base = small.cases[(10.0, "L0vL0")]
    assert np.all(base.los[lab.difficult])  # straight flight is one joint sequence
    d = small_summary["difficult"]["10"]
    assert d["rate"] <= small_summary["results"]["10"]["L0vL0"]["los_rate"]
    rows = small_summary["results"]["10"].values()
    assert len({r["difficult_rate_joint"] for r in rows}) == 1  # one joint label per horizon
    assert sum(d["reasons"].values()) == N_SMALL


def test_per_pairing_labels_nest_between_the_joint_label_and_straight_flight(
    small: EncounterStudyResult, small_summary: dict[str, Any]
) -> None:
    """Fewer pilots acting, later: every joint-difficult encounter is difficult for L1vL0
    (own pilot only, from its own detection), and that one loses separation flying
    straight. With nobody responding (L0vL0) the label is exactly straight flight's LoS."""
    joint = small.labels[10.0].difficult
    own = small.pairing_labels[(10.0, "own")].difficult
    none = small.pairing_labels[(10.0, "none")]
    straight = small.cases[(10.0, "L0vL0")].los
    assert np.all(own[joint]) and np.all(straight[own])
    assert not np.any(none.reason == D.UNDECIDED)
    np.testing.assert_array_equal(none.difficult, straight)
    rows = small_summary["results"]["10"]
    assert rows["L1vL0"]["responders"] == "own" and rows["L0vL0"]["responders"] == "none"
    assert rows["L1vL0"]["difficult_rate"] >= rows["L1vL0"]["difficult_rate_joint"]
    assert rows["L0vL0"]["difficult_rate"] == rows["L0vL0"]["los_rate"]
    by = small_summary["difficult_by_responders"]["10"]
    assert set(by) == {"own", "none"} and by["own"]["count"] == int(own.sum())


def test_pooled_rows_and_paired_effects_worked_values(small: EncounterStudyResult) -> None:
    """Hand-set outcomes on the study's encounters: L1vL1 loses 0-3, D1vL1 loses 3-4;
    L2vL2 loses 10-15, D2vL2 loses 10; encounters 0 and 10 are difficult (both pilots
    respond). Counted by hand: over all, static 10 and dynamic 3 LoS, saved 8 (0-2,
    11-15), lost 1 (4), both 2 (3, 10); over the regular ones saved 7, lost 1, both 1."""
    n = N_SMALL
    los = {"L1vL1": [0, 1, 2, 3], "D1vL1": [3, 4], "L2vL2": list(range(10, 16)), "D2vL2": [10]}
    tmpl = small.cases[(10.0, "L1vL0")]
    cases = {}
    for p, idx in los.items():
        mask = np.zeros(n, bool)
        mask[idx] = True
        cases[(10.0, p)] = dataclasses.replace(tmpl, pairing=p, los=mask)
    diff = np.zeros(n, bool)
    diff[[0, 10]] = True
    label = dataclasses.replace(small.pairing_labels[(10.0, "own")], difficult=diff)
    res = dataclasses.replace(small, cases=cases, pairing_labels={(10.0, "both"): label})
    pooled = pooled_rates(res, 10.0)
    assert set(pooled) == {"level_k_vs_level_k", "dynamic_vs_level_k"}  # no L1vL0 here
    st, dy = pooled["level_k_vs_level_k"], pooled["dynamic_vs_level_k"]
    assert (st["n"], st["los_count"], st["n_regular"], st["los_regular_count"]) == (
        2 * n,
        10,
        2 * n - 4,
        8,
    )
    assert (dy["los_count"], dy["los_regular_count"]) == (3, 2)
    eff = dynamic_effects(res, 10.0)
    a, r = eff["pooled"]["all"], eff["pooled"]["regular"]
    assert (a["n"], a["static_los"], a["dynamic_los"]) == (2 * n, 10, 3)
    assert (a["saved"], a["lost"], a["lost_by_both"]) == (8, 1, 2)
    assert a["difference"] == pytest.approx(-7 / (2 * n), abs=1e-6)
    assert (r["n"], r["saved"], r["lost"], r["lost_by_both"]) == (2 * n - 4, 7, 1, 1)
    lo, hi = r["difference_ci95"]
    assert lo < r["difference"] < hi
    assert r["p_value"] == pytest.approx(2 * 9 / 256, abs=1e-6)  # exact McNemar, 1 of 8
    one = eff["D1vL1"]["all"]
    assert (one["n"], one["saved"], one["lost"], one["lost_by_both"]) == (n, 3, 1, 1)
    assert eff["D1vL1"]["static"] == ["L1vL1"] and eff["pooled"]["dynamic"] == ["D1vL1", "D2vL2"]


def test_study_is_deterministic(small: EncounterStudyResult) -> None:
    again = run_encounter_study(SMALL, stand_in)
    assert summary_text(study_summary(again)) == summary_text(study_summary(small))
    for key, out in small.cases.items():
        np.testing.assert_array_equal(out.min_h_m, again.cases[key].min_h_m)
    other = run_encounter_study(dataclasses.replace(SMALL, pairings=("L0vL0",), seed=8), stand_in)
    assert not np.array_equal(
        other.cases[(10.0, "L0vL0")].min_h_m, small.cases[(10.0, "L0vL0")].min_h_m
    )


def _same_labels(a: DifficultResult, b: DifficultResult) -> None:
    for f in dataclasses.fields(DifficultResult):
        np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


def test_parallel_study_equals_the_serial_one(small: EncounterStudyResult) -> None:
    """Labels and cases as tasks of one pool of two workers: the serial study's bits."""
    par = run_encounter_study(dataclasses.replace(SMALL, workers=2), stand_in)
    assert summary_text(study_summary(par)) == summary_text(study_summary(small))
    assert par.labels.keys() == small.labels.keys()
    assert par.pairing_labels.keys() == small.pairing_labels.keys()
    for h, lab in small.labels.items():
        _same_labels(par.labels[h], lab)
    for key, lab in small.pairing_labels.items():
        _same_labels(par.pairing_labels[key], lab)
    assert list(par.cases) == list(small.cases)
    for key, out in small.cases.items():
        np.testing.assert_array_equal(par.cases[key].min_h_m, out.min_h_m)
        np.testing.assert_array_equal(par.cases[key].final_alt_offset_m, out.final_alt_offset_m)
    assert any(lab.difficult.any() for lab in small.pairing_labels.values())


def test_real_level1_small_study() -> None:
    reason = _real_level1_available()
    if reason is not None:
        pytest.skip(f"shipped level-1 policy unavailable: {reason}")
    res = run_encounter_study(SMALL)
    rows = study_summary(res)["results"]["10"]
    assert rows["L0vL0"]["los_rate"] >= 0.95  # as above: pilots do not matter for L0 vs L0
    assert rows["L1vL0"]["los_rate"] < 0.8  # paper: 11.9% at 10 nm; 0.8 is deliberately loose


def test_outputs(
    small: EncounterStudyResult, small_summary: dict[str, Any], tmp_path: Path
) -> None:
    paths = write_encounter_study(small, tmp_path)
    assert json.loads(paths["summary.json"].read_text()) == small_summary
    timings = json.loads(paths["timings.json"].read_text())
    assert {"generate", "difficult_10", "simulate_10_L1vL0", "total"} <= set(timings["stages_s"])
    table = pq.read_table(paths["encounters.parquet"])
    assert table.num_rows == N_SMALL * 2
    t = table.to_pydict()
    for p, row in small_summary["results"]["10"].items():
        sel = [k for k, q in enumerate(t["pairing"]) if q == p]
        assert np.mean([t["los"][k] for k in sel]) == pytest.approx(row["los_rate"], abs=1e-6)
        assert [t["encounter"][k] for k in sel] == list(range(N_SMALL))
    hmd = np.asarray(t["hmd_nm"][:N_SMALL])
    assert np.all((hmd >= 0) & (hmd <= 5.0))
    assert set(t["difficult_reason"]) <= set(REASON_NAMES)
    img = imread(paths["fig5.png"])
    assert img.shape[:2] == (500, 1000)  # FIG5_SIZE_IN x DPI
    assert np.ptp(img[..., :3]) > 0.5  # not a single colour
    again = encounters_table(small)
    assert table.schema == again.schema
    for name in table.column_names:  # NaN (no detection) compares equal in place
        np.testing.assert_array_equal(table.column(name).to_numpy(), again.column(name).to_numpy())


# -- CLI and docs


def _app() -> typer.Typer:
    app = typer.Typer()
    enc_cli.register(app)
    return app


def test_cli_encounters(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(es, "default_pilot_factory", stand_in)
    out, docs = tmp_path / "study", tmp_path / "docs"
    args = ["encounters", "--n", "40", "--horizons", "10", "--pairings", "L0vL0,L1vL0"]
    res = CliRunner().invoke(
        _app(), [*args, "--out", str(out), "--write-docs", "--docs-dir", str(docs)]
    )
    assert res.exit_code == 0, res.output
    assert {"summary.json", "encounters.parquet", "fig5.png", "timings.json"} <= {
        p.name for p in out.iterdir()
    }
    text = (docs / "results.md").read_text()
    assert "<!-- BEGIN encounters -->" in text and "figures/encounters_fig5.png" in text
    assert (docs / "figures" / "encounters_fig5.png").is_file()
    for bad in (["--pairings", "L1xL0"], ["--horizons", "ten"], ["--pairings", "L1vL0,"]):
        res = CliRunner().invoke(_app(), ["encounters", "--n", "5", *bad, "--out", str(out)])
        assert isinstance(res.exception, UserError), res.output


def test_cli_generator_flags(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:

    monkeypatch.setattr(es, "default_pilot_factory", stand_in)
    out = tmp_path / "close"
    args = ["encounters", "--n", "30", "--horizons", "10", "--pairings", "L0vL0", "--out"]
    flags = ["--t-cpa-s", "20-60", "--min-range-nm", "3"]
    res = CliRunner().invoke(_app(), [*args, str(out), *flags])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    ep = doc["encounter_params_si"]
    assert (ep["t_cpa_min_s"], ep["t_cpa_max_s"]) == (20.0, 60.0)
    assert ep["min_range_m"] == pytest.approx(nm_to_m(3.0))
    assert doc["duration_s"] <= 60.0 + 60.0 + 1.0  # latest CPA (<= 60 s, cap 240) + 60 s
    assert "--t-cpa-s 20-60 --min-range-nm 3 --write-docs" in encounters_markdown(doc, "f.png")
    for bad in (["--t-cpa-s", "60-20"], ["--t-cpa-s", "ninety"], ["--min-range-nm", "-1"]):
        res = CliRunner().invoke(_app(), [*args, str(tmp_path / "bad"), *bad])
        assert isinstance(res.exception, UserError), res.output
        assert not (tmp_path / "bad").exists()


def test_update_section_keeps_the_rest(tmp_path: Path) -> None:
    path = tmp_path / "results.md"
    path.write_text("# Results\n\nintro\n\n<!-- BEGIN other -->\nkeep me\n<!-- END other -->\n")
    update_section(path, "encounters", "first")
    update_section(path, "encounters", "second")
    text = path.read_text()
    assert "keep me" in text and "intro" in text and "second" in text and "first" not in text
    assert text.count("<!-- BEGIN encounters -->") == 1


def test_compare_rate() -> None:
    assert compare_rate(0.119, 0.12, [0.10, 0.14]) == "agrees within the interval"
    assert compare_rate(0.119, 0.30, [0.27, 0.33]) == "higher by 18.1 points"
    assert compare_rate(0.412, 0.20, [0.18, 0.22]) == "lower by 21.2 points"
    assert compare_rate(0.1, None, None) == "not measured"


def test_encounters_markdown_is_computed(small_summary: dict[str, Any]) -> None:
    text = encounters_markdown(small_summary, "figures/x.png")
    row = small_summary["results"]["10"]["L1vL0"]
    verdict = compare_rate(PAPER["lk_lkm1_10nm"], row["los_rate"], row["los_rate_ci95"])
    assert f"L1vL0: {100 * row['los_rate']:.1f}%" in text
    assert verdict in text
    assert "![LoS rate by horizon and pairing](figures/x.png)" in text
