"""The summary of one airspace run from its engine result (DESIGN 7 figures, levels).

Shared by the one-run path (:func:`hasim.studies.airspace.run.simulate_airspace`) and
the batched one (:func:`hasim.studies.airspace.batch.simulate_airspace_batch`), so
that both write the same keys in the same order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hasim import __version__
from hasim.dynamics.state import MANNED, UAS
from hasim.runner.runs import canonical_json
from hasim.studies.airspace.interaction import encounter_figures
from hasim.types import FloatArray
from hasim.units import m_to_nm

if TYPE_CHECKING:
    from hasim.sim.engine import SimResult
    from hasim.studies.airspace.run import AirspaceRunConfig, Expanded

__all__ = ["DAA_FIGURES", "daa_figures", "reference_config", "reference_key", "run_summary"]

_NOT_IN_REFERENCE: tuple[str, ...] = (
    "mode", "resolver", "pilots", "kernels", "record_every_s", "daa",
)  # fmt: skip
"""Run config fields the reference run does not depend on (every manned aircraft flies
level-0 there, nobody resolves, and the kernels give the same bits)."""


def reference_config(cfg: AirspaceRunConfig) -> dict[str, Any]:
    """The config without :data:`_NOT_IN_REFERENCE`: what the references of its seeds
    depend on (JSON)."""
    data: dict[str, Any] = cfg.model_dump(mode="json", exclude_none=True)
    for key in _NOT_IN_REFERENCE:
        data.pop(key, None)
    return data


def reference_key(cfg: AirspaceRunConfig, seed: int) -> str:
    """What the run's reference (:mod:`hasim.studies.airspace.interaction`) depends on:
    :func:`reference_config` and the seed (canonical JSON)."""
    return canonical_json({"config": reference_config(cfg), "seed": seed})


def _mean_nm(values: FloatArray) -> float | None:
    return round(m_to_nm(float(values.mean())), 6) if values.size else None


def run_summary(
    cfg: AirspaceRunConfig,
    seed: int,
    exp: Expanded,
    ids: tuple[str, ...],
    result: SimResult,
    encounters: list[dict[str, Any]],
    timings: dict[str, Any],
) -> dict[str, Any]:
    """The run's summary (``summary.json``) from its (W = 1) engine result.

    Keys: :func:`hasim.sim.summary.summarize`'s, plus ``mode``, ``resolver``, ``seed``,
    ``pilots``, ``duration_s``, ``duration_rule``, ``mean_extra_path_nm_manned``/``_uas``,
    ``uas_completion``, the level counts ``n_level{k}_assigned``/``n_level{k}``, each
    manned aircraft's ``assigned_level``/``level``, the scalar encounter figures
    (``n_encounters``, ``enc_*``) and the per-encounter rows ``encounters``
    (:mod:`hasim.studies.airspace.interaction`), and ``timings`` (as given).
    """
    out: dict[str, Any] = {
        "run": "airspace",
        "hasim_version": __version__,
        "mode": cfg.mode,
        "resolver": cfg.resolver,
        "seed": seed,
        "pilots": cfg.pilots,
        "traffic": "synthetic",
        "duration_s": exp.scenario.sim.duration_s,
        "duration_rule": exp.duration_rule,
    }
    out.update(result.summary(ids))
    m, kind = result.metrics, result.final_state.kind[0]
    n = len(ids)
    for label, code in (("manned", MANNED), ("uas", UAS)):
        out[f"mean_extra_path_nm_{label}"] = _mean_nm(m.extra_path_m[0, :n][kind[:n] == code])
    n_uas = int(np.sum(kind[:n] == UAS))
    out["n_uas"] = n_uas
    out["n_manned"] = n - n_uas
    out["uas_completion"] = out["uas_completed"] / n_uas if n_uas else None
    for k in range(3):
        out[f"n_level{k}_assigned"] = int(np.sum(exp.assigned_levels == k))
        out[f"n_level{k}"] = int(np.sum(exp.flown_levels == k))
    manned_ix = [i for i in range(n) if kind[i] == MANNED]
    for i, lvl_a, lvl_f in zip(manned_ix, exp.assigned_levels, exp.flown_levels, strict=True):
        out["aircraft"][i]["assigned_level"] = int(lvl_a)
        out["aircraft"][i]["level"] = int(lvl_f)
    out.update(encounter_figures(encounters))
    if result.daa is not None:
        out.update(daa_figures(result, ids))
    out["encounters"] = encounters
    out["timings"] = timings
    return out


DAA_FIGURES: tuple[str, ...] = (
    "daa_lowc_s_uas",
    "daa_lowc_events_uas",
    "daa_alerted_uas",
    "daa_warning_s_uas",
    "daa_mean_alert_lead_s_uas",
)
"""Scalar DO-365 figures of a run with ``[daa]``, summed over its UAS: seconds and events
of loss of DAA well clear, UAS that got a corrective alert, seconds at the warning level,
mean alert lead time (first LoWC minus first corrective alert, over the UAS that had
both; None when none did)."""


def daa_figures(result: SimResult, ids: tuple[str, ...]) -> dict[str, Any]:
    """:data:`DAA_FIGURES` and the per-UAS ``daa`` block of the run."""
    from hasim.runner.daa_out import daa_summary

    assert result.daa is not None
    block = daa_summary(result.daa, ids, result.daa_world)
    own = block["ownships"]
    leads = [o["alert_lead_s"] for o in own if o["alert_lead_s"] is not None]
    last = str(len(result.daa.params.alerting.alerter.levels))
    return {
        "daa_lowc_s_uas": round(sum(o["lowc_s"] for o in own), 6),
        "daa_lowc_events_uas": sum(o["lowc_events"] for o in own),
        "daa_alerted_uas": sum(1 for o in own if o["max_alert"] >= 2),
        "daa_warning_s_uas": round(sum(o["seconds_at_level"][last] for o in own), 6),
        "daa_mean_alert_lead_s_uas": round(sum(leads) / len(leads), 6) if leads else None,
        "daa": block,
    }
