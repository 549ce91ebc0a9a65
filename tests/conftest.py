"""Shared test helpers: building small world-batched states by hand.

Hypothesis runs derandomized by default (profile ``default``): the suite is a pure
function of the code, like every run of hasim, so CI cannot fail on a draw that a
previous run did not make. ``pytest --hypothesis-profile=explore`` draws fresh random
examples (and more of them) to look for new counterexamples; add any it finds as an
``@example``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from hasim.dynamics.state import (
    MANNED,
    UAS,
    AircraftState,
    FlightPlan,
    heading_pitch_to_velocity,
)

settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=500)
settings.load_profile("default")

SHARED = Path(__file__).resolve().parents[2] / "shared"
"""The read-only ``shared/`` folder beside the checkout (oracles, data, baselines)."""


def make_state(
    pos: list[list[float]] | np.ndarray,
    speed: list[float] | np.ndarray,
    psi: list[float] | np.ndarray,
    theta: list[float] | np.ndarray | None = None,
    kind: list[int] | np.ndarray | None = None,
    level: list[int] | np.ndarray | None = None,
) -> AircraftState:
    """A one-world state (W = 1) from per-aircraft lists, SI units and radians."""
    p = np.asarray(pos, dtype=float)[None]
    n = p.shape[1]
    s = np.asarray(speed, dtype=float)[None]
    h = np.asarray(psi, dtype=float)[None]
    th = np.zeros_like(h) if theta is None else np.asarray(theta, dtype=float)[None]
    k = np.full((1, n), MANNED, np.int8) if kind is None else np.asarray(kind, np.int8)[None]
    lv = (
        np.where(k == UAS, -1, 0).astype(np.int8)
        if level is None
        else np.asarray(level, np.int8)[None]
    )
    v = heading_pitch_to_velocity(s, h, th)
    return AircraftState(
        t=0.0,
        pos=p,
        vel=v,
        speed=s,
        psi=h,
        theta=th,
        psi_cmd=h.copy(),
        theta_cmd=th.copy(),
        vel_cmd=v.copy(),
        kind=k,
        active=np.ones((1, n), bool),
        wp_index=np.zeros((1, n), np.int64),
        level=lv,
    )


def make_plan(state: AircraftState, waypoints: list[list[list[float]]]) -> FlightPlan:
    """A plan for a one-world state: ``waypoints[n]`` is aircraft n's list of points (m)."""
    kmax = max(len(w) for w in waypoints)
    n = state.n_aircraft
    wp = np.zeros((1, n, kmax, 3))
    nw = np.zeros((1, n), np.int64)
    for a, pts in enumerate(waypoints):
        arr = np.asarray(pts, dtype=float)
        wp[0, a, : len(arr)] = arr
        wp[0, a, len(arr) :] = arr[-1]
        nw[0, a] = len(arr)
    return FlightPlan(start=state.pos.copy(), waypoints=wp, n_waypoints=nw)


@pytest.fixture
def shared_dir() -> Path:
    """Path of ``shared/``; skips when it is not beside the checkout."""
    if not SHARED.is_dir():
        pytest.skip("shared/ is not beside the checkout")
    return SHARED
