"""The pilot reward (paper eq 11, DESIGN section 6).

``reward = -(w1 C + w2 S + w3 A + w4 P)`` with, for each pilot at the decision
instant that ends a transition (s, a, s'):

* C: number of other active aircraft (manned or UAS) inside its collision region,
  the NMAC cylinder: horizontal distance < 500 ft and vertical < 100 ft;
* S: number inside its separation region, the LoS cylinder 5 nm / 1000 ft (an
  aircraft inside the collision region is inside the separation region too, so it
  counts in both C and S);
* A: 1 when closing on the attended intruder of s' (status 1 and range rate < 0);
* P: 1 when the 3D angle between the velocity and the ideal vector towards the
  destination (``Observation.dev_angle``) grew by more than ``progress_tol_rad``
  since the previous decision s.

Components are returned separately (:func:`reward_components`) and stored with the
transitions, so the weights (:class:`RewardWeights`, our default 1000/100/10/1: the
paper gives none) can change without new data (DESIGN 6, NFQ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.dynamics.state import AircraftState
from hasim.geometry.cylinder import LOS_H_M, LOS_V_M, NMAC_H_M, NMAC_V_M
from hasim.geometry.pruning import pairs_within
from hasim.pilots.observation import Observation
from hasim.types import BoolArray, FloatArray

__all__ = [
    "COMPONENT_NAMES",
    "N_COMPONENTS",
    "RewardParams",
    "RewardWeights",
    "reward",
    "reward_components",
]

COMPONENT_NAMES: tuple[str, ...] = ("collision", "separation", "closing", "progress")
"""Order of the components along the last axis: C, S, A, P."""
N_COMPONENTS: int = 4


@dataclass(frozen=True, slots=True)
class RewardWeights:
    """Weights w1..w4 of paper eq 11 (our choice; DESIGN 6)."""

    collision: float = 1000.0
    separation: float = 100.0
    closing: float = 10.0
    progress: float = 1.0

    def as_array(self) -> FloatArray:
        """(4,) weights in :data:`COMPONENT_NAMES` order."""
        return np.array([self.collision, self.separation, self.closing, self.progress])


@dataclass(frozen=True, slots=True)
class RewardParams:
    """Regions and tolerance of the reward terms (SI units).

    Attributes:
        nmac_h_m: collision-region radius, m (500 ft).
        nmac_v_m: collision-region half-height, m (100 ft).
        sep_h_m: separation-region radius, m (5 nm).
        sep_v_m: separation-region half-height, m (1000 ft).
        progress_tol_rad: growth of the angle to the ideal trajectory that counts for P,
            rad. Only absorbs rounding (the angle of an aircraft flying exactly at its
            destination is ~1e-16 rad); 1e-6 rad is 0.2 m of drift per 200 km.
    """

    nmac_h_m: float = NMAC_H_M
    nmac_v_m: float = NMAC_V_M
    sep_h_m: float = LOS_H_M
    sep_v_m: float = LOS_V_M
    progress_tol_rad: float = 1e-6


def _count_within(pos: FloatArray, active: BoolArray, d: float, h: float) -> FloatArray:
    """(W, N) number of other active aircraft inside the cylinder (d, h) of each one."""
    w_n, n = active.shape
    w, i, j = pairs_within(pos, active, d, h)
    cnt = np.bincount(w * n + i, minlength=w_n * n) + np.bincount(w * n + j, minlength=w_n * n)
    return cnt.reshape(w_n, n).astype(np.float64)


def reward_components(
    prev_obs: Observation,
    obs: Observation,
    state: AircraftState,
    params: RewardParams | None = None,
) -> FloatArray:
    """Components (C, S, A, P) of paper eq 11 for every pilot: shape (W, N, 4).

    Args:
        prev_obs: observation at the previous decision (state s).
        obs: observation at this decision (state s'), from ``state``.
        state: the state at this decision (s'); C and S count its aircraft.
        params: regions and tolerance; defaults NMAC 500/100 ft, LoS 5 nm/1000 ft.

    Returns:
        float64 array; rows of inactive aircraft are 0.
    """
    p = RewardParams() if params is None else params
    act = state.active
    c = _count_within(state.pos, act, p.nmac_h_m, p.nmac_v_m)
    s = _count_within(state.pos, act, p.sep_h_m, p.sep_v_m)
    a = ((obs.status == 1) & (obs.range_rate < 0.0)).astype(np.float64)
    grew = obs.dev_angle > prev_obs.dev_angle + p.progress_tol_rad
    pr = (grew & prev_obs.observer).astype(np.float64)
    out = np.stack([c, s, a, pr], axis=-1)
    return np.where(act[..., None], out, 0.0)


def reward(components: FloatArray, weights: RewardWeights | None = None) -> FloatArray:
    """Reward ``-(w1 C + w2 S + w3 A + w4 P)`` of components (..., 4): shape (...)."""
    w = (RewardWeights() if weights is None else weights).as_array()
    comp = np.asarray(components, dtype=np.float64)
    if comp.shape[-1:] != (N_COMPONENTS,):
        raise ValueError(f"components must end with axis 4, got shape {comp.shape}")
    out: FloatArray = -(comp @ w)
    return out
