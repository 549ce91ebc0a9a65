"""Altitude capture: manned aircraft that level off at a given altitude (docs/scenarios.md).

A manned aircraft with ``level_off_ft`` (a BlueSky ``ALT`` target, or a scenario's
field) climbs or descends at its initial vertical rate and levels off there, as
BlueSky's autopilot does; without it a level-0 pilot holds its initial pitch (paper
III-A). The step loop (:class:`hasim.sim.stepper.Stepper`) applies :class:`LevelOff`
after the pilots' decisions, every step.
"""

from __future__ import annotations

import numpy as np
from scipy.special import sici

from hasim.dynamics.state import MANNED, AircraftState, FlightPlan
from hasim.sim.params import SimParams
from hasim.types import BoolArray, FloatArray

__all__ = ["LevelOff"]


class LevelOff:
    """The altitude capture of manned aircraft with a level-off altitude (``FlightPlan.
    level_off_m``; BlueSky's ALT target, docs/scenarios.md).

    With the pitch command 0, the first-order pitch lag ``theta(t) = theta e^(-t/tau)``
    still climbs ``V tau Si(theta)`` (``Si`` the sine integral: substitute
    ``u = theta e^(-t/tau)`` in the integral of ``V sin theta(t)``; ``vz tau`` for small
    angles). The commanded pitch is set to 0 at the first step (after the pilots'
    decision) where the height left is at most that plus ``|vz| dt / 2`` (the step
    nearest to the exact instant: the aircraft levels within ``|vz| dt / 2`` of the
    target, 12.5 ft at 1500 ft/min and dt = 1 s), or where it has passed the target.
    Each aircraft is captured once; its pilot commands the pitch freely afterwards (a
    level-0 pilot keeps it at 0).
    """

    def __init__(
        self, target: FloatArray, pending: BoolArray, side: FloatArray, tau_s: float, dt_s: float
    ) -> None:
        self.target, self.pending, self.side = target, pending, side
        self.tau_s, self.dt_s = tau_s, dt_s

    @classmethod
    def of(cls, state: AircraftState, plan: FlightPlan, params: SimParams) -> LevelOff | None:
        """The capture of the run, or None when no aircraft levels off."""
        lo = plan.level_off_m
        if lo is None:
            return None
        side = np.sign(np.nan_to_num(lo - state.pos[..., 2]))
        pending = np.isfinite(lo) & (state.kind == MANNED) & (side != 0)
        if not pending.any():
            return None
        return cls(
            np.where(pending, lo, 0.0), pending, side, params.dynamics.manned_tau_s, params.dt_s
        )

    def capture(self, state: AircraftState) -> AircraftState:
        """``state`` with the commanded pitch 0 for the aircraft captured now."""
        if not self.pending.any():
            return state
        h = self.target - state.pos[..., 2]
        vz = state.vel[..., 2]
        lag = state.speed * self.tau_s * np.abs(sici(state.theta)[0])
        near = (h * vz > 0.0) & (np.abs(h) <= lag + 0.5 * self.dt_s * np.abs(vz))
        cap = self.pending & state.active & (near | (h * self.side <= 0.0))
        if not cap.any():
            return state
        self.pending = self.pending & ~cap
        return state.replace(theta_cmd=np.where(cap, 0.0, state.theta_cmd))
