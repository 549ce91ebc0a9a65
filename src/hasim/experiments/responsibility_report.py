"""The paper's claims on the responsibility study, judged on our numbers (paper IV-B).

Paper IV-B states four qualitative results (Figs. 18-21), for both SAA1 and SAA2:

1. manned aircraft deviate more from their trajectories when only they are responsible
   than when responsibility is shared;
2. UAS deviate more when only they are responsible than when it is shared;
3. UAS flight time is shortest when only manned aircraft are responsible;
4. separation violations are fewest when responsibility is shared (Fig. 21: between
   manned aircraft and UAS).

Each is a set of pairwise comparisons "mode A has a smaller figure than mode B". A
comparison *holds* when A's 95% interval of the mean lies entirely below B's, *does not
hold* when it lies entirely above, and is *inconclusive* when the intervals overlap
(or a group has fewer than 2 runs). A claim holds when all its comparisons hold and
does not hold when any does not. Nothing is hard-coded: :func:`evaluate_claims`
computes every verdict from the statistics.

The modes of one seed fly the same traffic, so the study also gives the *paired*
verdict (:func:`paired_verdict`): the 95% interval of the per-seed difference B - A
lies above 0 (holds), below 0 (does not hold) or contains 0 (inconclusive). It removes
the seed-to-seed variance of the traffic, which dominates the marginal intervals, and
is the sharper test of the two; both are reported. :func:`claims_markdown` writes
``responsibility_table.md``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from hasim import __version__
from hasim.experiments.results import FigureStats, aggregate, load_results, mean_interval
from hasim.io.atomic import atomic_write_text

__all__ = [
    "CLAIMS",
    "FIGURES",
    "RESOLVER_LABELS",
    "SUMMARY_FIGURES",
    "Claim",
    "ClaimResult",
    "Stats",
    "Verdict",
    "analyse_study",
    "claims_markdown",
    "combine",
    "compare_less",
    "evaluate_claims",
    "fmt_stats",
    "paired_verdict",
    "resolver_label",
    "write_responsibility_docs",
]

SUMMARY_FILE = "summary.json"
"""The study's report (per mode x resolver statistics, claim verdicts)."""
TABLE_FILE = "responsibility_table.md"
"""The claims table (Markdown, for docs/results.md)."""

RESOLVER_LABELS: dict[str, str] = {
    "fasano": "SAA1",
    "saa1": "SAA1",
    "mujumdar": "SAA2",
    "saa2": "SAA2",
    "mvp": "MVP",
}
"""Names of the resolvers in the paper's figures."""


def resolver_label(name: str) -> str:
    """``fasano`` -> ``SAA1``, ``mujumdar`` -> ``SAA2``, ``mvp`` -> ``MVP`` (else the name)."""
    return RESOLVER_LABELS.get(name, name)


Mode = Literal["manned", "shared", "uas"]
FIGURES: dict[str, tuple[str, str, str]] = {
    "mean_deviation_nm_manned": (
        "Average trajectory deviation of manned aircraft",
        "nm",
        "fig18_manned_deviation.png",
    ),
    "mean_deviation_nm_uas": (
        "Average trajectory deviation of UAS",
        "nm",
        "fig19_uas_deviation.png",
    ),
    "mean_uas_flight_time_s": ("UAS flight time", "s", "fig20_uas_flight_time.png"),
    "los_events_manned_uas": (
        "Separation violations between manned aircraft and UAS",
        "LoS events per run",
        "fig21_los_manned_uas.png",
    ),
}
"""The four figures of paper Figs. 18-21: row figure -> (title, unit, PNG file name)."""
SUMMARY_FIGURES: tuple[str, ...] = (
    *FIGURES,
    "mean_vertical_deviation_ft_manned",
    "mean_vertical_deviation_ft_uas",
    "los_events_manned_manned",
    "nmac_events_manned_uas",
    "uas_completed",
)
"""Figures reported per (mode, resolver) in the study's ``summary.json``."""
Verdict = Literal["holds", "does not hold", "inconclusive"]


@dataclass(frozen=True)
class Claim:
    """A qualitative claim of paper IV-B: ``lower`` has a smaller figure than every ``higher``."""

    key: str
    text: str
    figure: str
    lower: Mode
    higher: tuple[Mode, ...]
    paper_figure: str


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "manned_deviation",
        "Manned aircraft deviate more when only they are responsible than when it is shared",
        "mean_deviation_nm_manned",
        "shared",
        ("manned",),
        "Fig. 18",
    ),
    Claim(
        "uas_deviation",
        "UAS deviate more when only they are responsible than when it is shared",
        "mean_deviation_nm_uas",
        "shared",
        ("uas",),
        "Fig. 19",
    ),
    Claim(
        "uas_flight_time",
        "UAS flight time is shortest when only manned aircraft are responsible",
        "mean_uas_flight_time_s",
        "manned",
        ("shared", "uas"),
        "Fig. 20",
    ),
    Claim(
        "los",
        "Separation violations (manned-UAS) are fewest when responsibility is shared",
        "los_events_manned_uas",
        "shared",
        ("manned", "uas"),
        "Fig. 21",
    ),
)
"""The paper's four claims (IV-B), each checked per resolver."""


def compare_less(a: FigureStats, b: FigureStats) -> Verdict:
    """Judge the claim "a < b" on 95% intervals.

    ``"holds"`` when a's interval lies entirely below b's, ``"does not hold"`` when it
    lies entirely above, ``"inconclusive"`` when they overlap or touch, or when either
    has fewer than 2 values (no interval).
    """
    if a.ci_low is None or a.ci_high is None or b.ci_low is None or b.ci_high is None:
        return "inconclusive"
    if a.ci_high < b.ci_low:
        return "holds"
    if b.ci_high < a.ci_low:
        return "does not hold"
    return "inconclusive"


def paired_verdict(diff: FigureStats) -> Verdict:
    """Judge "a < b" on the 95% interval of the paired differences ``b - a``.

    ``"holds"`` when the interval lies entirely above 0, ``"does not hold"`` when
    entirely below, ``"inconclusive"`` when it contains or touches 0 or when there are
    fewer than 2 pairs.
    """
    if diff.ci_low is None or diff.ci_high is None:
        return "inconclusive"
    if diff.ci_low > 0.0:
        return "holds"
    if diff.ci_high < 0.0:
        return "does not hold"
    return "inconclusive"


def combine(verdicts: Sequence[Verdict]) -> Verdict:
    """All pairwise comparisons hold: holds; any does not hold: does not hold; else inconclusive."""
    if verdicts and all(v == "holds" for v in verdicts):
        return "holds"
    if any(v == "does not hold" for v in verdicts):
        return "does not hold"
    return "inconclusive"


@dataclass(frozen=True)
class ClaimResult:
    """A claim checked for one resolver.

    Attributes:
        claim: the claim.
        resolver: the resolver name.
        verdict: the combined verdict on the marginal intervals (:func:`compare_less`).
        comparisons: per higher mode: ``higher``, ``verdict``, ``paired_verdict`` and
            the paired difference ``paired`` = higher - lower over common seeds (``n``,
            ``mean``, ``ci95_low``, ``ci95_high``).
        paired_verdict: the combined verdict on the paired differences
            (:func:`paired_verdict`).
    """

    claim: Claim
    resolver: str
    verdict: Verdict
    comparisons: tuple[dict[str, Any], ...]
    paired_verdict: Verdict = "inconclusive"


_EMPTY = FigureStats(0, None, None, None)
Stats = Mapping[tuple[str, str], Mapping[str, FigureStats]]
"""(mode, resolver) -> figure -> statistics."""


def evaluate_claims(
    stats: Stats,
    resolvers: Sequence[str],
    paired: Mapping[tuple[str, str, str, str], FigureStats] | None = None,
) -> list[ClaimResult]:
    """Check :data:`CLAIMS` for every resolver (a mode missing from ``stats`` has no data).

    Args:
        stats: (mode, resolver) -> figure -> statistics of the runs.
        resolvers: resolvers to check, in order.
        paired: (figure, higher mode, lower mode, resolver) -> statistics of the per-seed
            difference higher - lower (for the paired verdicts; absent: inconclusive).
    """
    out = []
    for claim in CLAIMS:
        for res in resolvers:
            low = stats.get((claim.lower, res), {}).get(claim.figure, _EMPTY)
            comps: list[dict[str, Any]] = []
            verdicts: list[Verdict] = []
            pverdicts: list[Verdict] = []
            for hi in claim.higher:
                high = stats.get((hi, res), {}).get(claim.figure, _EMPTY)
                diff = (paired or {}).get((claim.figure, hi, claim.lower, res), _EMPTY)
                verdicts.append(compare_less(low, high))
                pverdicts.append(paired_verdict(diff))
                comps.append(
                    {
                        "higher": hi,
                        "verdict": verdicts[-1],
                        "paired_verdict": pverdicts[-1],
                        "paired": _stats(diff),
                    }
                )
            out.append(ClaimResult(claim, res, combine(verdicts), tuple(comps), combine(pverdicts)))
    return out


def _stats(s: FigureStats) -> dict[str, Any]:
    return {"n": s.n, "mean": s.mean, "ci95_low": s.ci_low, "ci95_high": s.ci_high}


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
        "minus claimed mode) is above 0 (*holds*), below 0 (*does not hold*) or contains 0 "
        "(*inconclusive*); it removes the traffic's seed-to-seed variance.",
        "",
        "| Paper claim | Resolver | Ours: mean [95% interval] | Paired difference "
        "[95% interval] | Verdict (intervals) | Verdict (paired) |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        c = r.claim
        unit = FIGURES.get(c.figure, ("", "", ""))[1]
        ours = "; ".join(
            f"{m} {fmt_stats(stats.get((m, r.resolver), {}).get(c.figure, _EMPTY))}"
            for m in (c.lower, *c.higher)
        )
        diffs = "; ".join(
            f"{comp['higher']} - {c.lower}: "
            + fmt_stats(
                FigureStats(
                    comp["paired"]["n"],
                    comp["paired"]["mean"],
                    comp["paired"]["ci95_low"],
                    comp["paired"]["ci95_high"],
                )
            )
            for comp in r.comparisons
        )
        lines.append(
            f"| {c.text} ({c.paper_figure}) | {resolver_label(r.resolver)} | {ours} {unit} "
            f"| {diffs} | **{r.verdict}** | **{r.paired_verdict}** |"
        )
    lines += ["", "### Every group (mean [95% interval] over seeds)", ""]
    head = ["Resolver", "Mode", *SUMMARY_FIGURES]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for res in resolvers:
        for m in modes:
            cells = [fmt_stats(stats.get((m, res), {}).get(f, _EMPTY)) for f in SUMMARY_FIGURES]
            lines.append(f"| {resolver_label(res)} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _paired(
    rows: Sequence[Mapping[str, Any]], resolvers: Sequence[str]
) -> dict[tuple[str, str, str, str], FigureStats]:
    """Per-seed differences (higher - lower mode) of every claim's figure."""
    value = {(r["mode"], r["resolver"], r["seed"]): r for r in rows}
    out: dict[tuple[str, str, str, str], FigureStats] = {}
    for claim in CLAIMS:
        for res in resolvers:
            for hi in claim.higher:
                diffs = []
                for (m, rr, seed), row in value.items():
                    low = value.get((claim.lower, res, seed))
                    if m != hi or rr != res or low is None:
                        continue
                    a, b = row.get(claim.figure), low.get(claim.figure)
                    if a is not None and b is not None:
                        diffs.append(float(a) - float(b))
                out[(claim.figure, hi, claim.lower, res)] = mean_interval(diffs)
    return out


def analyse_study(
    out_dir: str | Path,
) -> tuple[dict[str, Any], dict[str, Path], list[ClaimResult]]:
    """Figures, ``summary.json`` and ``responsibility_table.md`` of a study directory.

    Works on a finished or interrupted study (the complete runs are used).

    Returns:
        (the summary document, figure -> PNG path, the claim verdicts).

    Raises:
        hasim.experiments.study.StudyError: not a study directory.
    """
    from hasim.viz.study_plots import plot_responsibility

    root = Path(out_dir)
    doc, table = load_results(root)
    modes = list(doc["sets"]["mode"])
    resolvers = list(doc["sets"]["resolver"])
    rows = [] if table is None else table.to_pylist()
    groups = aggregate(root)
    stats: dict[tuple[str, str], dict[str, FigureStats]] = {}
    group_docs = []
    for g in groups:
        key = (str(g.params["mode"]), str(g.params["resolver"]))
        stats[key] = {
            f: g.figures.get(f, FigureStats(0, None, None, None)) for f in SUMMARY_FIGURES
        }
        group_docs.append(
            {
                "mode": key[0],
                "resolver": key[1],
                "resolver_label": resolver_label(key[1]),
                "n_runs": g.n_runs,
                "n_failed": g.n_failed,
                "n_pending": g.n_pending,
                "figures": {f: _stats_doc(s) for f, s in stats[key].items()},
            }
        )
    claims = evaluate_claims(stats, resolvers, _paired(rows, resolvers))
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
    atomic_write_text(root / SUMMARY_FILE, json.dumps(report, indent=2, allow_nan=False) + "\n")
    atomic_write_text(root / TABLE_FILE, claims_markdown(claims, stats, modes, resolvers, notes))
    return report, figures, claims


def _stats_doc(s: FigureStats) -> dict[str, Any]:
    return {"n": s.n, "mean": s.mean, "ci95_low": s.ci_low, "ci95_high": s.ci_high}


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
    return [first, second]


def write_responsibility_docs(study_dir: str | Path, docs_dir: str | Path) -> Path:
    """Copy the four figures to ``DOCS/figures/responsibility_*.png`` and write the
    ``responsibility`` section of ``DOCS/results.md`` (the claims table and the figures).

    Only that section is replaced (:func:`hasim.experiments.results_doc.update_section`).

    Raises:
        FileNotFoundError: the study has no table or figures yet (run it first).
    """
    import shutil

    from hasim.experiments.results_doc import RESULTS_FILE, update_section

    src, docs = Path(study_dir), Path(docs_dir)
    table = (src / TABLE_FILE).read_text(encoding="utf-8")
    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    links = []
    for title, _, name in FIGURES.values():
        shutil.copyfile(src / name, fig_dir / f"responsibility_{name}")
        links.append(f"![{title}](figures/responsibility_{name})")
    cmd = "`hasim study responsibility --write-docs` (docs/responsibility.md)"
    body = f"{table.rstrip()}\n\nWritten by {cmd}.\n\n" + "\n".join(links) + "\n"
    path = docs / RESULTS_FILE
    update_section(path, "responsibility", body)
    return path
