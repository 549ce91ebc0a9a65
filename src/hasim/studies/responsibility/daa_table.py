"""The DO-365 extension's table: a responsibility study run with ``daa.alerting``.

Beyond the paper (issue 17 item 7; docs/daa.md): per (mode, resolver) group, the mean
[95% interval] over seeds of each :data:`~hasim.studies.responsibility.claims.DAA_FIGURES`
figure (summed over the run's UAS), read from the study's ``summary.json``. The same
Markdown goes into ``hasim paper``'s report and docs/results.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hasim.stats import FigureStats
from hasim.studies.responsibility.claims import DAA_FIGURES, resolver_label
from hasim.studies.responsibility.report import fmt_stats

__all__ = ["CONTEXT_LABELS", "DAA_LABELS", "daa_markdown"]

DAA_LABELS: dict[str, str] = {
    "daa_lowc_s_uas": "loss of DAA well clear, s",
    "daa_lowc_events_uas": "LoWC events",
    "daa_alerted_uas": "UAS with a corrective alert",
    "daa_warning_s_uas": "time at warning, s",
    "daa_mean_alert_lead_s_uas": "alert lead time, s",
}
"""Column titles of :data:`DAA_FIGURES` (per run, summed over the UAS)."""

CONTEXT_LABELS: dict[str, str] = {
    "los_events_manned_uas": "manned-UAS LoS events (5 nm / 1000 ft)",
    "mean_deviation_nm_uas": "UAS mean deviation, nm",
}
"""The paper's figures shown beside them: the separation the DO-365 volume does not
protect, and how much the UAS manoeuvre (the ``daa_bands`` resolver acts on the DO-365
volumes only)."""


def daa_markdown(summary: Mapping[str, Any], heading: str) -> str:
    """The table of a study's DO-365 figures under ``heading`` (a ``##`` title)."""
    base = summary.get("base_config", {})
    alerting = (base.get("daa") or {}).get("alerting", "?")
    seeds = summary.get("seeds", [])
    span = f"{min(seeds)}-{max(seeds)}" if seeds else "none"
    n_uas = ((base.get("traffic") or {}).get("uas") or {}).get("count", 3)
    lines = [
        f"## {heading}",
        "",
        f"*Beyond the paper.* The {n_uas} UAS of the interaction preset (look-ahead "
        f"{(base.get('saa') or {}).get('lookahead_s', 'default')} s) alert with DO-365B "
        f"(`{alerting}`: DTHR 0.66 nmi, ZTHR 450 ft, TTHR 35 s; DAIDALUS's configuration, "
        "checked against DAIDALUS in docs/daa.md) against every other aircraft; per run, "
        f"summed over the UAS, mean [95% interval] over seeds {span}.",
        "",
        "| Mode | Resolver | "
        + " | ".join([*(DAA_LABELS[f] for f in DAA_FIGURES), *CONTEXT_LABELS.values()])
        + " |",
        "|" + "---|" * (2 + len(DAA_FIGURES) + len(CONTEXT_LABELS)),
    ]
    for g in summary.get("groups", []):
        figs = g.get("figures", {})
        cells = [
            fmt_stats(FigureStats.from_doc(figs[f])) if f in figs else "n/a"
            for f in (*DAA_FIGURES, *CONTEXT_LABELS)
        ]
        lines.append(
            f"| {g['mode']} | {resolver_label(g['resolver'])} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"
