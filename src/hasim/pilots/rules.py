"""Hand-written rule pilots: stand-ins where the trained policies are not wanted.

:class:`VerticalRule` pitches away from a detected intruder (down when the attended
intruder is above the flight path, up otherwise) and flies straight otherwise. It is
not a level-k pilot of the paper; it times the engine and tests the studies without
the NFQ policies (``benchmarks/encounters.py --stand-in``, the study tests).
"""

from __future__ import annotations

import numpy as np

from hasim.dynamics.state import AircraftState
from hasim.pilots.actions import DOWN, STRAIGHT, UP
from hasim.pilots.base import DecisionContext
from hasim.pilots.observation import ObservationParams
from hasim.types import Int8Array
from hasim.units import nm_to_m

__all__ = ["VerticalRule"]


class VerticalRule:
    """Stand-in pilot (a ``PilotPolicy``): on a detected conflict pitch away, else straight.

    Args:
        horizon_nm: distance horizon of its observation, nm (DESIGN 6).
    """

    name = "vertical-rule"

    def __init__(self, horizon_nm: float) -> None:
        self.obs = ObservationParams(horizon_m=nm_to_m(horizon_nm))

    def reset(self, state: AircraftState) -> None:
        """No memory."""

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """Down when the attended intruder is above the flight path, up otherwise."""
        o = ctx.observation(self.obs)
        return np.where(o.status == 1, np.where(o.phi_v > 0, DOWN, UP), STRAIGHT).astype(np.int8)
