"""The outcome of a simulation: final state, metrics, steps (:mod:`hasim.sim.engine`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from hasim.dynamics.state import AircraftState
from hasim.sim.metrics import MetricsSummary
from hasim.sim.summary import summarize

if TYPE_CHECKING:
    from hasim.saa.daa import DaaMonitor

__all__ = ["SimResult"]


@dataclass(frozen=True)
class SimResult:
    """Outcome of :func:`simulate`.

    Attributes:
        final_state: the state after the last step.
        metrics: accumulated metrics (arrays over worlds).
        n_steps: steps simulated.
        timings_s: wall time spent per phase (for benchmarks; not part of the result).
        daa: the DO-365 alerting outcome (:class:`hasim.saa.daa.DaaMonitor`), or None.
        daa_world: the world of ``daa`` this result is (:meth:`world`).
    """

    final_state: AircraftState
    metrics: MetricsSummary
    n_steps: int
    timings_s: dict[str, float] = field(default_factory=dict, compare=False)
    daa: DaaMonitor | None = field(default=None, compare=False)
    daa_world: int = field(default=0, compare=False)

    def summary(self, ids: Sequence[str], world: int = 0) -> dict[str, Any]:
        """JSON-ready summary of one world (see :func:`hasim.sim.summary.summarize`)."""
        return summarize(self, ids, world)

    def world(self, w: int) -> SimResult:
        """World ``w`` alone (W = 1), as a run of that world by itself would return it."""
        return SimResult(
            self.final_state.world(w), self.metrics.world(w), self.n_steps, self.timings_s,
            self.daa, w,
        )  # fmt: skip
