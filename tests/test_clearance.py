"""Back to the clearance (hasim.pilots.clearance; DESIGN 6, docs/pilots.md).

Worked cases of the look-ahead, then closed-loop flights through the engine: a single
manned aircraft displaced from its planned track (up to 10 nm sideways and 6000 ft
vertically, heading and pitch commands off the track) returns to it and holds it
without chattering; and the return probe of the observation (worked geometries).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_state
from hasim.dynamics.state import FlightPlan
from hasim.geometry.track import track_offsets
from hasim.pilots.actions import DOWN, LEFT, RIGHT, STRAIGHT, UP
from hasim.pilots.base import PilotSet
from hasim.pilots.clearance import clearance_actions, settled_errors
from hasim.pilots.levelk import LevelKPolicy, obs_params_for
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.observation import observe
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.units import FT, KT, NM

D2R = math.pi / 180.0


def north_plan(x0: float, z0: float, n: int = 1) -> FlightPlan:
    """A north-bound planned track from (x0, 0, z0) to (x0, 1000 km, z0) for n aircraft."""
    start = np.array([[[x0, 0.0, z0]] * n])
    wp = np.array([[[[x0, 1e6, z0]]] * n])
    return FlightPlan(start, wp, np.ones((1, n), np.int64))


def scene(dx: float, dz: float, psi: float = 0.0, theta: float = 0.0, v: float = 250.0):
    """One aircraft at (dx, 20 km, 6000 m + dz) heading psi, pitch theta; plan x = 0."""
    st_ = make_state([[dx, 20000.0, 6000.0 + dz]], [v], [psi], [theta])
    return st_, north_plan(0.0, 6000.0)


def test_settled_errors_worked_values() -> None:
    """e + V tau sin(course error), h + V tau sin(pitch - slope): 250 m/s, tau 10 s."""
    s, plan = scene(1000.0, -200.0, psi=30 * D2R, theta=-10 * D2R)
    o = observe(s, plan)
    assert o.return_conflict[0, 0] == 0
    assert o.cross_track_m[0, 0] == pytest.approx(1000.0, abs=1e-9)
    assert o.course_err[0, 0] == pytest.approx(30 * D2R, abs=1e-12)
    cross, height = settled_errors(o, 10.0)
    assert cross[0, 0] == pytest.approx(1000.0 + 2500.0 * 0.5, rel=1e-12)
    assert height[0, 0] == pytest.approx(-200.0 - 2500.0 * math.sin(10 * D2R), rel=1e-12)


def test_on_track_and_level_flies_straight() -> None:
    s, plan = scene(0.0, 0.0)
    assert clearance_actions(observe(s, plan))[0, 0] == STRAIGHT


@pytest.mark.parametrize(
    ("dx", "dz", "expected"),
    [(4 * NM, 0.0, LEFT), (-4 * NM, 0.0, RIGHT), (0.0, 3000 * FT, DOWN), (0.0, -3000 * FT, UP)],
)
def test_the_first_action_points_back(dx: float, dz: float, expected: int) -> None:
    s, plan = scene(dx, dz)
    assert clearance_actions(observe(s, plan))[0, 0] == expected


def test_levels_off_before_the_track_to_allow_for_the_lag() -> None:
    """Climbing at 10 deg (commanded), 1000 ft below the track at 250 m/s: levelling now
    settles 2500 sin(10 deg) = 434 m = 1424 ft higher, past the track: level off now.
    2000 ft below it would settle 576 ft short: keep climbing."""
    for below_ft, expected in ((1000.0, DOWN), (2000.0, STRAIGHT)):
        s, plan = scene(0.0, -below_ft * FT, theta=10 * D2R)
        assert clearance_actions(observe(s, plan))[0, 0] == expected, below_ft


def test_the_larger_error_acts_first() -> None:
    s, plan = scene(1 * NM, 3000 * FT)  # 3 units vertically, 0.2 laterally
    assert clearance_actions(observe(s, plan))[0, 0] == DOWN
    s, plan = scene(8 * NM, 500 * FT)  # 0.5 units vertically, 1.6 laterally
    assert clearance_actions(observe(s, plan))[0, 0] == LEFT


def _fly(s, plan, minutes: float = 15.0):
    """Closed loop through the engine: a level-k pilot (random network, never asked: no
    traffic) with the clearance rule; returns the offsets every decision."""
    q = QFunction(MLP(rng=np.random.default_rng(0)), Scaling.identity(15))
    pilot = LevelKPolicy(q, 1, obs_params_for(10.0), nav_rule="clearance")

    class Track:
        every_s = 5.0

        def __init__(self) -> None:
            self.rows: list[tuple[float, float, float]] = []

        def record(self, state, in_los) -> None:  # type: ignore[no-untyped-def]
            t = track_offsets(state.pos, plan.polyline())
            self.rows.append((state.t, float(t.cross[0, 0]), float(t.height[0, 0])))

        def close(self) -> None: ...

        def abort(self) -> None: ...

    rec = Track()
    pilots = PilotSet((pilot,), np.zeros((1, 1), np.int64))
    simulate(s, plan, SimParams(duration_s=60.0 * minutes), pilots, np.random.default_rng(0), rec)
    return np.array(rec.rows)


@settings(max_examples=12, deadline=None)
@given(
    dx=st.floats(-10 * NM, 10 * NM),
    dz=st.floats(-6000 * FT, 6000 * FT),
    psi_k=st.integers(-2, 2),
    theta_k=st.integers(-1, 1),
    v_kt=st.floats(150.0, 550.0),
)
def test_closed_loop_returns_and_holds(
    dx: float, dz: float, psi_k: int, theta_k: int, v_kt: float
) -> None:
    s, plan = scene(dx, dz, psi=psi_k * 45 * D2R, theta=theta_k * 10 * D2R, v=v_kt * KT)
    rows = _fly(s, plan, minutes=12.0)
    tail = rows[rows[:, 0] >= 9 * 60.0]  # after nine minutes: back and holding
    assert np.all(np.abs(tail[:, 1]) < 0.5 * NM), (dx, dz, np.abs(tail[:, 1]).max())
    assert np.all(np.abs(tail[:, 2]) < 500 * FT), (dx, dz, np.abs(tail[:, 2]).max())
    # no oscillation about the track: beyond the 300 ft capture band the height error
    # changes sign at most once (one overshoot), the cross-track error at most twice
    h = rows[:, 2][np.abs(rows[:, 2]) > 300 * FT]
    x = rows[:, 1][np.abs(rows[:, 1]) > 0.25 * NM]
    assert np.count_nonzero(np.diff(np.sign(h))) <= 1
    assert np.count_nonzero(np.diff(np.sign(x))) <= 2


def test_return_probe_worked_geometries() -> None:
    """Two aircraft 6 km apart (inside 5 nm), the first 2000 ft above its track, the
    second on a track 1000 ft above the first's: flying back, the first would descend
    through the second's level, so its probe fails. 8 nm apart (inside the 10 nm
    horizon, outside the probe's 1.2 x 5 nm cylinder) on parallel tracks it passes;
    20 nm apart nobody is within the horizon at all."""

    def two(gap_m: float):
        s = make_state(
            [[0.0, 0.0, 6000.0 + 2000 * FT], [gap_m, 0.0, 6000.0 + 1000 * FT]],
            [200.0, 200.0],
            [0.0, 0.0],
        )
        start = np.array([[[0.0, -1e5, 6000.0], [gap_m, -1e5, 6000.0 + 1000 * FT]]])
        wp = start + np.array([0.0, 2e5, 0.0])
        return s, FlightPlan(start, wp[:, :, None, :], np.ones((1, 2), np.int64))

    near = observe(*two(6000.0))
    assert near.status.tolist() == [[0, 0]] and near.return_conflict[0, 0] == 1
    apart = observe(*two(8 * NM))
    assert apart.traffic.tolist() == [[1, 1]] and apart.return_conflict.tolist() == [[0, 0]]
    far = observe(*two(20 * NM))
    assert far.return_conflict.tolist() == [[0, 0]] and far.traffic.tolist() == [[0, 0]]


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.one_of(st.integers(-3, 3).map(lambda k: k * 1000.0),
                              st.floats(-5e3, 5e3, allow_nan=False))] * 3),
        min_size=2, max_size=6,
    ),
    st.tuples(*[st.floats(-6e3, 6e3, allow_nan=False)] * 3),
)  # fmt: skip
def test_compiled_track_offsets_equal_the_reference(
    verts: list[tuple[float, float, float]], p: tuple[float, float, float]
) -> None:
    """track_offsets(compiled=True) against numpy on hypothesis polylines: lattice
    vertices (ties between segments, repeated and vertical segments, points on a
    vertex): every field bit for bit."""
    pytest.importorskip("numba")
    import dataclasses

    v = np.array(verts)[None]
    q = np.array(p)[None]
    a, b = track_offsets(q, v), track_offsets(q, v, compiled=True)
    for f in dataclasses.fields(a):
        assert getattr(a, f.name).tobytes() == getattr(b, f.name).tobytes(), f.name
