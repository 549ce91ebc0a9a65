"""Figures of the encounter studies: paper Fig. 5 and Figs. 6-17 (paper IV-A; DESIGN 9.1-9.2).

* :func:`fig5_figure`: LoS rate by distance horizon (groups) and pairing (bars). Each
  bar is stacked: the LoS in difficult-to-resolve encounters at the bottom in cyan (as
  the paper's Fig. 5), the LoS in regular encounters above it in the pairing's colour;
  the bar's total carries the Wilson 95% interval of the LoS rate (DESIGN 7).
* :func:`trajectory_figure`: the horizontal projection of a scripted run (paper
  Figs. 6-9, 12-15): a 5 nm grid, start circles, destination stars, and each track
  coloured by the level the pilot flew (level 0 black, 1 red, 2 green, as the paper),
  with a square at the aircraft's position every ``marker_every_s`` and at every change
  of level (a level flown for one decision period shows).
* :func:`distance_figure`: horizontal or vertical distance versus time of the cases
  of one scenario on one axes, with the separation minimum drawn (paper Figs. 10-11,
  16-17).

Everything is drawn with Matplotlib's object API on an Agg canvas (no pyplot state) and
written atomically as PNG. Inputs are plain arrays and the JSON-ready summaries, in the
units of the labels (nm, ft, s): the conversions happen in the callers.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from hasim.io.atomic import atomic_write_bytes
from hasim.types import FloatArray, IntArray

__all__ = [
    "DIFFICULT_COLOUR",
    "DPI",
    "FIG5_SIZE_IN",
    "LEVEL_COLOURS",
    "PLAN_SIZE_IN",
    "SCRIPTED_SIZE_IN",
    "distance_figure",
    "fig5_figure",
    "save_fig5",
    "save_png",
    "trajectory_figure",
]

DPI: int = 100
"""Resolution of every figure, dots per inch."""
FIG5_SIZE_IN: tuple[float, float] = (10.0, 5.0)
"""Fig. 5 size, inches: 1000 x 500 pixels."""
SCRIPTED_SIZE_IN: tuple[float, float] = (7.0, 5.0)
"""Distance-versus-time figures' size, inches: 700 x 500 pixels."""
PLAN_SIZE_IN: tuple[float, float] = (10.0, 4.0)
"""Horizontal-projection figures' size, inches: 1000 x 400 pixels (head-on tracks are long
and narrow; the axes keep equal scales)."""
DIFFICULT_COLOUR: str = "cyan"
"""The difficult share (paper Fig. 5)."""
LEVEL_COLOURS: dict[int, str] = {0: "black", 1: "red", 2: "green"}
"""Square colour by pilot level (paper Figs. 6-9)."""
BASELINE: str = "L0vL0"
"""The no-avoidance pairing, drawn in :data:`BASELINE_COLOUR`."""
BASELINE_COLOUR: str = "lightgrey"
_PAIRING_COLOURS: tuple[str, ...] = (
    "tab:red",
    "tab:orange",
    "tab:purple",
    "tab:brown",
    "tab:blue",
    "tab:olive",
    "tab:gray",
    "tab:pink",
)


def save_png(fig: Figure, path: str | Path, dpi: float = DPI) -> Path:
    """Render ``fig`` on an Agg canvas and write it as PNG (``dpi`` dots per inch) atomically."""
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def fig5_figure(summary: Mapping[str, Any], title: str | None = None) -> Figure:
    """Paper Fig. 5 from an encounter study's ``summary.json`` (fractions -> percent).

    Args:
        summary: the study summary (``results[h][pairing]`` rows with ``los_rate``,
            ``los_difficult_rate``, ``los_rate_ci95``).
        title: figure title (default: n encounters and seed).
    """
    horizons = [f"{h:g}" for h in summary["horizons_nm"]]
    pairings = list(summary["pairings"])
    fig = Figure(figsize=FIG5_SIZE_IN, dpi=DPI)
    ax = fig.add_subplot()
    n_p = len(pairings)
    width = 0.8 / n_p
    x0 = np.arange(len(horizons), dtype=float)
    for k, p in enumerate(pairings):
        rows = [summary["results"][h].get(p) for h in horizons]
        total = np.array([100.0 * (r["los_rate"] or 0.0) if r else np.nan for r in rows])
        diff = np.array([100.0 * (r["los_difficult_rate"] or 0.0) if r else np.nan for r in rows])
        lo = np.array([100.0 * r["los_rate_ci95"][0] if r else np.nan for r in rows])
        hi = np.array([100.0 * r["los_rate_ci95"][1] if r else np.nan for r in rows])
        x = x0 + (k - (n_p - 1) / 2.0) * width
        colour = BASELINE_COLOUR if p == BASELINE else _PAIRING_COLOURS[k % len(_PAIRING_COLOURS)]
        ax.bar(x, diff, width * 0.92, color=DIFFICULT_COLOUR, edgecolor="black", linewidth=0.4)
        ax.bar(
            x, total - diff, width * 0.92, bottom=diff, color=colour, edgecolor="black",
            linewidth=0.4, label=p,
        )  # fmt: skip
        err = np.vstack([total - lo, hi - total])
        ax.errorbar(x, total, yerr=err, fmt="none", ecolor="black", elinewidth=0.9, capsize=2)
        for xi, yi, top in zip(x, total, hi, strict=True):
            if np.isfinite(yi):
                ax.text(xi, top + 1.0, f"{yi:.1f}", ha="center", va="bottom", fontsize=6,
                        rotation=90)  # fmt: skip
    ax.bar([np.nan], [0.0], color=DIFFICULT_COLOUR, edgecolor="black", label="difficult share")
    ax.set_xticks(x0)
    ax.set_xticklabels([f"dst hor {h} nm" for h in horizons])
    ax.set_ylabel("separation violation rate (%)")
    ax.set_ylim(0.0, 112.0)
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)
    ax.legend(fontsize=8, ncol=n_p + 1, loc="upper center", bbox_to_anchor=(0.5, -0.07))
    ax.set_title(
        title
        or f"Separation violations in {summary['n']} random encounters "
        f"(seed {summary['seed']}; bars: 95% Wilson intervals)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def save_fig5(summary: Mapping[str, Any], path: str | Path) -> Path:
    """:func:`fig5_figure` written to ``path`` (PNG)."""
    return save_png(fig5_figure(summary), path)


def trajectory_figure(
    t_s: FloatArray,
    x_nm: FloatArray,
    y_nm: FloatArray,
    level: IntArray,
    active: np.ndarray,
    labels: Sequence[str],
    dest_nm: FloatArray,
    title: str,
    marker_every_s: float = 20.0,
    grid_nm: float = 5.0,
) -> Figure:
    """Horizontal projection of one run (paper Figs. 6-9).

    Args:
        t_s: (T,) snapshot times, s.
        x_nm, y_nm: (T, N) positions, nm (east, north).
        level: (T, N) pilot level flown at each snapshot (-1: none).
        active: (T, N) active flags (inactive snapshots are not drawn).
        labels: (N,) legend label of each aircraft (e.g. ``"A: level-1"``).
        dest_nm: (N, 2) destinations, nm.
        title: axes title.
        marker_every_s: spacing of the level squares along the tracks, s (a square is
            also drawn at every change of level).
        grid_nm: grid spacing, nm (paper: 5 nm).
    """
    fig = Figure(figsize=PLAN_SIZE_IN, dpi=DPI)
    ax = fig.add_subplot()
    step = max(1, round(marker_every_s / max(float(np.median(np.diff(t_s))), 1e-9)))
    if t_s.size < 2:
        step = 1
    for i, name in enumerate(labels):
        on = active[:, i]
        rows = np.nonzero(on)[0]
        # the track, each segment in the colour of the level flown at its start
        xy = np.stack([x_nm[rows, i], y_nm[rows, i]], axis=-1)
        seg_colours = [LEVEL_COLOURS.get(int(v), "grey") for v in level[rows[:-1], i]]
        ax.add_collection(
            LineCollection(list(np.stack([xy[:-1], xy[1:]], axis=1)), colors=seg_colours,
                           linewidths=1.4 if i == 0 else 1.0, alpha=0.6, zorder=1)
        )  # fmt: skip
        ax.plot(x_nm[0, i], y_nm[0, i], "o", mfc="none", mec="black", ms=9, zorder=3)
        ax.plot(dest_nm[i, 0], dest_nm[i, 1], "*", color="black", ms=12, zorder=3)
        changes = rows[1:][np.diff(level[rows, i]) != 0]  # a square at every change of level
        idx = np.union1d(np.union1d(rows[::step], rows[-1:]), changes)
        colours = [LEVEL_COLOURS.get(int(v), "grey") for v in level[idx, i]]
        size = 30.0 if i == 0 else 12.0  # later aircraft smaller, so overlapping tracks show
        ax.scatter(x_nm[idx, i], y_nm[idx, i], marker="s", s=size, c=colours, zorder=4 + i)
        ax.annotate(name, (x_nm[0, i], y_nm[0, i]), textcoords="offset points", xytext=(6, 8))
    for lv, colour in LEVEL_COLOURS.items():
        ax.scatter([], [], marker="s", c=colour, label=f"level {lv}")
    ax.plot([], [], "o", mfc="none", mec="black", label="start")
    ax.plot([], [], "*", color="black", label="destination")
    pts_x = np.concatenate([x_nm[active], dest_nm[:, 0]])
    pts_y = np.concatenate([y_nm[active], dest_nm[:, 1]])
    lo_x, hi_x = _grid_span(pts_x, grid_nm)
    lo_y, hi_y = _grid_span(pts_y, grid_nm)
    ax.set_xticks(np.arange(lo_x, hi_x + grid_nm / 2, grid_nm))
    ax.set_yticks(np.arange(lo_y, hi_y + grid_nm / 2, grid_nm))
    ax.set_xlim(lo_x, hi_x)
    ax.set_ylim(lo_y, hi_y)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.4)
    ax.set_xlabel("east (nm)")
    ax.set_ylabel("north (nm)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def _grid_span(v: FloatArray, grid: float) -> tuple[float, float]:
    """Grid-aligned limits around the values, at least one grid step wide."""
    lo = float(np.floor(np.min(v) / grid) * grid) - grid
    hi = float(np.ceil(np.max(v) / grid) * grid) + grid
    return lo, hi


def distance_figure(
    series: Mapping[str, tuple[FloatArray, FloatArray]],
    minimum: float,
    ylabel: str,
    title: str,
) -> Figure:
    """Distance versus time of several cases on one axes, the minimum drawn dashed.

    Args:
        series: case label -> (t in s, distance in the unit of ``ylabel``).
        minimum: the separation minimum in the same unit (5 nm or 1000 ft).
        ylabel: y axis label with the unit.
        title: axes title.
    """
    fig = Figure(figsize=SCRIPTED_SIZE_IN, dpi=DPI)
    ax = fig.add_subplot()
    for k, (label, (t, d)) in enumerate(series.items()):
        ax.plot(t, d, color=_PAIRING_COLOURS[k % len(_PAIRING_COLOURS)], label=label)
    ax.axhline(minimum, color="black", linestyle="--", linewidth=1.0, label=f"minimum {minimum:g}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
