"""The rules a level-k pilot flies where its network does not decide (docs/pilots.md).

The goal region (:func:`in_goal_region`: flown straight; the hint-to-goal region of
DESIGN 6) and hasim 0.1's destination rule (:func:`navigation_mask`,
:func:`navigation_actions`); the clearance rule of the shipped policies is
:mod:`hasim.pilots.clearance`. Used by :class:`hasim.pilots.levelk.LevelKPolicy` and the
training (:mod:`hasim.pilots.training`). Fields (...) -> (...), angles in rad.
"""

from __future__ import annotations

import numpy as np

from hasim.geometry.angles import wrap_pi
from hasim.pilots.actions import (
    DOWN,
    LEFT,
    N_ACTIONS,
    PITCH_STEP_RAD,
    RIGHT,
    STRAIGHT,
    TURN_RAD,
    UP,
)
from hasim.pilots.observation import Observation
from hasim.types import BoolArray, Int8Array
from hasim.units import deg_to_rad

__all__ = ["DEFAULT_GOAL_ANGLE_RAD", "in_goal_region", "navigation_actions", "navigation_mask"]

DEFAULT_GOAL_ANGLE_RAD: float = deg_to_rad(3.0)
"""Largest angle to the ideal trajectory, in each plane, inside the goal region, rad."""


def in_goal_region(obs: Observation, goal_angle_rad: float = DEFAULT_GOAL_ANGLE_RAD) -> BoolArray:
    """Pilots in the goal region: nothing detected, heading for the destination, straight.

    No intruder detected (status 0), both angles to the ideal trajectory within
    ``goal_angle_rad`` (``abs(beta_H)``, ``abs(beta_V)``; default 3 deg) and previous
    action straight. This is the hint-to-goal region of DESIGN 6, made absorbing in
    training (Riedmiller's S+, value 0) and flown straight at run time
    (docs/pilots.md, "Training"). 3 deg, not the 1 deg sign deadband: it tells level
    flight after an avoidance (a few thousand feet off the line, beta_V of 1-2 deg
    tens of miles out) from a held 10 deg climb, and it is reachable with 45 deg turns
    after a sideways avoidance. Fields (...) -> (...).
    """
    out: BoolArray = (
        obs.observer
        & (obs.status == 0)
        & (np.abs(obs.beta_h) <= goal_angle_rad)
        & (np.abs(obs.beta_v) <= goal_angle_rad)
        & (obs.prev_action == STRAIGHT)
    )
    return out


_NAV_DPSI = np.zeros(N_ACTIONS)
_NAV_DPSI[LEFT], _NAV_DPSI[RIGHT] = -TURN_RAD, TURN_RAD
_NAV_DTH = np.zeros(N_ACTIONS)
_NAV_DTH[UP], _NAV_DTH[DOWN] = PITCH_STEP_RAD, -PITCH_STEP_RAD
"""Heading and pitch command change of each action, rad (index = action)."""


def navigation_mask(obs: Observation) -> BoolArray:
    """Pilots the navigation rule flies: active, nothing detected, nobody within the
    horizon. (...)."""
    out: BoolArray = obs.observer & (obs.status == 0) & (obs.traffic == 0)
    return out


def navigation_actions(obs: Observation) -> Int8Array:
    """The action bringing the commands closest to the ideal line (module docstring).

    For each of the five actions the commands it would give (heading +-45 deg, pitch
    +-10 deg clipped to +-10 deg, :func:`hasim.pilots.actions.apply_actions`) are
    compared with the ideal heading and flight-path angle towards the destination;
    the action with the smallest ``|heading error| + |pitch error|`` (rad) wins,
    straight on ties (so a pilot on its line keeps flying it, and a residual smaller
    than half a step is not chased). Evaluated on the commands, not on the lagging
    velocity, so it settles without oscillating. Fields (...) -> (...) int8.
    """
    psi_err = np.abs(wrap_pi(obs.beta_h_cmd[..., None] + _NAV_DPSI))
    ideal_th = (obs.pitch_cmd - obs.beta_v_cmd)[..., None]
    th_new = np.clip(obs.pitch_cmd[..., None] + _NAV_DTH, -PITCH_STEP_RAD, PITCH_STEP_RAD)
    cost = psi_err + np.abs(th_new - ideal_th)
    best = np.argmin(cost, axis=-1)
    keep = cost[..., STRAIGHT] <= np.take_along_axis(cost, best[..., None], -1)[..., 0] + 1e-12
    out: Int8Array = np.where(keep, STRAIGHT, best).astype(np.int8)
    return out
