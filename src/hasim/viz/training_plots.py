"""Validation curves of the level-k training (docs/pilots.md, "Training").

One panel per level, one line per distance horizon: the validation LoS rate against
level k-1 after every growing-batch round, with its 95% Wilson band, the kept round
marked, and the round from which the convergence rule holds
(:func:`hasim.pilots.training.trainer.stable_round`). Plain data in; matplotlib object
API on an Agg canvas.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["Curve", "training_figure", "validation_figure"]

FIG_SIZE_IN: tuple[float, float] = (10.0, 4.0)
"""Figure size, inches (1000 x 400 pixels at 100 dpi)."""
COLOURS: tuple[str, ...] = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


@dataclass(frozen=True)
class Curve:
    """One training run's validation curve.

    Attributes:
        label: legend label (e.g. ``"10 nm"``).
        rate: (R,) validation LoS rate per round, fraction.
        low, high: (R,) its 95% interval.
        best: the kept round.
        stable: the first stable round (None: never).
    """

    label: str
    rate: Sequence[float]
    low: Sequence[float]
    high: Sequence[float]
    best: int
    stable: int | None


def training_figure(panels: Mapping[str, Sequence[Curve]], title: str = "") -> Figure:
    """The curves, one panel per key of ``panels`` (e.g. ``"level 1 vs level 0"``)."""
    fig = Figure(figsize=FIG_SIZE_IN, dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, max(len(panels), 1), sharey=True, squeeze=False)[0]
    for ax, (name, curves) in zip(axes, panels.items(), strict=False):
        for k, c in enumerate(curves):
            colour = COLOURS[k % len(COLOURS)]
            x = np.arange(len(c.rate))
            y = 100.0 * np.asarray(c.rate, dtype=float)
            ax.fill_between(x, 100.0 * np.asarray(c.low), 100.0 * np.asarray(c.high),
                            color=colour, alpha=0.15, lw=0)  # fmt: skip
            ax.plot(x, y, "-o", color=colour, ms=3, lw=1.2, label=c.label)
            ax.plot([c.best], [y[c.best]], "*", color=colour, ms=12, mec="black", mew=0.5)
            if c.stable is not None:
                ax.axvline(c.stable, color=colour, ls=":", lw=1.0)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("round")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("validation LoS vs level k-1 (%)")
    axes[0].plot([], [], "*", color="grey", mec="black", label="kept round")
    axes[0].plot([], [], ":", color="grey", label="stable from (rule)")
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def validation_figure(history: Mapping[tuple[int, float], Mapping[str, Any]]) -> Figure:
    """:func:`training_figure` of validation curves keyed by (level, horizon nm), each a
    mapping with ``rate``, ``low``, ``high``, ``best``, ``stable`` and ``n``
    (:func:`hasim.pilots.training.jobs.validation_history`): one panel per level."""
    panels: dict[str, list[Curve]] = {}
    for (level, h), c in sorted(history.items()):
        panels.setdefault(f"level {level} vs level {level - 1}", []).append(
            Curve(f"{h:g} nm", c["rate"], c["low"], c["high"], c["best"], c["stable"])
        )
    n = next(iter(history.values()))["n"] if history else 0
    return training_figure(panels, f"validation LoS rate per round ({n} encounters, 95% Wilson)")
