"""Pilot reward, paper eq 11 (DESIGN 6): components C, S, A, P and the weights."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import make_plan, make_state
from hasim.dynamics.state import AircraftState, heading_pitch_to_velocity
from hasim.pilots.observation import observe
from hasim.pilots.training.reward import (
    COMPONENT_NAMES,
    RewardParams,
    RewardWeights,
    reward,
    reward_components,
)
from hasim.units import FT, NM

D2R = math.pi / 180.0


def comps(st: AircraftState, plan_dest: list[list[float]]) -> np.ndarray:
    plan = make_plan(st, [[d] for d in plan_dest])
    o = observe(st, plan)
    return reward_components(o, o, st)


def test_collision_and_separation_counts_with_two_intruders() -> None:
    pos = [
        [0.0, 0.0, 0.0],
        [100.0, 0.0, 10.0],  # inside the NMAC cylinder (500 ft / 100 ft) of 0
        [5000.0, 0.0, 200.0],  # inside LoS of 0 (and of 1), not NMAC
        [5000.0, 0.0, 400.0],  # 400 m above: outside LoS of 0 (1312 ft), inside LoS of 2
        [0.0, 5 * NM, 0.0],  # exactly 5 nm: the region is open, not inside
    ]
    st = make_state(pos, [200.0] * 5, [0.0, 0.0, math.pi, math.pi, 0.0])
    c = comps(st, [[0.0, 1e6, 0.0]] * 5)
    assert c.shape == (1, 5, 4) and COMPONENT_NAMES[:2] == ("collision", "separation")
    np.testing.assert_array_equal(c[0, :, 0], [1, 1, 0, 0, 0])
    np.testing.assert_array_equal(c[0, :, 1], [2, 2, 3, 1, 0])
    # Inactive aircraft neither count nor are counted.
    off = st.replace(active=np.array([[True, False, True, True, True]]))
    c = comps(off, [[0.0, 1e6, 0.0]] * 5)
    np.testing.assert_array_equal(c[0, :, 0], [0, 0, 0, 0, 0])
    np.testing.assert_array_equal(c[0, :, 1], [1, 0, 2, 1, 0])
    assert np.all(c[0, 1] == 0)


def test_counts_large_n_match_brute_force() -> None:
    rng = np.random.default_rng(3)
    n = 150  # > 64: the KD-tree path of pairs_within
    pos = np.stack(
        [rng.uniform(-3e4, 3e4, n), rng.uniform(-3e4, 3e4, n), rng.uniform(0, 1500, n)], -1
    )
    st = make_state(pos, np.full(n, 200.0), rng.uniform(-3, 3, n))
    c = comps(st, [[0.0, 1e6, 0.0]] * n)
    r = pos[None, :, :] - pos[:, None, :]
    h = np.hypot(r[..., 0], r[..., 1])
    off = ~np.eye(n, dtype=bool)
    sep = ((h < 5 * NM) & (np.abs(r[..., 2]) < 1000 * FT) & off).sum(1)
    col = ((h < 500 * FT) & (np.abs(r[..., 2]) < 100 * FT) & off).sum(1)
    assert sep.sum() > 100
    np.testing.assert_array_equal(c[0, :, 1], sep)
    np.testing.assert_array_equal(c[0, :, 0], col)


def test_closing_term_on_attended_intruder() -> None:
    dest = [[0.0, 1e6, 0.0], [0.0, -1e6, 0.0]]
    # Head-on, 15 km: closing, LoS predicted -> A = 1 for both.
    st = make_state([[0, 0, 0], [0, 15000, 100]], [200.0, 200.0], [0.0, math.pi])
    np.testing.assert_array_equal(comps(st, dest)[0, :, 2], [1, 1])
    # Same pair after the pass, 8 km apart and opening: still in LoS (status 1), A = 0.
    st = make_state([[0, 0, 0], [0, -8000, 100]], [200.0, 200.0], [0.0, math.pi])
    plan = make_plan(st, [[d] for d in dest])
    o = observe(st, plan)
    assert o.status.tolist() == [[1, 1]] and bool(np.all(o.range_rate > 0))
    np.testing.assert_array_equal(reward_components(o, o, st)[0, :, 2], [0, 0])
    # Closing but no conflict predicted (6 nm abeam): not attended, A = 0.
    st = make_state([[0, 0, 0], [6 * NM, 12000, 0]], [200.0, 200.0], [0.0, math.pi])
    np.testing.assert_array_equal(comps(st, dest)[0, :, 2], [0, 0])


def step_straight(st: AircraftState, psi_deg: float, dt: float = 5.0) -> AircraftState:
    """The state ``dt`` s later, heading ``psi_deg`` (instant turn), straight line."""
    psi = np.array([[psi_deg * D2R]])
    vel = heading_pitch_to_velocity(st.speed, psi, st.theta)
    return st.replace(pos=st.pos + st.vel * dt, vel=vel, psi=psi)


@pytest.mark.parametrize(
    ("new_psi_deg", "expected"),
    [(20.0, 1.0), (10.0, 1.0), (5.0, 0.0), (-5.0, 0.0), (-30.0, 1.0)],
)
def test_progress_term_turning_away_or_towards(new_psi_deg: float, expected: float) -> None:
    # Destination due north; flying heading 10 deg (10 deg off the ideal line).
    st0 = make_state([[0.0, 0.0, 3000.0]], [200.0], [10 * D2R])
    plan = make_plan(st0, [[[0.0, 200e3, 3000.0]]])
    st1 = step_straight(st0, new_psi_deg)
    # Straight on at 10 deg: the angle grows slowly (the destination drifts left): P = 1.
    c = reward_components(observe(st0, plan), observe(st1, plan), st1)
    assert c[0, 0, 3] == expected


def test_progress_term_on_track_is_zero() -> None:
    # Flying exactly at the destination, 20 decisions: the angle stays at rounding level.
    st = make_state([[1234.5, -987.0, 3000.0]], [231.0], [math.atan2(-1234.5, 200e3 + 987.0)])
    plan = make_plan(st, [[[0.0, 200e3, 3000.0]]])
    prev = observe(st, plan)
    for _ in range(20):
        st = st.replace(pos=st.pos + st.vel * 5.0)
        o = observe(st, plan)
        assert reward_components(prev, o, st)[0, 0, 3] == 0.0
        assert o.dev_angle[0, 0] < 1e-9
        prev = o
    # A 0.1 deg heading error: the angle grows by ~1e-5 rad per decision, P = 1.
    st = st.replace(vel=heading_pitch_to_velocity(st.speed, st.psi + 0.1 * D2R, st.theta))
    nxt = st.replace(pos=st.pos + st.vel * 5.0)
    c = reward_components(observe(st, plan), observe(nxt, plan), nxt, RewardParams())
    assert c[0, 0, 3] == 1.0


def test_weights_applied() -> None:
    comp = np.array([[[1.0, 2.0, 1.0, 1.0], [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]])
    np.testing.assert_array_equal(reward(comp), [[-1211.0, -101.0, 0.0]])
    w = RewardWeights(collision=5.0, separation=3.0, closing=2.0, progress=0.5)
    np.testing.assert_array_equal(reward(comp, w), [[-13.5, -3.5, 0.0]])
    assert w.as_array().tolist() == [5.0, 3.0, 2.0, 0.5]
    with pytest.raises(ValueError, match="axis 4"):
        reward(np.zeros((2, 3)))
