"""The ``encounters`` section of ``docs/results.md``: paper Fig. 5 beside our figures.

Paper IV-A numbers (Fig. 5 text, :data:`PAPER`): level-k vs level-(k-1) 96.6% at 5 nm,
11.9% at 10 nm; 82% (9.8/11.9) of the 10 nm violations in difficult encounters;
level-k vs level-k 41.2% at 10 nm; regular-encounter rate 11.1% -> 2.6% with dynamic
level-k at 10 nm. The explanations are fixed prose, but the figures they cite
(generator bounds, oracle reason counts) are read from the summary.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hasim.stats import wilson_interval
from hasim.studies.results_doc import RESULTS_FILE, ci_text, compare_rate, pct, update_section
from hasim.units import m_to_nm

__all__ = ["PAPER", "encounters_markdown", "write_encounters_docs"]

PAPER: dict[str, float] = {
    "lk_lkm1_5nm": 0.966,
    "lk_lkm1_10nm": 0.119,
    "difficult_10nm": 0.098,
    "difficult_share_of_los_10nm": 9.8 / 11.9,
    "lk_lk_10nm": 0.412,
    "regular_static_10nm": 0.111,
    "regular_dynamic_10nm": 0.026,
}
"""The paper's section IV-A numbers (fractions)."""


def _row(s: Mapping[str, Any], h: float, p: str) -> dict[str, Any] | None:
    row: dict[str, Any] | None = s["results"].get(f"{h:g}", {}).get(p)
    return row


def _claim(label: str, paper: float, ours: float | None, ci: Any, pairing: str) -> str:
    return (
        f"| {label} | {pct(paper)} | {pairing}: {pct(ours)} {ci_text(ci)} | "
        f"{compare_rate(paper, ours, ci)} |"
    )


def _claims(s: Mapping[str, Any]) -> list[str]:
    """The comparison table rows, one per (paper number, our pairing)."""
    out = ["| paper (IV-A) | paper | ours (95% interval) | verdict |", "|---|---|---|---|"]
    for h, key in ((5.0, "lk_lkm1_5nm"), (10.0, "lk_lkm1_10nm")):
        for p in ("L1vL0", "L2vL1"):
            r = _row(s, h, p)
            if r:
                lab = f"level-k vs level-(k-1), {h:g} nm"
                out.append(_claim(lab, PAPER[key], r["los_rate"], r["los_rate_ci95"], p))
    d = s["difficult"].get("10")
    if d:
        out.append(_claim("difficult share, 10 nm", PAPER["difficult_10nm"], d["rate"],
                          d["ci95"], "oracle"))  # fmt: skip
    for p in ("L1vL0", "L2vL1"):
        r = _row(s, 10.0, p)
        if r and r["los_count"]:
            lo, hi = wilson_interval(r["los_difficult_count"], r["los_count"])
            out.append(_claim("share of the 10 nm violations in difficult encounters",
                              PAPER["difficult_share_of_los_10nm"],
                              r["los_in_difficult_share"], [lo, hi], p))  # fmt: skip
    for p in ("L1vL1", "L2vL2"):
        r = _row(s, 10.0, p)
        if r:
            out.append(_claim("level-k vs level-k, 10 nm", PAPER["lk_lk_10nm"], r["los_rate"],
                              r["los_rate_ci95"], p))  # fmt: skip
    for p, key, lab in (
        ("L1vL1", "regular_static_10nm", "regular encounters, level-k vs level-k, 10 nm"),
        ("L2vL2", "regular_static_10nm", "regular encounters, level-k vs level-k, 10 nm"),
        ("D1vL1", "regular_dynamic_10nm", "regular encounters, dynamic level-k, 10 nm"),
        ("D2vL2", "regular_dynamic_10nm", "regular encounters, dynamic level-k, 10 nm"),
    ):
        r = _row(s, 10.0, p)
        if r:
            out.append(_claim(lab, PAPER[key], r["los_rate_regular"],
                              r["los_rate_regular_ci95"], p))  # fmt: skip
    return out


def _table(s: Mapping[str, Any]) -> list[str]:
    out = [
        "| horizon | pairing | LoS rate (95%) | LoS in difficult | regular LoS rate (95%) | NMAC |",
        "|---|---|---|---|---|---|",
    ]
    for h in s["horizons_nm"]:
        for p in s["pairings"]:
            r = _row(s, h, p)
            if r is None:
                continue
            out.append(
                f"| {h:g} nm | {p} | {pct(r['los_rate'])} {ci_text(r['los_rate_ci95'])} | "
                f"{pct(r['los_difficult_rate'])} | {pct(r['los_rate_regular'])} "
                f"{ci_text(r['los_rate_regular_ci95'])} | {pct(r['nmac_rate'])} |"
            )
    return out


def _why(s: Mapping[str, Any]) -> list[str]:
    """Explanations; every number in them is read from the summary."""
    ep = s["encounter_params_si"]
    out: list[str] = []
    d10, d5 = s["difficult"].get("10"), s["difficult"].get("5")
    if d10 and d10["rate"] is not None and d10["rate"] < PAPER["difficult_10nm"]:
        out.append(
            f"- **Difficult share at 10 nm** ({pct(d10['rate'])} against the paper's "
            f"{pct(PAPER['difficult_10nm'])}). Our generator (DESIGN 8.1) starts every "
            f"encounter at least {m_to_nm(ep['min_range_m']):g} nm apart and at least "
            f"{ep['t_cpa_min_s']:g} s before the CPA, so at a 10 nm horizon the pilots see the "
            "conflict a full 20 s window ahead, and two cooperating pilots can always resolve "
            "it (docs/difficult.md). The paper does not give its encounter distribution; a "
            "share like its own needs encounters that start inside the horizon or window."
        )
    if d5 and d5["rate"] is not None:
        out.append(
            f"- **5 nm.** {d5['reasons']['los_first']} of {s['n']} encounters lose separation "
            "before either pilot can detect the other (the 5 nm sphere reaches an intruder "
            "only inside 5 nm in 3-D); with the hopeless ones the difficult share at 5 nm is "
            f"{pct(d5['rate'])}."
        )
    a, b = _row(s, 10.0, "L1vL1"), _row(s, 10.0, "L1vL0")
    if a and b and a["los_rate"] is not None and b["los_rate"] is not None:
        rel = "above" if a["los_rate"] > b["los_rate"] else "not above"
        out.append(
            f"- **Level-k vs level-k.** At 10 nm L1 vs L1 ({pct(a['los_rate'])}) is {rel} "
            f"L1 vs L0 ({pct(b['los_rate'])}). The paper explains its high level-k vs "
            "level-k rate by the wrong assumption each pilot makes about the other; how much "
            "that costs depends on what the trained policies learnt, i.e. on training details "
            "the paper does not give (reward weights, network, data)."
        )
    text = (
        "- **Regular-encounter rates.** The paper does not say which bars its 11.1% and 2.6% "
        "are; we read them as level-k vs level-k against dynamic level-k vs level-k over the "
        "regular (non-difficult) encounters at 10 nm."
    )
    for static, dyn in (("L1vL1", "D1vL1"), ("L2vL2", "D2vL2")):
        a, b = _row(s, 10.0, static), _row(s, 10.0, dyn)
        if not (
            a and b and a["los_rate_regular"] is not None and b["los_rate_regular"] is not None
        ):
            continue
        ra, rb = a["los_rate_regular"], b["los_rate_regular"]
        word = "lower than" if rb < ra else ("higher than" if rb > ra else "equal to")
        ia, ib = a["los_rate_regular_ci95"], b["los_rate_regular_ci95"]
        apart = ib[1] < ia[0] or ib[0] > ia[1]
        text += (
            f" Ours: {dyn} {pct(rb)} is {word} {static} {pct(ra)} (the 95% intervals "
            f"{'do not overlap' if apart else 'overlap'})."
        )
    same = [
        (st, dy)
        for st, dy in (("L1vL1", "D1vL1"), ("L2vL2", "D2vL2"))
        if (a := _row(s, 10.0, st)) and (b := _row(s, 10.0, dy)) and _same(a, b)
    ]
    for st, dy in same:
        text += (
            f" {dy} and {st} have identical outcomes at 10 nm: a dynamic pilot of base level "
            f"{dy[1]} plays the best response min(m + 1, 2) to the intruder's most likely level "
            "m, which is level 2 again unless the intruder acts like level 0 (docs/pilots.md)."
            if dy[1] == "2"
            else f" {dy} and {st} have identical outcomes at 10 nm."
        )
    out.append(text)
    return out


_OUTCOME_KEYS = ("los_count", "los_regular_count", "nmac_count", "mean_min_horizontal_nm",
                 "mean_min_vertical_ft", "mean_time_in_los_s")  # fmt: skip


def _same(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """Two summary rows with the same outcome figures (their bootstrap seeds differ)."""
    return all(a[k] == b[k] for k in _OUTCOME_KEYS)


def _generator_flags(s: Mapping[str, Any]) -> str:
    """The ``--t-cpa-s`` / ``--min-range-nm`` flags when the summary's generator differs
    from the defaults (DESIGN 8.1), else ''."""
    from hasim.scenarios.encounters import EncounterParams

    ep, base = s.get("encounter_params_si", {}), EncounterParams()
    lo, hi = ep.get("t_cpa_min_s", base.t_cpa_min_s), ep.get("t_cpa_max_s", base.t_cpa_max_s)
    rng = ep.get("min_range_m", base.min_range_m)
    out = ""
    if (lo, hi) != (base.t_cpa_min_s, base.t_cpa_max_s):
        out += f" --t-cpa-s {lo:g}-{hi:g}"
    if rng != base.min_range_m:
        out += f" --min-range-nm {m_to_nm(rng):g}"
    return out


def encounters_markdown(s: Mapping[str, Any], figure_rel: str, command: str | None = None) -> str:
    """The ``encounters`` section from a study summary (figure link relative to docs/).

    ``command``: what produced the summary (default: the ``hasim encounters`` command).
    """
    if command is None:
        command = (
            f"hasim encounters --n {s['n']} --seed {s['seed']}{_generator_flags(s)} --write-docs"
        )
    lines = [
        "## Single encounters (paper Fig. 5)",
        "",
        f"`{command}`: {s['n']} random "
        f"encounters (seed {s['seed']}), shared by every pairing, {s['duration_s']:g} s each, "
        f"pilots: {s.get('pilots', 'trained policies')}. Cyan: LoS in encounters that are "
        "difficult to resolve (hasim.studies.encounters.difficult); bars: 95% Wilson intervals.",
        "",
        f"![LoS rate by horizon and pairing]({figure_rel})",
        "",
        *_table(s),
        "",
        "### Against the paper",
        "",
        *_claims(s),
        "",
        *_why(s),
    ]
    return "\n".join(lines) + "\n"


def write_encounters_docs(summary: Mapping[str, Any], docs_dir: Path) -> Path:
    """Draw Fig. 5 into ``docs/figures/encounters_fig5.png`` and write the section.

    The figure is a pure function of the summary, so it is drawn again, not copied.
    """
    from hasim.viz.encounter_plots import save_fig5

    fig_dir = Path(docs_dir) / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    save_fig5(summary, fig_dir / "encounters_fig5.png")
    path = Path(docs_dir) / RESULTS_FILE
    update_section(path, "encounters", encounters_markdown(summary, "figures/encounters_fig5.png"))
    return path
