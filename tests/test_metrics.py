"""Trajectory-deviation metrics on worked values (DESIGN 7)."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_state
from hasim.dynamics.state import FlightPlan
from hasim.sim.metrics import MetricsAccumulator, polyline_distance, polyline_offsets
from hasim.sim.params import SimParams

# start, a climbing leg east, then a level leg north (m)
VERTS = np.array([[0.0, 0.0, 0.0], [10000.0, 0.0, 1000.0], [10000.0, 10000.0, 1000.0]])


def test_polyline_offsets_worked_values() -> None:
    pts = np.array(
        [
            [5000.0, 300.0, 800.0],  # mid first leg: 300 m aside, line at 500 m
            [10300.0, 5000.0, 1000.0],  # mid second leg, on its height
            [-100.0, 0.0, 50.0],  # before the start: foot clipped to the start
            [10000.0, 12000.0, 700.0],  # past the end: foot at the last vertex
        ]
    )
    dist, prog, dz = polyline_offsets(pts, np.broadcast_to(VERTS, (4, 3, 3)))
    np.testing.assert_allclose(dist, [300.0, 300.0, 100.0, 2000.0], atol=1e-9)
    np.testing.assert_allclose(prog, [5000.0, 15000.0, 0.0, 20000.0], atol=1e-9)
    np.testing.assert_allclose(dz, [300.0, 0.0, 50.0, -300.0], atol=1e-9)
    d2, p2 = polyline_distance(pts, np.broadcast_to(VERTS, (4, 3, 3)))
    np.testing.assert_array_equal(d2, dist)
    np.testing.assert_array_equal(p2, prog)


@settings(max_examples=100, deadline=None)
@given(x=st.floats(0.0, 10000.0), y=st.floats(-3000.0, 3000.0), z=st.floats(-2000.0, 3000.0))
def test_height_on_a_straight_leg_is_the_linear_interpolation(x: float, y: float, z: float) -> None:
    verts = VERTS[:2]
    dist, prog, dz = polyline_offsets(np.array([x, y, z]), verts)
    assert abs(dist - abs(y)) <= 1e-9 and abs(prog - x) <= 1e-9
    assert abs(dz - (z - 0.1 * x)) <= 1e-9  # the leg climbs 1000 m over 10000 m


def test_accumulated_deviation_is_the_time_average() -> None:
    """One aircraft flying east level 300 m above a level plan that starts 200 m to its
    south: horizontal deviation 200 m, vertical 300 m, every step."""
    state = make_state([[0.0, 200.0, 300.0]], [200.0], [np.pi / 2])
    plan = FlightPlan(
        start=np.array([[[0.0, 0.0, 0.0]]]),
        waypoints=np.array([[[[100e3, 0.0, 0.0]]]]),
        n_waypoints=np.ones((1, 1), np.int64),
    )
    acc = MetricsAccumulator(state, plan, SimParams())
    none = np.zeros((1, 1), bool)
    for _ in range(10):
        nxt = dataclasses.replace(state, t=state.t + 1.0, pos=state.pos + state.vel * 1.0)
        acc.update(state, nxt, none, none, 1.0)
        state = nxt
    m = acc.summary(state, 0.0)
    np.testing.assert_allclose(m.deviation_m, [[200.0]], atol=1e-9)
    np.testing.assert_allclose(m.vertical_deviation_m, [[300.0]], atol=1e-9)
    np.testing.assert_allclose(m.active_time_s, [[10.0]])
