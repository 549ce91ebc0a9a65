"""The claims per configuration: the sensitivity table and figure (issue 14, item 3).

A study run with ``--set PATH=V1,V2,...`` (:func:`hasim.studies.responsibility.study.
plan_responsibility`) has one *configuration* per combination of the swept run-config
fields (the UAS look-ahead ``saa.lookahead_s``, the zone, ``traffic.uas.count`` ...).
Every configuration is judged on its own runs exactly as the plain study is
(:func:`hasim.studies.responsibility.claims.evaluate_claims`, paired by seed), and
``sensitivity_table.md`` lists, per configuration, claim and resolver, the paired
verdict with its interval(s); ``sensitivity.png`` draws the verdicts as a grid, so
where a claim turns can be read at a glance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hasim.runner.results import GroupResult
from hasim.stats import FigureStats
from hasim.studies.responsibility.claims import (
    ALL_CLAIMS,
    DAA_FIGURES,
    EMPTY,
    SUMMARY_FIGURES,
    ClaimResult,
    evaluate_claims,
    paired_differences,
    resolver_label,
)
from hasim.viz.encounter_plots import save_png
from hasim.viz.study_plots import verdict_grid

__all__ = [
    "SENSITIVITY_FIGURE",
    "SENSITIVITY_TABLE",
    "ConfigClaims",
    "config_docs",
    "config_names",
    "evaluate_configs",
    "group_stats",
    "select",
    "select_groups",
    "sensitivity_markdown",
    "write_sensitivity",
]

SENSITIVITY_TABLE = "sensitivity_table.md"
"""The per-configuration verdicts (Markdown)."""
SENSITIVITY_FIGURE = "sensitivity.png"
"""The per-configuration verdicts as a grid."""


@dataclass(frozen=True)
class ConfigClaims:
    """The claims judged on one configuration's runs.

    Attributes:
        labels: swept path -> value of the configuration.
        claims: :func:`~hasim.studies.responsibility.claims.evaluate_claims`.
        n_runs: complete runs of the configuration.
    """

    labels: dict[str, Any]
    claims: tuple[ClaimResult, ...]
    n_runs: int

    @property
    def label(self) -> str:
        """``path=value, ...``."""
        return ", ".join(f"{k}={v}" for k, v in self.labels.items())


def config_names(sets: Mapping[str, Any]) -> list[str]:
    """The swept run-config paths of a study's ``sets`` (all but ``mode`` and ``resolver``)."""
    return [n for n in sets if n not in ("mode", "resolver")]


def select(items: Sequence[Mapping[str, Any]], labels: Mapping[str, Any]) -> list[Any]:
    """The items (rows, or groups' params) whose swept values are ``labels``."""
    return [x for x in items if all(x.get(k) == v for k, v in labels.items())]


def evaluate_configs(
    groups: Sequence[GroupResult],
    rows: Sequence[Mapping[str, Any]],
    names: Sequence[str],
    resolvers: Sequence[str],
) -> list[ConfigClaims]:
    """Judge the claims on every configuration (in the order its groups come)."""
    configs: list[dict[str, Any]] = []
    for g in groups:
        labels = {n: g.params[n] for n in names}
        if labels not in configs:
            configs.append(labels)
    out = []
    for labels in configs:
        mine = select_groups(groups, labels)
        stats = group_stats(mine)
        claims = evaluate_claims(
            stats, resolvers, paired_differences(select(rows, labels), resolvers)
        )
        out.append(ConfigClaims(labels, tuple(claims), sum(g.n_runs for g in mine)))
    return out


def select_groups(groups: Sequence[GroupResult], labels: Mapping[str, Any]) -> list[GroupResult]:
    """The groups whose swept values are ``labels``."""
    return [g for g in groups if all(g.params.get(k) == v for k, v in labels.items())]


def group_stats(groups: Sequence[GroupResult]) -> dict[tuple[str, str], dict[str, FigureStats]]:
    """(mode, resolver) -> :data:`SUMMARY_FIGURES` statistics of one configuration's groups
    (every claim's figure is among them)."""
    return {
        (str(g.params["mode"]), str(g.params["resolver"])): {
            f: g.figures.get(f, EMPTY)
            for f in (*SUMMARY_FIGURES, *(d for d in DAA_FIGURES if d in g.figures))
        }
        for g in groups
    }


def _cell(c: ClaimResult) -> str:
    diffs = []
    for comp in c.comparisons:
        d = FigureStats.from_doc(comp["paired"])
        if d.mean is None:
            diffs.append("no data")
        elif d.ci_low is None or d.ci_high is None:
            diffs.append(f"{d.mean:.3g}")
        else:
            diffs.append(f"{d.mean:+.3g} [{d.ci_low:+.3g}, {d.ci_high:+.3g}]")
    return f"**{c.paired_verdict}** " + "; ".join(diffs)


def sensitivity_markdown(configs: Sequence[ConfigClaims], resolvers: Sequence[str]) -> str:
    """``sensitivity_table.md``: paired verdict and difference(s) per configuration,
    claim and resolver (differences in the claim's favour are positive)."""
    lines = [
        "## Responsibility study: the claims per configuration (sensitivity)",
        "",
        "Each cell: the paired verdict over the configuration's seeds, then the paired "
        "difference(s) [95% interval], one per compared mode, positive in the claim's "
        'favour (docs/responsibility.md, "The paper\'s claims, computed").',
        "",
        "| Configuration | Runs | Claim | "
        + " | ".join(resolver_label(r) for r in resolvers)
        + " |",
        "|---|---|---|" + "---|" * len(resolvers),
    ]
    for cfg in configs:
        by = {(c.claim.key, c.resolver): c for c in cfg.claims}
        for claim in ALL_CLAIMS:
            cells = [_cell(by[(claim.key, r)]) for r in resolvers if (claim.key, r) in by]
            lines.append(
                f"| {cfg.label} | {cfg.n_runs} | {claim.text} ({claim.paper_figure}) | "
                + " | ".join(cells)
                + " |"
            )
    return "\n".join(lines) + "\n"


def write_sensitivity(
    root: Path, configs: Sequence[ConfigClaims], resolvers: Sequence[str]
) -> tuple[str, Path]:
    """The table's text and the figure (written into ``root``); the caller writes the
    table file with the study's other outputs."""
    rows = [cfg.label for cfg in configs]
    cols = [f"{claim.key} {resolver_label(r)}" for claim in ALL_CLAIMS for r in resolvers]
    by = [{(c.claim.key, c.resolver): c.paired_verdict for c in cfg.claims} for cfg in configs]
    grid = [[b.get((claim.key, r), "inconclusive") for claim in ALL_CLAIMS for r in resolvers]
            for b in by]  # fmt: skip
    fig = verdict_grid(grid, rows, cols, "Paired verdicts per configuration")
    path = root / SENSITIVITY_FIGURE
    save_png(fig, path)
    return sensitivity_markdown(configs, resolvers), path


def config_docs(configs: Sequence[ConfigClaims]) -> list[dict[str, Any]]:
    """JSON-ready verdicts per configuration (``summary.json`` ``sensitivity``)."""
    return [
        {
            "labels": cfg.labels,
            "n_runs": cfg.n_runs,
            "claims": [
                {
                    "key": c.claim.key,
                    "resolver": c.resolver,
                    "verdict": c.verdict,
                    "paired_verdict": c.paired_verdict,
                    "comparisons": list(c.comparisons),
                }
                for c in cfg.claims
            ],
        }
        for cfg in configs
    ]
