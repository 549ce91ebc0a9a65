"""Back to the clearance: a pilot returns to its planned track and level (DESIGN 6).

Real pilots, once clear of conflict, return to the route and flight level their
clearance assigns. :func:`clearance_actions` picks, for every pilot at once, which of
the five actions (paper III-B: heading command +-45 deg, pitch command +-10 deg,
straight) flies the aircraft back to its planned track (the start -> waypoints
polyline, :mod:`hasim.geometry.track`) and its height along it. It is an intercept
and capture law that knows the aircraft's lags (first order, tau = 10 s, paper eqs
3-4):

* **Settled errors** (:func:`settled_errors`): if the pilot commanded the track's
  course and slope now, the heading and flight-path angle would decay exponentially
  to them, adding ``V tau sin(angle error)`` to the cross-track error and to the
  height error (the linearised tail of the lag). These are the errors the pilot has
  to remove; they already count the overshoot a late command change costs.
* **Vertical**: with a settled height error beyond ``capture_height_m`` (300 ft) the
  pilot climbs or descends at the full 10 deg command; it levels off (back to the
  track's slope) as soon as levelling now would settle at or past the track. Bang-bang
  with a lag-aware switch, so it captures the level without oscillating.
* **Lateral**: with a settled cross-track error beyond ``capture_cross_m`` (0.25 nm)
  the pilot intercepts at 45 deg; it turns back to the track's course as soon as
  turning now would settle at or past the track (a lead turn).
* One action per decision: the plane with the larger error (in units of the
  separation minima, 1000 ft and 5 nm) acts first.

When :func:`clearance_mask` is true (active, no intruder detected, and the return
probe of :func:`~hasim.pilots.observation.observe` clear: the conflict has passed),
:class:`~hasim.pilots.levelk.LevelKPolicy` with ``nav_rule="clearance"`` flies these
actions instead of its network. Every step is element-wise over (W, N) arrays; tests
fly it closed loop from offsets of up to 10 nm and 6000 ft (``tests/test_clearance.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.dynamics.params import DynamicsParams
from hasim.geometry.cylinder import LOS_H_M, LOS_V_M
from hasim.pilots.actions import DOWN, LEFT, PITCH_STEP_RAD, RIGHT, STRAIGHT, TURN_RAD, UP
from hasim.pilots.observation import Observation
from hasim.types import BoolArray, FloatArray, Int8Array
from hasim.units import FT, NM

__all__ = ["ClearanceParams", "clearance_actions", "clearance_mask", "settled_errors"]


@dataclass(frozen=True, slots=True)
class ClearanceParams:
    """Parameters of the return to the clearance (SI units).

    Attributes:
        tau_s: time constant of the heading and pitch lags, s (the manned dynamics').
        capture_cross_m: settled cross-track error below which the pilot flies the
            track's course, m (0.25 nm).
        capture_height_m: settled height error below which the pilot holds the
            track's slope, m (300 ft: half the height one pitch pulse changes).
        lateral_scale_m: cross-track error worth one unit when the planes compete, m
            (the horizontal separation, 5 nm).
        vertical_scale_m: height error worth one unit, m (the vertical one, 1000 ft).
    """

    tau_s: float = DynamicsParams().manned_tau_s
    capture_cross_m: float = 0.25 * NM
    capture_height_m: float = 300.0 * FT
    lateral_scale_m: float = LOS_H_M
    vertical_scale_m: float = LOS_V_M

    def __post_init__(self) -> None:
        ok = (
            self.tau_s > 0
            and self.capture_cross_m > 0
            and self.capture_height_m > 0
            and self.lateral_scale_m > 0
            and self.vertical_scale_m > 0
        )
        if not ok:
            raise ValueError(f"invalid clearance parameters: {self}")


def clearance_mask(obs: Observation) -> BoolArray:
    """Pilots who fly back to their clearance: active, nothing detected, and the return
    probe clear (``Observation.return_conflict`` 0: the conflict has passed). (...)."""
    out: BoolArray = obs.observer & (obs.status == 0) & (obs.return_conflict == 0)
    return out


def settled_errors(obs: Observation, tau_s: float) -> tuple[FloatArray, FloatArray]:
    """(cross-track, height) errors, m, once the lags settle on the track's course and
    slope commanded now: ``e + V tau sin(course error)``, ``h + V tau sin(pitch - slope)``.
    """
    v = obs.speed
    cross = obs.cross_track_m + v * tau_s * np.sin(obs.course_err)
    height = obs.alt_offset_m + v * tau_s * np.sin(obs.pitch - obs.plan_slope)
    return cross, height


def _toward(cmd: FloatArray, want: FloatArray, step: float, up: int, down: int) -> Int8Array:
    """The action moving a lattice command ``cmd`` towards ``want`` (straight at it)."""
    out: Int8Array = np.where(
        cmd < want - 0.5 * step, up, np.where(cmd > want + 0.5 * step, down, STRAIGHT)
    ).astype(np.int8)
    return out


def clearance_actions(obs: Observation, params: ClearanceParams | None = None) -> Int8Array:
    """The action that flies each pilot back to its track and level (module docstring).

    Fields (...) -> (...) int8; rows outside :func:`clearance_mask` get an action too
    (the caller applies the mask).
    """
    p = ClearanceParams() if params is None else params
    cross, height = settled_errors(obs, p.tau_s)
    # vertical: full pitch towards the track until levelling now would reach it
    th_rel = obs.pitch_cmd - obs.plan_slope  # commanded pitch relative to the track's
    far_v = np.abs(height) > p.capture_height_m
    climbing, descending = th_rel > 0.5 * PITCH_STEP_RAD, th_rel < -0.5 * PITCH_STEP_RAD
    want_th = np.where(far_v, -np.sign(height) * PITCH_STEP_RAD, 0.0)
    want_th = np.where(climbing & (height < 0), PITCH_STEP_RAD, want_th)  # not there yet
    want_th = np.where(descending & (height > 0), -PITCH_STEP_RAD, want_th)
    a_v = _toward(th_rel, want_th, PITCH_STEP_RAD, UP, DOWN)
    # lateral: a 45 deg intercept until turning back now would reach the track
    psi_rel = obs.course_err_cmd  # commanded heading relative to the track's course
    far_h = np.abs(cross) > p.capture_cross_m
    right, left = psi_rel > 0.5 * TURN_RAD, psi_rel < -0.5 * TURN_RAD
    want_psi = np.where(far_h, -np.sign(cross) * TURN_RAD, 0.0)
    want_psi = np.where(left & (cross > 0), -TURN_RAD, want_psi)  # still converging
    want_psi = np.where(right & (cross < 0), TURN_RAD, want_psi)
    a_h = _toward(psi_rel, want_psi, TURN_RAD, RIGHT, LEFT)
    vertical_first = np.abs(height) / p.vertical_scale_m >= np.abs(cross) / p.lateral_scale_m
    out: Int8Array = np.where(
        a_h == STRAIGHT, a_v, np.where((a_v == STRAIGHT) | ~vertical_first, a_h, a_v)
    ).astype(np.int8)
    return out
