"""The step loop, run to the end: observe, decide, sense and avoid, integrate, measure.

One call simulates every world of a batched state at once; the loop itself (its five
phases per step, DESIGN 2-7) is :class:`hasim.sim.stepper.Stepper`, which the RL
environment (:mod:`hasim.env`) also drives one decision period at a time.

The run is a pure function of its inputs: all randomness comes from ``rng``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.pilots.base import PilotSet
from hasim.sim.params import SimParams
from hasim.sim.recorder import Recorder
from hasim.sim.result import SimResult
from hasim.sim.stepper import Stepper

__all__ = ["RandomDrawError", "SimResult", "fly_worlds", "simulate", "simulate_worlds"]


class RandomDrawError(RuntimeError):
    """A policy drew from the generator in a batch of worlds with their own durations.

    One generator shared by several worlds cannot give each world the draws a run of
    its own would: :func:`simulate_worlds` refuses rather than return other results.
    """


def simulate(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    recorder: Recorder | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Simulate every world for ``params.duration_s`` seconds.

    Args:
        state: initial state (W worlds of N slots).
        plan: flight plans.
        params: simulation parameters.
        pilots: the policy of every manned aircraft.
        rng: the only source of randomness (pilot exploration, if any).
        recorder: optional trajectory recorder (snapshots every ``recorder.every_s``).
        progress: optional callback ``(steps_done, n_steps)``.

    Returns:
        The final state, the metrics and the phase timings.
    """
    result, _ = _simulate(state, plan, params, pilots, rng, recorder, progress, None)
    return result


def simulate_worlds(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    durations_s: Sequence[float],
    recorder: Recorder | None = None,
) -> list[SimResult]:
    """Simulate W independent worlds, each for its own duration; one result per world.

    A batch of runs in one call (issue 13, "world-batched studies"): world ``w`` is
    stepped ``round(durations_s[w] / dt)`` times, then its state and metrics are kept
    and its aircraft are made inactive, so it costs little while the longer worlds go
    on. Each returned :class:`SimResult` (W = 1) is what :func:`simulate` returns for
    that world alone with ``duration_s = durations_s[w]``: the same bits (the pilots'
    network is evaluated world by world, :class:`hasim.pilots.levelk.LevelKPolicy`,
    and every other phase is element-wise or per pair; ``tests/test_batch.py``).

    Args:
        state, plan, params, pilots: as for :func:`simulate` (``params.duration_s``
            is not used).
        rng: must not be drawn from (greedy pilots); see :class:`RandomDrawError`.
        durations_s: (W,) simulated time of each world, s.
        recorder: as for :func:`simulate`, for every world (a world that has ended
            is recorded on with its aircraft inactive).

    Raises:
        ValueError: ``durations_s`` does not have one positive duration per world.
        RandomDrawError: a policy drew random numbers (with more than one world).
    """
    steps = _world_steps("simulate_worlds", state, params, durations_s)
    before = rng.bit_generator.state
    result, ended = _simulate(state, plan, params, pilots, rng, recorder, None, steps)
    _check_no_draws(state, rng, before)
    return [ended[w] if w in ended else result.world(w) for w in range(state.n_worlds)]


def fly_worlds(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    durations_s: Sequence[float],
    recorder: Recorder,
) -> None:
    """Fly W worlds, each for its own duration, only for what ``recorder`` records.

    The motion of :func:`simulate_worlds` (the same states at every step, each world
    made inactive after its duration), without the metrics: no result, and the
    recorder sees no aircraft in LoS. For runs whose recorder is their only output
    (the reference runs of :mod:`hasim.studies.airspace.reference`).

    Raises:
        ValueError: ``durations_s`` does not have one positive duration per world.
        RandomDrawError: a policy drew random numbers (with more than one world).
    """
    steps = _world_steps("fly_worlds", state, params, durations_s)
    before = rng.bit_generator.state
    run = Stepper(state, plan, params, pilots, rng, recorder, steps, metrics=False)
    for _ in range(run.n_steps):
        run.step()
    _check_no_draws(state, rng, before)


def _world_steps(
    caller: str, state: AircraftState, params: SimParams, durations_s: Sequence[float]
) -> list[int]:
    """Each world's number of steps, ``round(duration / dt)``; ValueError if not W positive."""
    if len(durations_s) != state.n_worlds or not all(d > 0 for d in durations_s):
        raise ValueError(f"{caller}: need {state.n_worlds} positive durations")
    return [round(d / params.dt_s) for d in durations_s]


def _check_no_draws(state: AircraftState, rng: np.random.Generator, before: Any) -> None:
    """RandomDrawError if ``rng`` moved from ``before`` in a batch of several worlds."""
    if state.n_worlds > 1 and rng.bit_generator.state != before:
        raise RandomDrawError(
            "a pilot policy drew random numbers: worlds batched in one call cannot each "
            "get their own draws; simulate them one by one"
        )


def _simulate(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    pilots: PilotSet,
    rng: np.random.Generator,
    recorder: Recorder | None,
    progress: Callable[[int, int], None] | None,
    world_steps: Sequence[int] | None,
) -> tuple[SimResult, dict[int, SimResult]]:
    """The step loop; worlds of ``world_steps`` that end early are kept in the dict."""
    run = Stepper(state, plan, params, pilots, rng, recorder, world_steps)
    n_steps = run.n_steps
    tick = max(1, n_steps // 100)
    for k in range(n_steps):
        run.step()
        if progress is not None and ((k + 1) % tick == 0 or k + 1 == n_steps):
            progress(k + 1, n_steps)
    return run.result(), run.ended
