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


def _pool(s: Mapping[str, Any], h: float, name: str) -> dict[str, Any] | None:
    row: dict[str, Any] | None = s.get("pooled", {}).get(f"{h:g}", {}).get(name)
    return row


def _claim(label: str, paper: float, ours: float | None, ci: Any, pairing: str) -> str:
    return (
        f"| {label} | {pct(paper)} | {pairing}: {pct(ours)} {ci_text(ci)} | "
        f"{compare_rate(paper, ours, ci)} |"
    )


def _share(r: Mapping[str, Any]) -> tuple[float | None, list[float] | None]:
    """Share of a row's violations in difficult encounters, with its Wilson interval."""
    if not r.get("los_count"):
        return None, None
    lo, hi = wilson_interval(r["los_difficult_count"], r["los_count"])
    return r["los_difficult_count"] / r["los_count"], [lo, hi]


def _claims(s: Mapping[str, Any]) -> list[str]:
    """The comparison table rows, one per (paper number, our pairing or pool)."""
    out = ["| paper (IV-A) | paper | ours (95% interval) | verdict |", "|---|---|---|---|"]
    for h, key in ((5.0, "lk_lkm1_5nm"), (10.0, "lk_lkm1_10nm")):
        lab = f"level-k vs level-(k-1), {h:g} nm"
        for p in ("L1vL0", "L2vL1"):
            if r := _row(s, h, p):
                out.append(_claim(lab, PAPER[key], r["los_rate"], r["los_rate_ci95"], p))
        if q := _pool(s, h, "level_k_vs_level_k_minus_1"):
            out.append(_claim(lab, PAPER[key], q["los_rate"], q["los_rate_ci95"], "pooled"))
    labels = s.get("difficult_by_responders", {}).get("10", {})
    for p in ("L1vL0", "L2vL1"):
        r = _row(s, 10.0, p)
        if r and (own := labels.get(r.get("responders"))):
            out.append(_claim("difficult share, 10 nm (the pairing's label)",
                              PAPER["difficult_10nm"], own["rate"], own["ci95"], p))  # fmt: skip
    for p in ("L1vL0", "L2vL1"):
        r = _row(s, 10.0, p)
        if r and r["los_count"]:
            share, ci = _share(r)
            out.append(_claim("share of the 10 nm violations in difficult encounters",
                              PAPER["difficult_share_of_los_10nm"], share, ci, p))  # fmt: skip
    for p in ("L1vL1", "L2vL2"):
        if r := _row(s, 10.0, p):
            out.append(_claim("level-k vs level-k, 10 nm", PAPER["lk_lk_10nm"], r["los_rate"],
                              r["los_rate_ci95"], p))  # fmt: skip
    if q := _pool(s, 10.0, "level_k_vs_level_k"):
        out.append(_claim("level-k vs level-k, 10 nm", PAPER["lk_lk_10nm"], q["los_rate"],
                          q["los_rate_ci95"], "pooled"))  # fmt: skip
    for name, key, lab in (
        ("level_k_vs_level_k", "regular_static_10nm", "regular encounters, level-k vs level-k"),
        ("dynamic_vs_level_k", "regular_dynamic_10nm", "regular encounters, dynamic level-k"),
    ):
        if q := _pool(s, 10.0, name):
            out.append(_claim(f"{lab}, 10 nm", PAPER[key], q["los_rate_regular"],
                              q["los_rate_regular_ci95"], "pooled"))  # fmt: skip
    return out


def _table(s: Mapping[str, Any]) -> list[str]:
    out = [
        "| horizon | pairing | LoS rate (95%) | difficult: pairing / joint | LoS in difficult "
        "| regular LoS rate (95%) | NMAC | final offset, median |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for h in s["horizons_nm"]:
        for p in s["pairings"]:
            r = _row(s, h, p)
            if r is None:
                continue
            off = "n/a"
            if r.get("median_final_alt_offset_ft") is not None:
                off = (
                    f"{r['median_final_alt_offset_ft']:.0f} ft, "
                    f"{r['median_final_cross_offset_nm']:.2f} nm"
                )
            out.append(
                f"| {h:g} nm | {p} | {pct(r['los_rate'])} {ci_text(r['los_rate_ci95'])} | "
                f"{pct(r['difficult_rate'])} / {pct(r.get('difficult_rate_joint'))} | "
                f"{pct(r['los_difficult_rate'])} | {pct(r['los_rate_regular'])} "
                f"{ci_text(r['los_rate_regular_ci95'])} | {pct(r['nmac_rate'])} | {off} |"
            )
    return out


def _p(p: float | None, eq: str = "") -> str:
    """A p-value as text: two significant digits, ``< 1e-4`` below that."""
    if p is None:
        return "n/a"
    return "< 1e-4" if p < 1e-4 else f"{eq}{p:.2g}"


def _effects(s: Mapping[str, Any]) -> list[str]:
    """Dynamic against static level-k on the same encounters (paired)."""
    eff = s.get("dynamic_effect", {})
    rows = []
    for h in s["horizons_nm"]:
        for e in eff.get(f"{h:g}", {}).values():
            for which in ("all", "regular"):
                x = e[which]
                lo, hi = x["difference_ci95"]
                rows.append(
                    f"| {h:g} nm | {' + '.join(e['dynamic'])} vs {' + '.join(e['static'])} | "
                    f"{which} | {x['n']} | {x['static_los']} | {x['dynamic_los']} | "
                    f"{x['saved']} | {x['lost']} | {100 * x['difference']:+.1f} "
                    f"[{100 * lo:+.1f}, {100 * hi:+.1f}] | {_p(x['p_value'])} |"
                )
    if not rows:
        return []
    return [
        "### Dynamic level-k against static, on the same encounters",
        "",
        "Saved: LoS with the static pilot, none with the dynamic one; lost: the other way "
        "round. Difference: dynamic minus static LoS rate, points, with its exact 95% "
        "interval (Clopper-Pearson on the discordant encounters) and McNemar's exact p.",
        "",
        "| horizon | comparison | encounters | n | static LoS | dynamic LoS | saved | lost "
        "| difference (95%) | p |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def _why(s: Mapping[str, Any]) -> list[str]:
    """Explanations; every number in them is read from the summary."""
    out: list[str] = []
    r10 = _row(s, 10.0, "L1vL0")
    by = s.get("difficult_by_responders", {}).get("10", {})
    if r10 and "own" in by:
        reasons = by["own"]["reasons"]
        out.append(
            f"- **Difficult share.** Each pairing is labelled with the pilots who respond "
            "(a level-0 pilot never manoeuvres), each acting only from its own first "
            "detection (docs/difficult.md). At 10 nm L1 vs L0 has "
            f"{pct(r10['difficult_rate'])} difficult encounters: {reasons['los_first']} lose "
            "separation before the level-1 pilot ever sees the intruder (most are overtaken "
            f"from behind its field of view) and {reasons['hopeless']} more cannot be "
            "resolved by any sequence of its actions. The joint label (both pilots act from "
            f"either's first detection) gives {pct(r10.get('difficult_rate_joint'))}: with "
            "two responders somebody always sees the conflict in time."
        )
    d5 = s.get("difficult_by_responders", {}).get("5", {}).get("own")
    if d5 and d5["rate"] is not None:
        out.append(
            f"- **5 nm.** {d5['reasons']['los_first']} of {s['n']} encounters lose separation "
            "before the responding pilot can detect the other (the 5 nm sphere reaches an "
            "intruder only inside 5 nm in 3-D); the difficult share of L1 vs L0 at 5 nm is "
            f"{pct(d5['rate'])}."
        )
    a, b = _row(s, 10.0, "L1vL1"), _row(s, 10.0, "L2vL2")
    if a and b and a["los_rate"] is not None and b["los_rate"] is not None:
        out.append(
            f"- **Level-k vs level-k.** At 10 nm L1 vs L1 loses separation in "
            f"{pct(a['los_rate'])} of the encounters and L2 vs L2 in {pct(b['los_rate'])}. "
            "Two level-1 pilots both avoid, and their learned vertical rule is "
            "complementary (each sees the other on the opposite side, docs/pilots.md); two "
            "level-2 pilots each expect the other to avoid, and keep their tracks: the "
            "wrong assumption the paper describes."
        )
    eff = s.get("dynamic_effect", {}).get("10", {}).get("pooled")
    q_s, q_d = _pool(s, 10.0, "level_k_vs_level_k"), _pool(s, 10.0, "dynamic_vs_level_k")
    if eff and q_s and q_d:
        x = eff["regular"]
        out.append(
            "- **Dynamic level-k.** Over the regular encounters at 10 nm the pooled rate "
            f"falls from {pct(q_s['los_rate_regular'])} (static) to "
            f"{pct(q_d['los_rate_regular'])} (dynamic): on the same encounters the dynamic "
            f"pilots save {x['saved']} and lose {x['lost']} (McNemar p {_p(x['p_value'], '= ')}). "
            "The paper reads 11.1% and 2.6%; its 11.1% are presumably the regular encounters "
            "of level-k vs level-k, as here."
        )
    return out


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
        "difficult to resolve for the pairing (hasim.studies.encounters.difficult); bars: 95% "
        "Wilson intervals. Final offset: the own aircraft's distance from its planned track "
        "and level at the end of the run.",
        "",
        f"![LoS rate by horizon and pairing]({figure_rel})",
        "",
        *_table(s),
        "",
        "### Against the paper",
        "",
        *_claims(s),
        "",
        *_effects(s),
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
