"""The responsibility study's outputs: figures, ``summary.json``, the claims table (IV-B).

:func:`analyse_study` reads a (finished or interrupted) study directory, judges the
paper's claims (:mod:`hasim.studies.responsibility.claims`) and writes the four
figures of paper Figs. 18-21 (bars grouped by resolver, one bar per mode in the
paper's colours: manned responsible dark blue, shared blue, UAS responsible cyan),
``summary.json`` and ``responsibility_table.md`` (:func:`claims_markdown`);
:func:`write_responsibility_docs` puts the table and the figures into
``docs/results.md``.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hasim import __version__
from hasim.io import json_text
from hasim.io.atomic import atomic_write_text
from hasim.runner.results import aggregate, load_results
from hasim.scenarios.schema import SaaConfig
from hasim.stats import FigureStats
from hasim.studies.responsibility.claims import (
    DAA_FIGURES,
    EMPTY,
    FIGURES,
    SUMMARY_FIGURES,
    ClaimResult,
    Stats,
    evaluate_claims,
    paired_differences,
    resolver_label,
)
from hasim.studies.responsibility.sensitivity import (
    SENSITIVITY_FIGURE,
    SENSITIVITY_TABLE,
    config_docs,
    config_names,
    evaluate_configs,
    group_stats,
    select,
    select_groups,
    write_sensitivity,
)
from hasim.studies.results_doc import RESULTS_FILE, update_section
from hasim.viz.encounter_plots import save_png
from hasim.viz.study_plots import DPI, bar_figure

__all__ = [
    "INTERACTION_TITLE",
    "MODE_COLOURS",
    "MODE_LABELS",
    "SUMMARY_FILE",
    "TABLE_FILE",
    "analyse_study",
    "claims_markdown",
    "fmt_stats",
    "plot_responsibility",
    "retitle",
    "write_responsibility_docs",
    "write_sensitivity_docs",
]

SUMMARY_FILE = "summary.json"
"""The study's report (per mode x resolver statistics, claim verdicts)."""
TABLE_FILE = "responsibility_table.md"
"""The claims table (Markdown, for docs/results.md)."""

MODE_COLOURS: dict[str, str] = {"manned": "darkblue", "shared": "blue", "uas": "cyan"}
"""Bar colours of the modes (paper IV-B: dark blue, blue, cyan)."""
MODE_LABELS: dict[str, str] = {
    "manned": "manned aircraft responsible",
    "shared": "shared",
    "uas": "UAS responsible",
}
"""Legend entries of the modes."""


def plot_responsibility(
    stats: Stats,
    modes: Sequence[str],
    resolvers: Sequence[str],
    out_dir: str | Path,
    note: str = "",
) -> dict[str, Path]:
    """Write the four figures of paper Figs. 18-21 (:data:`FIGURES`) into ``out_dir``.

    Returns:
        figure -> PNG path.
    """
    out: dict[str, Path] = {}
    for figure, (title, unit, name) in FIGURES.items():
        values = {
            (m, r): stats.get((m, r), {}).get(figure, EMPTY) for m in modes for r in resolvers
        }
        fig = bar_figure(
            values, title, unit, modes, resolvers,
            group_labels=[resolver_label(r) for r in resolvers],
            series_labels=MODE_LABELS, colours=MODE_COLOURS, note=note,
        )  # fmt: skip
        out[figure] = save_png(fig, Path(out_dir) / name, dpi=DPI)
    return out


def _num(x: float | None) -> str:
    if x is None:
        return "-"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def fmt_stats(s: FigureStats) -> str:
    """``mean [low, high]`` (3 significant digits), ``mean (n = 1)``, or ``no data``."""
    if s.n == 0 or s.mean is None:
        return "no data"
    if s.ci_low is None or s.ci_high is None:
        return f"{_num(s.mean)} (n = {s.n})"
    return f"{_num(s.mean)} [{_num(s.ci_low)}, {_num(s.ci_high)}]"


def _unit(figure: str) -> str:
    """Unit of a figure from its name's suffix (``_norm``: separation minima)."""
    for suffix, unit in (("_norm", "(separation minima)"), ("_s", "s"), ("_nm", "nm")):
        if figure.endswith(suffix):
            return unit
    return ""


def claims_markdown(
    results: Sequence[ClaimResult],
    stats: Stats,
    modes: Sequence[str],
    resolvers: Sequence[str],
    notes: Sequence[str] = (),
) -> str:
    """``responsibility_table.md``: the claims beside our numbers, then every group's figures.

    Args:
        results: :func:`evaluate_claims`.
        stats: (mode, resolver) -> figure -> statistics.
        modes, resolvers: in table order.
        notes: lines printed under the title (study parameters, caveats).
    """
    lines = ["## Responsibility study: the paper's claims (IV-B, Figs. 18-21) on our numbers", ""]
    lines += [*(f"{n}" for n in notes), ""] if notes else []
    lines += [
        "Verdict (intervals): *holds* when the claimed mode's 95% interval lies entirely below "
        "the other mode's, *does not hold* when entirely above, *inconclusive* when they "
        "overlap (or a group has < 2 runs). Verdict (paired): the same seed flies the same "
        "traffic in every mode, so the 95% interval of the per-seed difference (other mode "
        "minus claimed mode; for a separation, claimed minus other) is above 0 (*holds*), "
        "below 0 (*does not hold*) or contains 0 (*inconclusive*); it removes the traffic's "
        "seed-to-seed variance. The *per encounter* claims use the manned-UAS encounters of "
        "each seed (the same pairs in every mode): the run's mean over them "
        '(docs/responsibility.md, "Manned-UAS encounters").',
        "",
        "| Paper claim | Resolver | Ours: mean [95% interval] | Paired difference "
        "[95% interval] | Verdict (intervals) | Verdict (paired) |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        c = r.claim
        unit = FIGURES.get(c.figure, ("", "", ""))[1] or _unit(c.figure)
        ours = "; ".join(
            f"{m} {fmt_stats(stats.get((m, r.resolver), {}).get(c.figure, EMPTY))}"
            for m in (c.lower, *c.higher)
        )
        diffs = "; ".join(
            (
                f"{comp['higher']} - {c.lower}: "
                if c.sense > 0
                else f"{c.lower} - {comp['higher']}: "
            )
            + fmt_stats(FigureStats.from_doc(comp["paired"]))
            for comp in r.comparisons
        )
        lines.append(
            f"| {c.text} ({c.paper_figure}) | {resolver_label(r.resolver)} | {ours} {unit} "
            f"| {diffs} | **{r.verdict}** | **{r.paired_verdict}** |"
        )
    lines += ["", "### Every group (mean [95% interval] over seeds)", ""]
    daa = [f for f in DAA_FIGURES if any(f in g for g in stats.values())]
    figures = (*SUMMARY_FIGURES, *daa)  # the DO-365 ones when the study ran with [daa]
    head = ["Resolver", "Mode", *figures]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for res in resolvers:
        for m in modes:
            cells = [fmt_stats(stats.get((m, res), {}).get(f, EMPTY)) for f in figures]
            lines.append(f"| {resolver_label(res)} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def analyse_study(
    out_dir: str | Path,
) -> tuple[dict[str, Any], dict[str, Path], list[ClaimResult]]:
    """Figures, ``summary.json`` and ``responsibility_table.md`` of a study directory.

    Works on a finished or interrupted study (the complete runs are used).

    Returns:
        (the summary document, figure -> PNG path, the claim verdicts).

    Raises:
        hasim.runner.study.StudyError: not a study directory.
    """
    root = Path(out_dir)
    doc, table = load_results(root)
    modes = list(doc["sets"]["mode"])
    resolvers = list(doc["sets"]["resolver"])
    rows = [] if table is None else table.to_pylist()
    all_groups = aggregate(root)
    names = config_names(doc["sets"])
    # a sensitivity study: the figures and the main table are those of its first
    # configuration; every configuration's verdicts go to sensitivity_table.md
    first = {n: doc["sets"][n][0] for n in names}
    groups = select_groups(all_groups, first)
    rows = select(rows, first)
    stats = group_stats(groups)
    group_docs = []
    for g in groups:
        key = (str(g.params["mode"]), str(g.params["resolver"]))
        group_docs.append(
            {
                "mode": key[0],
                "resolver": key[1],
                "resolver_label": resolver_label(key[1]),
                "n_runs": g.n_runs,
                "n_failed": g.n_failed,
                "n_pending": g.n_pending,
                "figures": {f: s.as_doc() for f, s in stats[key].items()},
            }
        )
    claims = evaluate_claims(stats, resolvers, paired_differences(rows, resolvers))
    base = doc.get("base_config", {})
    notes = _notes(base, len(doc.get("seeds", [])))
    figures = plot_responsibility(stats, modes, resolvers, root, "\n".join(notes))
    report: dict[str, Any] = {
        "study": "responsibility",
        "hasim_version": __version__,
        "modes": modes,
        "resolvers": resolvers,
        "seeds": doc.get("seeds", []),
        "pilots": base.get("pilots"),
        "duration_s": base.get("duration_s", "auto"),
        "base_config": base,
        "n_runs": len(doc["runs"]),
        "n_complete": sum(g["n_runs"] for g in group_docs),
        "n_failed": sum(g["n_failed"] for g in group_docs),
        "groups": group_docs,
        "claims": [_claim_doc(c) for c in claims],
        "figures": {f: p.name for f, p in figures.items()},
        "table": TABLE_FILE,
        "notes": notes,
    }
    if names:
        all_rows = [] if table is None else table.to_pylist()
        configs = evaluate_configs(all_groups, all_rows, names, resolvers)
        text, fig = write_sensitivity(root, configs, resolvers)
        atomic_write_text(root / SENSITIVITY_TABLE, text)
        figures["sensitivity"] = fig
        report["figures"]["sensitivity"] = fig.name
        report["configuration"] = first
        report["sensitivity"] = config_docs(configs)
        notes = [*notes, f"Figures and this table: the first configuration, {first}; every "
                 f"configuration's verdicts: {SENSITIVITY_TABLE}."]  # fmt: skip
        report["notes"] = notes
    atomic_write_text(root / SUMMARY_FILE, json_text(report))
    atomic_write_text(root / TABLE_FILE, claims_markdown(claims, stats, modes, resolvers, notes))
    return report, figures, claims


def _claim_doc(c: ClaimResult) -> dict[str, Any]:
    return {
        "key": c.claim.key,
        "claim": c.claim.text,
        "paper_figure": c.claim.paper_figure,
        "figure": c.claim.figure,
        "resolver": c.resolver,
        "resolver_label": resolver_label(c.resolver),
        "lower": c.claim.lower,
        "verdict": c.verdict,
        "paired_verdict": c.paired_verdict,
        "comparisons": list(c.comparisons),
    }


def _notes(base: Mapping[str, Any], n_seeds: int) -> list[str]:
    traffic = base.get("traffic", {})
    uas = traffic.get("uas", {})
    levels = base.get("levels", {})
    dur = base.get("duration_s")
    first = (
        f"Synthetic traffic: {traffic.get('n_manned')} manned aircraft + {uas.get('count')} UAS "
        f"in {traffic.get('box_width_km')} km x {traffic.get('box_length_km')} km; "
        f"{n_seeds} seeds per bar; duration {'auto' if dur is None else f'{dur:g} s'}."
    )
    if base.get("pilots") == "level0":
        second = (
            "PILOTS: LEVEL-0 STAND-IN. The trained level-k policies were not used: manned "
            "aircraft never manoeuvre, so 'manned' behaves like nobody resolving."
        )
    else:
        kind = "dynamic level-k" if levels.get("dynamic", True) else "static level-k"
        shares = "/".join(f"{100 * s:g}" for s in levels.get("shares", []))
        second = (
            f"Pilots: trained {kind}, level mix {shares} % of levels 0/1/2, "
            f"horizon {levels.get('horizon_nm')} nm."
        )
    saa = {**SaaConfig().model_dump(), **base.get("saa", {})}
    third = (
        f"UAS sense and avoid: look-ahead {saa['lookahead_s']:g} s, protected zone "
        f"{saa['zone_horizontal_nm']:g} nm / {saa['zone_vertical_ft']:g} ft."
    )
    return [first, second, third]


INTERACTION_TITLE = (
    "## Responsibility study on the interaction preset (pilots and UAS in the same "
    "encounters): the paper's claims on our numbers"
)
"""The heading of the interaction preset's table in the report and ``results.md``."""


def retitle(markdown: str, title: str) -> str:
    """``markdown`` with its first ``## `` heading replaced by ``title``."""
    lines = markdown.splitlines()
    for k, line in enumerate(lines):
        if line.startswith("## "):
            lines[k] = title
            break
    return "\n".join(lines) + "\n"


def write_responsibility_docs(
    study_dir: str | Path,
    docs_dir: str | Path,
    *,
    section: str = "responsibility",
    title: str | None = None,
    command: str = "`hasim study responsibility --write-docs` (docs/responsibility.md)",
) -> Path:
    """Copy the four figures to ``DOCS/figures/<section>_*.png`` and write the ``section``
    section of ``DOCS/results.md`` (the claims table, retitled with ``title`` if given,
    and the figures); a sensitivity study also gets a ``<section>_sensitivity`` part
    (its per-configuration table and verdict grid) in the same section.

    Only that section is replaced (:func:`hasim.studies.results_doc.update_section`).

    Raises:
        FileNotFoundError: the study has no table or figures yet (run it first).
    """
    src, docs = Path(study_dir), Path(docs_dir)
    table = (src / TABLE_FILE).read_text(encoding="utf-8")
    if title is not None:
        table = retitle(table, title)
    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    links = []
    for fig_title, _, name in FIGURES.values():
        shutil.copyfile(src / name, fig_dir / f"{section}_{name}")
        links.append(f"![{fig_title}](figures/{section}_{name})")
    body = f"{table.rstrip()}\n\nWritten by {command}.\n\n" + "\n".join(links) + "\n"
    if (src / SENSITIVITY_TABLE).is_file():
        body += "\n" + _sensitivity_part(src, fig_dir, section)
    path = docs / RESULTS_FILE
    update_section(path, section, body)
    return path


def _sensitivity_part(src: Path, fig_dir: Path, prefix: str) -> str:
    sens = (src / SENSITIVITY_TABLE).read_text(encoding="utf-8").rstrip()
    name = SENSITIVITY_FIGURE if prefix == "sensitivity" else f"{prefix}_{SENSITIVITY_FIGURE}"
    shutil.copyfile(src / SENSITIVITY_FIGURE, fig_dir / name)
    return f"{sens}\n\n![Paired verdicts per configuration](figures/{name})\n"


def write_sensitivity_docs(
    study_dir: str | Path, docs_dir: str | Path, *, section: str, command: str
) -> Path:
    """The ``section`` section of ``DOCS/results.md``: a sensitivity study's
    per-configuration table and verdict grid only (its base configuration's claims
    table is another study's section).

    Raises:
        FileNotFoundError: the study has no sensitivity table (not a ``--set`` study).
    """
    src, docs = Path(study_dir), Path(docs_dir)
    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    body = _sensitivity_part(src, fig_dir, section) + f"\nWritten by {command}.\n"
    path = docs / RESULTS_FILE
    update_section(path, section, body)
    return path
