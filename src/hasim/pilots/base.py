"""The pilot-policy Protocol, the context a policy decides from, and the engine's hook that
records the level each pilot played (DESIGN 6)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

import numpy as np

from hasim.dynamics.state import MANNED, AircraftState, FlightPlan
from hasim.types import BoolArray, Int8Array, IntArray

if TYPE_CHECKING:
    from hasim.pilots.observation import Observation, ObservationParams

__all__ = ["DecisionContext", "PilotPolicy", "PilotSet", "with_current_levels"]


@dataclass(frozen=True, slots=True)
class DecisionContext:
    """What a policy sees at a decision instant.

    Attributes:
        state: the world-batched state.
        plan: flight plans (the destination defines the ideal trajectory).
        controlled: (W, N) mask of the aircraft this policy decides for.
        prev_action: (W, N) each pilot's previous action code.
        rng: the run's random generator (the only source of randomness).
        cache: shared by every policy at one decision instant, so that policies with
            the same observation parameters observe once (see :meth:`observation`).
        per_world: the worlds are independent runs batched in one call
            (:func:`hasim.sim.engine.simulate_worlds`): a policy must give each world
            the bits it would give that world alone (e.g. evaluate its network world
            by world). False: the worlds are one study (Monte Carlo encounters).
        kernels: the run's kernel path, for the observation's candidate pairs
            (:func:`hasim.pilots.observation.observe`; both give the same bits).
    """

    state: AircraftState
    plan: FlightPlan
    controlled: BoolArray
    prev_action: Int8Array
    rng: np.random.Generator
    cache: dict[Any, Any] = field(default_factory=dict)
    per_world: bool = False
    kernels: Literal["numpy", "compiled"] = "numpy"

    def observation(self, params: ObservationParams) -> Observation:
        """The observation of every aircraft with ``params`` (computed once per instant)."""
        from hasim.pilots.observation import observe

        key = ("obs", params)
        if key not in self.cache:
            self.cache[key] = observe(
                self.state, self.plan, params, self.prev_action, kernels=self.kernels
            )
        obs: Observation = self.cache[key]
        return obs


@runtime_checkable
class PilotPolicy(Protocol):
    """A pilot model: maps a decision context to one action per aircraft."""

    name: str

    def reset(self, state: AircraftState) -> None:
        """Start a new run (clear any per-run memory, e.g. a dynamic pilot's beliefs)."""
        ...

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """Return (W, N) action codes; entries outside ``ctx.controlled`` are ignored."""
        ...


@dataclass(frozen=True, slots=True)
class PilotSet:
    """Which policy flies which aircraft.

    Attributes:
        policies: the policies in use.
        assignment: (W, N) index into ``policies``; -1 for no pilot (UAS, padding).
    """

    policies: tuple[PilotPolicy, ...]
    assignment: IntArray


def with_current_levels(state: AircraftState, pilots: PilotSet) -> AircraftState:
    """``state`` with ``level`` set to each dynamic policy's level on its aircraft.

    For every policy of ``pilots`` that exposes a (W, N) ``current_level`` array
    (e.g. :class:`hasim.pilots.dynamic.DynamicLevelK`), the active manned aircraft it controls
    (``pilots.assignment == k``) get that level; every other entry keeps
    ``state.level``. The engine calls this right after the pilots decide, so the
    recorder and the metrics see the level each pilot actually played.
    """
    level = state.level
    changed = False
    manned = state.active & (state.kind == MANNED)
    for k, policy in enumerate(pilots.policies):
        cur = _current_level(policy)
        if cur is None or cur.shape != level.shape:
            continue
        level = np.where(manned & (pilots.assignment == k), cur, level)
        changed = True
    if not changed:
        return state
    return state.replace(level=level.astype(np.int8))


def _current_level(policy: PilotPolicy) -> Int8Array | None:
    cur = getattr(policy, "current_level", None)
    return cur if isinstance(cur, np.ndarray) else None
