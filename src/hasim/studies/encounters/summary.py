"""The files of the single-encounter study (paper Fig. 5; issue 5).

:func:`write_encounter_study` writes, each atomically:

* ``summary.json`` (:func:`study_summary`): per horizon and pairing the LoS rate with
  its Wilson 95% interval, the difficult share, the rate over regular (non-difficult)
  encounters, the NMAC rate, mean minimum separations with bootstrap intervals;
  byte-identical for the same configuration;
* ``encounters.parquet`` (:func:`encounters_table`): one row per encounter x horizon x
  pairing (generator draws, outcomes, the oracle's label and reason);
* ``fig5.png`` (:func:`hasim.viz.encounter_plots.save_fig5`);
* ``timings.json``: wall time per stage, kept out of the summary so that it stays
  deterministic.
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from hasim import __version__
from hasim.io import json_text
from hasim.io.atomic import atomic_write_bytes, atomic_write_text
from hasim.runner.study import parquet_bytes
from hasim.stats import bootstrap_mean_interval, paired_difference, wilson_interval
from hasim.studies.encounters.difficult import REASON_NAMES, DifficultResult
from hasim.studies.encounters.study import (
    CaseOutcome,
    EncounterStudyResult,
    parse_pairing,
    sim_seed,
)
from hasim.types import BoolArray, FloatArray
from hasim.units import m_to_ft, m_to_nm, mps_to_fpm, mps_to_kt, rad_to_deg

__all__ = [
    "FIGURE_FILE",
    "SUMMARY_FILE",
    "TABLE_FILE",
    "TIMINGS_FILE",
    "encounters_table",
    "study_summary",
    "summary_text",
    "write_encounter_study",
]

SUMMARY_FILE = "summary.json"
TABLE_FILE = "encounters.parquet"
FIGURE_FILE = "fig5.png"
TIMINGS_FILE = "timings.json"


def _num(x: float) -> float | None:
    """A finite float rounded to 6 decimals (stable JSON), else None."""
    return round(float(x), 6) if math.isfinite(float(x)) else None


def _rate(mask: BoolArray) -> dict[str, Any]:
    """Count, rate and Wilson 95% interval of a boolean sample (None when empty)."""
    n, k = int(mask.size), int(np.count_nonzero(mask))
    if n == 0:
        return {"count": 0, "rate": None, "ci95": None}
    lo, hi = wilson_interval(k, n)
    return {"count": k, "rate": _num(k / n), "ci95": [_num(lo), _num(hi)]}


def _mean(values: FloatArray, seed: list[int]) -> dict[str, Any]:
    """Mean and bootstrap 95% interval (None when no value is finite)."""
    out = bootstrap_mean_interval(values, seed)
    if out is None:
        return {"mean": None, "ci95": None}
    return {"mean": _num(out[0]), "ci95": [_num(out[1]), _num(out[2])]}


def _case_summary(
    out: CaseOutcome, difficult: BoolArray, joint: BoolArray, responders: str, seed: int
) -> dict[str, Any]:
    """The summary row of one (horizon, pairing) batch.

    ``difficult`` is the pairing's label (only its responding pilots act, each from its
    own first detection), ``joint`` the joint label (both act from either's detection).
    """
    los, reg = out.los, ~difficult
    all_, regular, nmac = _rate(los), _rate(los[reg]), _rate(out.nmac)
    both = int(np.count_nonzero(los & difficult))
    both_j = int(np.count_nonzero(los & joint))
    regular_j = _rate(los[~joint])
    bs = [*sim_seed(seed, out.pairing, out.horizon_nm)]
    mh = _mean(m_to_nm(out.min_h_m), [*bs, 1])
    mv = _mean(m_to_ft(out.min_v_m), [*bs, 2])
    wc: dict[str, Any] = {}
    if out.lowc is not None:  # the DO-365 well clear, beyond the paper (docs/daa.md)
        lw = _rate(out.lowc)
        wc = {"lowc_count": lw["count"], "lowc_rate": lw["rate"], "lowc_rate_ci95": lw["ci95"]}
    return {
        **wc,
        "n": int(los.size),
        "los_count": all_["count"],
        "los_rate": all_["rate"],
        "los_rate_ci95": all_["ci95"],
        "responders": responders,
        "difficult_rate": _num(float(difficult.mean())),
        "difficult_rate_joint": _num(float(joint.mean())),
        "los_difficult_count": both,
        "los_difficult_count_joint": both_j,
        "los_difficult_rate": _num(both / los.size),
        "los_in_difficult_share": _num(both / all_["count"]) if all_["count"] else None,
        "difficult_without_los": int(np.count_nonzero(difficult & ~los)),
        "n_regular": int(reg.sum()),
        "los_regular_count": regular["count"],
        "los_rate_regular": regular["rate"],
        "los_rate_regular_ci95": regular["ci95"],
        "los_rate_regular_joint": regular_j["rate"],
        "los_rate_regular_joint_ci95": regular_j["ci95"],
        "nmac_count": nmac["count"],
        "nmac_rate": nmac["rate"],
        "nmac_rate_ci95": nmac["ci95"],
        "mean_min_horizontal_nm": mh["mean"],
        "mean_min_horizontal_nm_ci95": mh["ci95"],
        "mean_min_vertical_ft": mv["mean"],
        "mean_min_vertical_ft_ci95": mv["ci95"],
        "mean_time_in_los_s": _num(float(out.time_in_los_s.mean())),
        "median_final_alt_offset_ft": _num(
            m_to_ft(float(np.median(np.abs(out.final_alt_offset_m))))
        ),
        "median_final_cross_offset_nm": _num(
            m_to_nm(float(np.median(np.abs(out.final_cross_offset_m))))
        ),
    }


def _label_summary(lab: DifficultResult) -> dict[str, Any]:
    """Share, interval, reason counts and search size of one difficult label."""
    d = _rate(lab.difficult)
    counts = np.bincount(lab.reason.astype(np.int64), minlength=len(REASON_NAMES))
    return {
        "count": d["count"],
        "rate": d["rate"],
        "ci95": d["ci95"],
        "reasons": {name: int(c) for name, c in zip(REASON_NAMES, counts, strict=True)},
        "nodes_evaluated": int(lab.n_nodes),
    }


POOLS: dict[str, tuple[str, ...]] = {
    "level_k_vs_level_k_minus_1": ("L1vL0", "L2vL1"),
    "level_k_vs_level_k": ("L1vL1", "L2vL2"),
    "dynamic_vs_level_k": ("D1vL1", "D2vL2"),
}
"""The paper's pooled rows (IV-A): each pools the encounters of its pairings."""
EFFECTS: dict[str, tuple[tuple[str, str], ...]] = {
    "D1vL1": (("L1vL1", "D1vL1"),),
    "D2vL2": (("L2vL2", "D2vL2"),),
    "pooled": (("L1vL1", "D1vL1"), ("L2vL2", "D2vL2")),
}
"""Dynamic against static level-k on the same encounters: (static, dynamic) pairings."""


def _pool_masks(res: EncounterStudyResult, h: float, pairings: tuple[str, ...]) -> Any:
    """(LoS, difficult) of the pairings' encounters, concatenated; None if one is missing."""
    if any((h, p) not in res.cases for p in pairings):
        return None
    los = np.concatenate([res.cases[(h, p)].los for p in pairings])
    diff = np.concatenate([res.label_for(h, p).difficult for p in pairings])
    return los, diff


def pooled_rates(res: EncounterStudyResult, h: float) -> dict[str, Any]:
    """The pooled rows at horizon ``h`` (:data:`POOLS`): LoS rate over all and over the
    regular encounters (each pairing's own label), with Wilson 95% intervals."""
    out: dict[str, Any] = {}
    for name, pairings in POOLS.items():
        masks = _pool_masks(res, h, pairings)
        if masks is None:
            continue
        los, diff = masks
        a, r = _rate(los), _rate(los[~diff])
        out[name] = {
            "pairings": list(pairings),
            "n": int(los.size),
            "los_count": a["count"],
            "los_rate": a["rate"],
            "los_rate_ci95": a["ci95"],
            "n_regular": int((~diff).sum()),
            "los_regular_count": r["count"],
            "los_rate_regular": r["rate"],
            "los_rate_regular_ci95": r["ci95"],
        }
    return out


def _effect_doc(static: BoolArray, dynamic: BoolArray) -> dict[str, Any]:
    e = paired_difference(static, dynamic)
    return {
        "n": e.n,
        "static_los": int(np.count_nonzero(static)),
        "dynamic_los": int(np.count_nonzero(dynamic)),
        "lost_by_both": e.both,
        "saved": e.a_only,
        "lost": e.b_only,
        "difference": _num(e.difference),
        "difference_ci95": [_num(e.ci_low), _num(e.ci_high)],
        "p_value": _num(e.p_value),
    }


def dynamic_effects(res: EncounterStudyResult, h: float) -> dict[str, Any]:
    """Dynamic against static level-k at horizon ``h``, paired on the same encounters
    (:data:`EFFECTS`; :func:`hasim.stats.paired_difference`): encounters saved (LoS
    static, not dynamic), lost, both; the rate difference with its exact interval and
    McNemar's p, over all encounters and over the regular ones (the pairings share the
    responders, so the same regular set)."""
    out: dict[str, Any] = {}
    for name, pairs in EFFECTS.items():
        static_masks = _pool_masks(res, h, tuple(s for s, _ in pairs))
        dynamic_masks = _pool_masks(res, h, tuple(d for _, d in pairs))
        if static_masks is None or dynamic_masks is None:
            continue
        (static, diff), (dynamic, _) = static_masks, dynamic_masks
        reg = ~diff
        out[name] = {
            "static": [s for s, _ in pairs],
            "dynamic": [d for _, d in pairs],
            "all": _effect_doc(static, dynamic),
            "regular": _effect_doc(static[reg], dynamic[reg]),
        }
    return out


def _hkey(h: float) -> str:
    """JSON key of a horizon: ``5``, ``7.5``, ``10``."""
    return f"{h:g}"


def study_summary(res: EncounterStudyResult) -> dict[str, Any]:
    """The JSON-ready summary (deterministic: no wall times; those go to timings.json).

    ``results[h][pairing]`` holds the rows of :func:`_case_summary`; ``difficult[h]``
    the joint label's share, interval and reason counts for horizon ``h`` (nm, as
    ``"10"``), ``difficult_by_responders[h][key]`` the per-pairing labels';
    ``pooled[h]`` the paper's pooled rows (:func:`pooled_rates`) and
    ``dynamic_effect[h]`` the paired comparison of dynamic and static level-k
    (:func:`dynamic_effects`).
    """
    cfg, enc = res.config, res.encounters
    difficult: dict[str, Any] = {}
    results: dict[str, Any] = {}
    by_responders: dict[str, Any] = {}
    for h, lab in res.labels.items():
        difficult[_hkey(h)] = _label_summary(lab)
        by_responders[_hkey(h)] = {
            key: _label_summary(v) for (hh, key), v in res.pairing_labels.items() if hh == h
        }
        results[_hkey(h)] = {}

    def row(case: tuple[tuple[float, str], CaseOutcome]) -> dict[str, Any]:
        (h, p), out = case
        own = res.label_for(h, p).difficult
        key = parse_pairing(p).responders_key
        return _case_summary(out, own, res.labels[h].difficult, key, cfg.seed)

    # the rows' bootstrap intervals (each from its own seeded generator) in threads:
    # numpy releases the GIL in their resampling, and the rows are the same bits
    cases = list(res.cases.items())
    with ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1))) as pool:
        rows = list(pool.map(row, cases))
    for ((h, p), _), r in zip(cases, rows, strict=True):
        results[_hkey(h)][p] = r
    ep = {
        k: _num(v) if isinstance(v, float) else v for k, v in asdict(cfg.encounter_params).items()
    }
    return {
        "study": "encounters",
        "hasim_version": __version__,
        "seed": cfg.seed,
        "n": cfg.n,
        "horizons_nm": [float(h) for h in cfg.horizons_nm],
        "pairings": list(cfg.pairings),
        "pilots": res.pilots,
        "duration_s": _num(res.duration_s),
        "post_cpa_s": _num(cfg.post_cpa_s),
        "encounter_acceptance": _num(enc.acceptance),
        "encounter_params_si": ep,
        "difficult": difficult,
        "difficult_by_responders": by_responders,
        "results": results,
        "pooled": {hk: pooled_rates(res, float(hk)) for hk in results},
        "dynamic_effect": {hk: dynamic_effects(res, float(hk)) for hk in results},
        "timings_file": TIMINGS_FILE,
    }


def encounters_table(res: EncounterStudyResult) -> pa.Table:
    """One row per encounter x horizon x pairing: ids, generator draws, outcomes."""
    enc = res.encounters
    w = enc.state.n_worlds
    draws: dict[str, Any] = {
        "own_speed_kt": mps_to_kt(enc.speed_mps[:, 0]),
        "intruder_speed_kt": mps_to_kt(enc.speed_mps[:, 1]),
        "own_heading_deg": rad_to_deg(enc.heading_rad[:, 0]),
        "intruder_heading_deg": rad_to_deg(enc.heading_rad[:, 1]),
        "rel_heading_deg": rad_to_deg(enc.rel_heading_rad[:, 0]),
        "own_vz_fpm": mps_to_fpm(enc.vz_mps[:, 0]),
        "intruder_vz_fpm": mps_to_fpm(enc.vz_mps[:, 1]),
        "hmd_nm": m_to_nm(enc.hmd_m[:, 0]),
        "miss_side": enc.miss_side[:, 0].astype(np.int8),
        "vmd_ft": m_to_ft(enc.vmd_m[:, 0]),
        "t_cpa_s": enc.t_cpa_s[:, 0],
        "cpa_alt_ft": m_to_ft(enc.cpa_alt_m),
        "initial_range_nm": m_to_nm(enc.initial_range_m[:, 0]),
    }
    parts = []
    for (h, p), out in res.cases.items():
        lab = res.labels[h]
        own = res.label_for(h, p)
        cols: dict[str, Any] = {
            "encounter": np.arange(w, dtype=np.int32),
            "seed": np.full(w, res.config.seed, np.int64),
            "horizon_nm": np.full(w, h),
            "pairing": pa.array([p] * w, pa.string()),
            **draws,
            "los": out.los,
            "los_events": out.los_events.astype(np.int32),
            "nmac": out.nmac,
            "time_in_los_s": out.time_in_los_s,
            "min_horizontal_nm": m_to_nm(out.min_h_m),
            "min_vertical_ft": m_to_ft(out.min_v_m),
            "difficult": own.difficult,
            "difficult_reason": pa.array([REASON_NAMES[r] for r in own.reason], pa.string()),
            "t_detect_s": own.t_detect_s,
            "difficult_joint": lab.difficult,
            "difficult_reason_joint": pa.array([REASON_NAMES[r] for r in lab.reason], pa.string()),
            "final_alt_offset_ft": m_to_ft(out.final_alt_offset_m),
            "final_cross_offset_nm": m_to_nm(out.final_cross_offset_m),
        }
        parts.append(pa.table(cols))
    return pa.concat_tables(parts)


def summary_text(summary: dict[str, Any]) -> str:
    """``summary.json``'s text (2-space indent, no NaN, trailing newline)."""
    return json_text(summary)


def write_encounter_study(res: EncounterStudyResult, out: Path) -> dict[str, Path]:
    """Write summary.json, encounters.parquet, fig5.png and timings.json into ``out``.

    Each file is written atomically (``out`` is created). Returns name -> path.
    """
    from hasim.viz.encounter_plots import save_fig5

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = study_summary(res)
    t0 = time.perf_counter()
    atomic_write_bytes(out / TABLE_FILE, parquet_bytes(encounters_table(res)))
    t1 = time.perf_counter()
    save_fig5(summary, out / FIGURE_FILE)
    t2 = time.perf_counter()
    atomic_write_text(out / SUMMARY_FILE, summary_text(summary))
    timings = {k: round(v, 4) for k, v in res.timings_s.items()}
    timings |= {"write_table": round(t1 - t0, 4), "write_figure": round(t2 - t1, 4)}
    sims = {f"{h:g}/{p}": o.sim_timings_s for (h, p), o in res.cases.items()}
    doc = {"stages_s": timings, "engine_split_s": sims, "n": res.config.n}
    atomic_write_text(out / TIMINGS_FILE, json.dumps(doc, indent=2) + "\n")
    names = (SUMMARY_FILE, TABLE_FILE, FIGURE_FILE, TIMINGS_FILE)
    return {name: out / name for name in names}
