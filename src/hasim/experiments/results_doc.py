"""``docs/results.md``: our encounter figures beside the paper's numbers (issue 5, item 4).

Each study owns one marked section of the file, ``<!-- BEGIN encounters -->`` ...
``<!-- END encounters -->`` (and ``scripted``); :func:`update_section` replaces only
that section and keeps everything else (other studies write theirs). Every number
and every verdict in a section is computed from the study's ``summary.json``:

* a paper rate *agrees* when it lies inside our 95% Wilson interval; otherwise the
  text says "higher/lower by X points" (our rate minus the paper's);
* the explanations are fixed prose, but the figures they cite (generator bounds,
  oracle reason counts) are read from the summary.

Paper IV-A numbers (Fig. 5 text): level-k vs level-(k-1) 96.6% at 5 nm, 11.9% at
10 nm; 82% (9.8/11.9) of the 10 nm violations in difficult encounters; level-k vs
level-k 41.2% at 10 nm; regular-encounter rate 11.1% -> 2.6% with dynamic level-k at
10 nm. Scripted (Figs. 6-17): no LoS except level-1 vs level-1 in scenario 1.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hasim.experiments.stats import wilson_interval
from hasim.io.atomic import atomic_write_text
from hasim.units import m_to_nm

__all__ = [
    "PAPER",
    "RESULTS_FILE",
    "compare_rate",
    "encounters_markdown",
    "scripted_markdown",
    "update_section",
    "write_encounters_docs",
    "write_scripted_docs",
]

RESULTS_FILE = "results.md"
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
PAPER_SCRIPTED_LOS: dict[tuple[str, str], bool] = {
    (s, c): (s, c) == ("s1", "L1vL1")
    for s in ("s1", "s2")
    for c in ("L1vL0", "L2vL1", "L1vL1", "D1vL1")
}
"""Paper IV-A: "no separation violation occurs except the level-1 vs level-1 case, for the
1st scenario" (and "similar observations" for the 2nd)."""
_HEADER = (
    "# Results\n\nSections between BEGIN/END markers are written by commands; do not edit them.\n"
)


def update_section(path: Path, name: str, body: str) -> None:
    """Replace (or append) the ``name`` section of ``path``; everything else is kept."""
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    text = path.read_text(encoding="utf-8") if path.exists() else _HEADER
    block = f"{begin}\n{body.rstrip()}\n{end}"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    if pattern.search(text):
        text = pattern.sub(lambda _: block, text, count=1)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text if text.endswith("\n") else text + "\n")


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100.0 * x:.1f}%"


def _ci(ci: Sequence[float | None] | None) -> str:
    if not ci or ci[0] is None or ci[1] is None:
        return "n/a"
    return f"[{100.0 * ci[0]:.1f}, {100.0 * ci[1]:.1f}]%"


def compare_rate(paper: float, ours: float | None, ci: Sequence[float | None] | None) -> str:
    """ "agrees within the interval" or "higher/lower by X points" (ours minus the paper's)."""
    if ours is None or not ci or ci[0] is None or ci[1] is None:
        return "not measured"
    if ci[0] <= paper <= ci[1]:
        return "agrees within the interval"
    word = "higher" if ours > paper else "lower"
    return f"{word} by {100.0 * abs(ours - paper):.1f} points"


def _row(s: Mapping[str, Any], h: float, p: str) -> dict[str, Any] | None:
    row: dict[str, Any] | None = s["results"].get(f"{h:g}", {}).get(p)
    return row


def _claim(label: str, paper: float, ours: float | None, ci: Any, pairing: str) -> str:
    return (
        f"| {label} | {_pct(paper)} | {pairing}: {_pct(ours)} {_ci(ci)} | "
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
                f"| {h:g} nm | {p} | {_pct(r['los_rate'])} {_ci(r['los_rate_ci95'])} | "
                f"{_pct(r['los_difficult_rate'])} | {_pct(r['los_rate_regular'])} "
                f"{_ci(r['los_rate_regular_ci95'])} | {_pct(r['nmac_rate'])} |"
            )
    return out


def _why(s: Mapping[str, Any]) -> list[str]:
    """Explanations; every number in them is read from the summary."""
    ep = s["encounter_params_si"]
    out: list[str] = []
    d10, d5 = s["difficult"].get("10"), s["difficult"].get("5")
    if d10 and d10["rate"] is not None and d10["rate"] < PAPER["difficult_10nm"]:
        out.append(
            f"- **Difficult share at 10 nm** ({_pct(d10['rate'])} against the paper's "
            f"{_pct(PAPER['difficult_10nm'])}). Our generator (DESIGN 8.1) starts every "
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
            f"{_pct(d5['rate'])}."
        )
    a, b = _row(s, 10.0, "L1vL1"), _row(s, 10.0, "L1vL0")
    if a and b and a["los_rate"] is not None and b["los_rate"] is not None:
        rel = "above" if a["los_rate"] > b["los_rate"] else "not above"
        out.append(
            f"- **Level-k vs level-k.** At 10 nm L1 vs L1 ({_pct(a['los_rate'])}) is {rel} "
            f"L1 vs L0 ({_pct(b['los_rate'])}). The paper explains its high level-k vs "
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
            f" Ours: {dyn} {_pct(rb)} is {word} {static} {_pct(ra)} (the 95% intervals "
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
        "difficult to resolve (hasim.experiments.difficult); bars: 95% Wilson intervals.",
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


def scripted_markdown(
    s: Mapping[str, Any], figures: Mapping[str, str], command: str = "hasim scripted --write-docs"
) -> str:
    """The ``scripted`` section; ``figures`` maps a PNG name to its link relative to docs/.

    ``command``: what produced the summary.
    """
    lines = [
        "## Scripted encounters (paper Figs. 6-17)",
        "",
        f"`{command}`; geometry and the choices behind it in "
        "`hasim.experiments.scripted` (scenario 1 starts 999 ft apart: at exactly 1000 ft "
        "two level aircraft are separated under the strict rule and nobody reacts; "
        "scenario 2 flies at 500 kt, the lowest round speed at which its geometry is a "
        f"conflict). Pilots: {s.get('pilots', 'trained policies')}.",
        "",
        "| scenario | case | min horizontal (nm) | min vertical (ft) | LoS | paper | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for sk, sc in s["scenarios"].items():
        for ck, c in sc["cases"].items():
            paper = PAPER_SCRIPTED_LOS.get((sk, ck))
            verdict = "n/a" if paper is None else ("agrees" if paper == c["los"] else "differs")
            lines.append(
                f"| {sk[1:]} | {c['label']} | {c['min_horizontal_nm']:.3f} | "
                f"{c['min_vertical_ft']:.0f} "
                f"| {'yes' if c['los'] else 'no'} | "
                f"{'n/a' if paper is None else ('yes' if paper else 'no')} | {verdict} |"
            )
    lines.append("")
    for sk, sc in s["scenarios"].items():
        det = sc["first_detection_s"]
        lines.append(
            f"Scenario {sk[1:]} ({sc['title']}): first detection at "
            f"{'never' if det is None else f'{det:g} s'}, oracle: "
            f"{'difficult' if sc['difficult'] else 'resolvable'} ({sc['difficult_reason']})."
        )
        lines.append("")
        order = [f"{sk}_{ck}_plan.png" for ck in sc["cases"]]
        order += [f"{sk}_horizontal.png", f"{sk}_vertical.png"]
        for name in order:
            if name in figures:
                lines.append(f"![{name}]({figures[name]})")
        lines.append("")
    return "\n".join(lines) + "\n"


def _copy_figures(src: Path, names: Sequence[str], docs_dir: Path, prefix: str) -> dict[str, str]:
    fig_dir = docs_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}
    for name in names:
        target = fig_dir / f"{prefix}{name}"
        shutil.copyfile(src / name, target)
        out[name] = f"figures/{target.name}"
    return out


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


def write_scripted_docs(summary: Mapping[str, Any], study_dir: Path, docs_dir: Path) -> Path:
    """Copy the scripted PNGs to ``docs/figures/scripted_*.png`` and write the section."""
    names = sorted(p.name for p in Path(study_dir).glob("s*.png"))
    links = _copy_figures(Path(study_dir), names, Path(docs_dir), "scripted_")
    path = Path(docs_dir) / RESULTS_FILE
    update_section(path, "scripted", scripted_markdown(summary, links))
    return path
