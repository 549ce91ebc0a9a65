"""UAS waypoint guidance: speed kept, climb limits, waypoint sequencing (paper II-A, DESIGN 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hasim.saa import (
    UAS_CRUISE_SPEED_MPS,
    UAS_MAX_CLIMB_MPS,
    UAS_MAX_DESCENT_MPS,
    advance_waypoints,
    waypoint_velocity,
)
from hasim.units import fpm_to_mps, kt_to_mps

coord = st.floats(-1e5, 1e5, allow_nan=False, allow_infinity=False)


def test_rq4_numbers() -> None:
    assert kt_to_mps(340.0) == UAS_CRUISE_SPEED_MPS
    assert fpm_to_mps(3000.0) == UAS_MAX_CLIMB_MPS == UAS_MAX_DESCENT_MPS
    # 3000 ft/min at 340 kt is a 5.0 deg flight-path angle.
    assert math.degrees(math.asin(UAS_MAX_CLIMB_MPS / UAS_CRUISE_SPEED_MPS)) == pytest.approx(
        5.0, abs=0.01
    )


def test_climb_limited_and_speed_kept() -> None:
    pos = np.zeros((1, 3, 3))
    target = np.array([[[1000.0, 0, 1000.0], [0.0, 5000.0, -5000.0], [30000.0, 0, 100.0]]])
    speed = np.full((1, 3), 175.0)
    v = waypoint_velocity(pos, target, speed, 15.0, 10.0)
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), 175.0, rtol=1e-14)
    assert v[0, 0, 2] == pytest.approx(15.0)  # steep climb: at the climb limit
    assert v[0, 1, 2] == pytest.approx(-10.0)  # steep descent: at the descent limit
    np.testing.assert_allclose(v[0, 0, :2], [math.sqrt(175.0**2 - 15.0**2), 0.0], rtol=1e-14)
    # Shallow: straight at the target, unlimited.
    d = target[0, 2] / np.linalg.norm(target[0, 2])
    np.testing.assert_allclose(v[0, 2], 175.0 * d, rtol=1e-14)


def test_target_straight_above_or_here_is_finite() -> None:
    pos = np.zeros((1, 2, 3))
    target = np.array([[[0.0, 0.0, 3000.0], [0.0, 0.0, 0.0]]])
    v = waypoint_velocity(pos, target, np.full((1, 2), 100.0), 10.0, 10.0)
    assert np.all(np.isfinite(v))
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), 100.0, rtol=1e-14)
    assert v[0, 0, 2] == pytest.approx(10.0) and v[0, 1, 2] == 0.0


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(coord, coord, coord),
    st.tuples(coord, coord, coord),
    st.floats(1.0, 600.0),
    st.floats(0.0, 50.0),
    st.floats(0.0, 50.0),
)
@example((0.0, 6.103515625e-05, 499.0), (0.0, 0.0, 0.0), 2.0, 0.0, 2.0)  # nearly vertical
def test_guidance_properties(
    p: tuple[float, float, float],
    t: tuple[float, float, float],
    speed: float,
    climb: float,
    descent: float,
) -> None:
    pos = np.array(p, float).reshape(1, 1, 3)
    target = np.array(t, float).reshape(1, 1, 3)
    v = waypoint_velocity(pos, target, np.array([[speed]]), climb, descent)[0, 0]
    assert np.all(np.isfinite(v))
    assert float(np.linalg.norm(v)) == pytest.approx(speed, rel=1e-12)
    assert -descent - 1e-12 <= v[2] <= climb + 1e-12
    d = (target - pos)[0, 0]
    if math.hypot(d[0], d[1]) > 1e-6:  # horizontal direction towards the target
        cross = v[0] * d[1] - v[1] * d[0]
        assert abs(cross) <= 1e-9 * speed * math.hypot(d[0], d[1])
        assert v[0] * d[0] + v[1] * d[1] >= 0.0
        free = speed * d[2] / np.linalg.norm(d)
        if -descent < free < climb:
            # the horizontal speed is sqrt(s^2 - v_z^2): nearly vertical, it keeps only
            # half the digits (absolute error up to s * sqrt(2 eps), about 2e-8 s)
            np.testing.assert_allclose(
                v, speed * d / np.linalg.norm(d), rtol=1e-9, atol=1e-7 * speed
            )


def _plan(points: list[list[float]], kmax: int = 3) -> tuple[np.ndarray, np.ndarray]:
    wp = np.zeros((1, 1, kmax, 3))
    wp[0, 0, : len(points)] = points
    wp[0, 0, len(points) :] = points[-1]
    return wp, np.array([[len(points)]])


def test_advance_on_capture() -> None:
    wp, n = _plan([[1000.0, 0, 0], [5000.0, 0, 0]])
    prev = np.array([[[800.0, 300.0, 0]]])
    new, fin = advance_waypoints(
        np.array([[[990.0, 90.0, 0]]]), prev, np.array([[0]]), wp, n, 100.0
    )
    assert new.tolist() == [[1]] and fin.tolist() == [[False]]
    # Not yet within the capture radius and before the plane: stay.
    new, _ = advance_waypoints(np.array([[[850.0, 250.0, 0]]]), prev, np.array([[0]]), wp, n, 100.0)
    assert new.tolist() == [[0]]


def test_advance_on_passing_the_plane() -> None:
    # A fast UAS jumps 300 m per step past the first waypoint, 30 m to the side,
    # with a 10 m capture radius: never captured, but the step crosses the plane.
    wp, n = _plan([[0.0, 0, 0], [5000.0, 0, 0], [5000.0, 5000.0, 0]])
    prev = np.array([[[-150.0, 30.0, 0]]])
    new, fin = advance_waypoints(np.array([[[150.0, 30.0, 0]]]), prev, np.array([[0]]), wp, n, 10.0)
    assert new.tolist() == [[1]] and not fin[0, 0]
    new, _ = advance_waypoints(np.array([[[-100.0, 30.0, 0]]]), prev, np.array([[0]]), wp, n, 10.0)
    assert new.tolist() == [[0]]
    # Waypoint 1 (leg from wp0 east): passing x = 5000 far to the side sequences it.
    new, _ = advance_waypoints(
        np.array([[[5001.0, -2000.0, 0]]]),
        np.array([[[4900.0, -2000.0, 0]]]),
        np.array([[1]]),
        wp,
        n,
        10.0,
    )
    assert new.tolist() == [[2]]
    # Flying away from a waypoint never counts as passing it.
    new, _ = advance_waypoints(
        np.array([[[4000.0, 0, 0]]]), np.array([[[4100.0, 0, 0]]]), np.array([[1]]), wp, n, 10.0
    )
    assert new.tolist() == [[1]]


def test_final_waypoint_flag_and_batched_worlds() -> None:
    wp = np.zeros((2, 2, 2, 3))
    wp[:, :, 0] = [1000.0, 0, 0]
    wp[:, :, 1] = [2000.0, 0, 0]
    n = np.array([[1, 2], [2, 2]])
    wp[0, 0, 1] = wp[0, 0, 0]  # padded slot repeats the last valid waypoint
    idx = np.array([[0, 1], [1, 2]])
    pos = np.array([[[1000.0, 5, 0], [1990.0, 0, 0]], [[1500.0, 0, 0], [3000.0, 0, 0]]])
    prev = pos - np.array([100.0, 0, 0])
    new, fin = advance_waypoints(pos, prev, idx, wp, n, 20.0)
    # [0,0] reaches its only waypoint; [0,1] its last; [1,0] is between; [1,1] was done.
    assert new.tolist() == [[1, 2], [1, 2]]
    assert fin.tolist() == [[True, True], [False, True]]
