"""Grouped bar charts with 95% error bars, as paper Figs. 18-21 draw them (paper IV-B).

Bars grouped along the x axis (e.g. by resolver: SAA1, SAA2, MVP), within each group
one bar per series (e.g. per responsibility mode), each with its 95% interval of the
mean as an error bar (DESIGN 7; :class:`hasim.stats.FigureStats`); a bar without
values is marked "no data", one without an interval (n < 2) has no error bar.
Matplotlib object API on an Agg canvas. What the bars mean (the study's figures,
colours and labels) is the caller's: :mod:`hasim.studies.responsibility.report`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from hasim.stats import FigureStats

__all__ = ["DPI", "FIG_SIZE_IN", "VERDICT_COLOURS", "bar_figure", "verdict_grid"]

FIG_SIZE_IN: tuple[float, float] = (6.4, 4.0)
"""Figure size, inches."""
DPI: int = 150
"""Resolution: 960 x 600 pixels."""


def _label(x: float) -> str:
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"


def bar_figure(
    values: Mapping[tuple[str, str], FigureStats],
    title: str,
    unit: str,
    series: Sequence[str],
    groups: Sequence[str],
    *,
    group_labels: Sequence[str] | None = None,
    series_labels: Mapping[str, str] | None = None,
    colours: Mapping[str, str] | None = None,
    note: str = "",
) -> Figure:
    """A grouped bar chart: ``groups`` along the x axis, one bar per ``series`` in each.

    Args:
        values: (series, group) -> statistics of the bar (missing: "no data").
        title, unit: title and y-axis unit.
        series, groups: bar and group order.
        group_labels: x tick labels (default the group names).
        series_labels: legend entry of each series (default its name).
        colours: bar colour of each series (default grey).
        note: small text under the axes (study parameters; lines split by newlines).
    """
    fig = Figure(figsize=FIG_SIZE_IN, dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colours, series_labels = colours or {}, series_labels or {}
    width = 0.8 / max(len(series), 1)
    x0 = np.arange(len(groups), dtype=np.float64)
    for k, mode in enumerate(series):
        xs = x0 - 0.4 + width * (k + 0.5)
        for x, res in zip(xs, groups, strict=True):
            s = values.get((mode, res), FigureStats(0, None, None, None))
            if s.mean is None:
                ax.text(x, 0.0, "no data", rotation=90, ha="center", va="bottom", fontsize=7)
                continue
            err = None
            if s.ci_low is not None and s.ci_high is not None:
                err = [[max(s.mean - s.ci_low, 0.0)], [max(s.ci_high - s.mean, 0.0)]]
            ax.bar(x, s.mean, width, color=colours.get(mode, "grey"), edgecolor="black",
                   lw=0.5, yerr=err, capsize=3, error_kw={"lw": 1.0})  # fmt: skip
            top = s.mean if s.ci_high is None else max(s.mean, s.ci_high)
            ax.annotate(_label(s.mean), (x, top), xytext=(0, 2), textcoords="offset points",
                        ha="center", va="bottom", fontsize=6)  # fmt: skip
    for mode in series:  # legend entries in series order
        ax.bar(np.nan, np.nan, color=colours.get(mode, "grey"), edgecolor="black",
               lw=0.5, label=series_labels.get(mode, mode))  # fmt: skip
    ax.set_xticks(x0, list(group_labels) if group_labels is not None else list(groups))
    ax.set_ylabel(unit)
    ax.set_title(title, fontsize=11)
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_axisbelow(True)
    ax.grid(True, axis="y", color="0.9", lw=0.5)
    ax.margins(y=0.12)
    handles, labels = ax.get_legend_handles_labels()
    n_note = note.count("\n") + 1 if note else 0
    bottom = 0.035 * n_note
    fig.legend(handles, labels, loc="lower center", ncol=len(series), fontsize=7,
               frameon=False, bbox_to_anchor=(0.5, bottom))  # fmt: skip
    if note:
        fig.text(0.01, 0.005, note, fontsize=5.5, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0.0, bottom + 0.06, 1.0, 1.0))
    return fig


VERDICT_COLOURS: dict[str, str] = {
    "holds": "#3a9d3a",
    "does not hold": "#c83c3c",
    "inconclusive": "#c8c8c8",
}
"""Cell colours of :func:`verdict_grid`."""


def verdict_grid(
    verdicts: Sequence[Sequence[str]],
    rows: Sequence[str],
    cols: Sequence[str],
    title: str,
) -> Figure:
    """A grid of verdicts (``"holds"``, ``"does not hold"``, ``"inconclusive"``): one row
    per configuration, one column per claim and resolver, the verdict in each cell.

    Args:
        verdicts: (rows, cols) verdict strings.
        rows, cols: the labels.
        title: the figure title.
    """
    n_r, n_c = len(rows), len(cols)
    fig = Figure(figsize=(max(6.0, 0.55 * n_c + 3.0), max(2.5, 0.45 * n_r + 2.2)))
    ax = fig.add_subplot(1, 1, 1)
    for i, row in enumerate(verdicts):
        for j, v in enumerate(row):
            ax.add_patch(_cell_patch(j, n_r - 1 - i, VERDICT_COLOURS.get(v, "white")))
            short = {"holds": "H", "does not hold": "N", "inconclusive": "?"}.get(v, "")
            ax.text(j + 0.5, n_r - 0.5 - i, short, ha="center", va="center", fontsize=8)
    ax.set_xlim(0, n_c)
    ax.set_ylim(0, n_r)
    ax.set_xticks(np.arange(n_c) + 0.5, list(cols), rotation=60, ha="right", fontsize=7)
    ax.set_yticks(np.arange(n_r) + 0.5, list(reversed(rows)), fontsize=8)
    ax.set_title(f"{title}\nH holds, N does not hold, ? inconclusive", fontsize=9)
    fig.tight_layout()
    return fig


def _cell_patch(x: float, y: float, colour: str) -> Rectangle:
    return Rectangle((x, y), 1.0, 1.0, facecolor=colour, edgecolor="white")
