"""The compiled dynamics step equals the numpy reference bit for bit (dynamics_kernel).

Random manned and UAS aircraft of several worlds, some inactive, headings at and
around +-pi with commands on the other side (the wrap), pitch commands, UAS commands
of every direction, and aircraft that leave the altitude box (the clip, which the
reference applies to every altitude once any aircraft is clipped).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.dynamics.integrate import clip_uas_command, step_dynamics
from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import MANNED, UAS, AircraftState, heading_pitch_to_velocity

pytest.importorskip("numba")


def _state(rng: np.random.Generator, w: int, n: int, near_box: bool) -> AircraftState:
    kind = np.where(rng.random((w, n)) < 0.3, UAS, MANNED).astype(np.int8)
    speed = rng.uniform(60.0, 280.0, (w, n))
    psi = rng.choice([math.pi, -math.pi, 3.0, -3.0, 0.0], (w, n)) + rng.normal(0, 0.1, (w, n))
    theta = rng.uniform(-0.17, 0.17, (w, n))
    dyn = DynamicsParams()
    lo, hi = (dyn.ceiling_m - 30.0, dyn.ceiling_m + 30.0) if near_box else (3e3, 9e3)
    z = rng.uniform(lo, hi, (w, n))
    if near_box:
        z[:, ::3] = rng.uniform(dyn.floor_m - 20.0, dyn.floor_m + 20.0, z[:, ::3].shape)
    pos = np.stack([rng.uniform(-5e4, 5e4, (w, n)), rng.uniform(-5e4, 5e4, (w, n)), z], -1)
    vel = heading_pitch_to_velocity(speed, psi, theta)
    vel = np.where((kind == UAS)[..., None], vel + rng.normal(0, 5, vel.shape), vel)
    return AircraftState(
        t=12.0, pos=pos, vel=vel, speed=speed, psi=psi, theta=theta,
        psi_cmd=-np.sign(psi) * rng.uniform(2.5, math.pi, (w, n)),
        theta_cmd=rng.choice([-0.1745, 0.0, 0.1745], (w, n)),
        vel_cmd=vel + rng.normal(0, 30, vel.shape), kind=kind,
        active=rng.random((w, n)) > 0.15, wp_index=np.zeros((w, n), np.int64),
        level=np.zeros((w, n), np.int8),
    )  # fmt: skip


def _assert_same(state: AircraftState, dt: float, vel_cmd: np.ndarray | None = None) -> None:
    dyn = DynamicsParams()
    ref, rc = step_dynamics(state, dt, dyn, vel_cmd=vel_cmd)
    out, oc = step_dynamics(state, dt, dyn, vel_cmd=vel_cmd, compiled=True)
    np.testing.assert_array_equal(oc, rc)
    for f in dataclasses.fields(ref):
        a, b = getattr(ref, f.name), getattr(out, f.name)
        assert np.array_equal(np.asarray(a), np.asarray(b)), f.name
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f.name  # signed zeros too


@pytest.mark.parametrize("near_box", [False, True])
@pytest.mark.parametrize("dt", [1.0, 0.5, 5.0])
def test_step_equals_the_reference(near_box: bool, dt: float) -> None:
    rng = np.random.default_rng(int(dt * 10) + near_box)
    state = _state(rng, 3, 150, near_box)
    cmd = clip_uas_command(state.vel_cmd, DynamicsParams())
    _assert_same(state, dt, cmd)
    if near_box:
        _, clipped = step_dynamics(state, dt, DynamicsParams(), vel_cmd=cmd)
        assert clipped.sum() > 10  # the clip branch ran


angle = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(angle, angle, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
                min_size=1, max_size=6), st.booleans())  # fmt: skip
def test_hypothesis_angles(rows: list[tuple[float, float, float, float]], uas: bool) -> None:
    a = np.asarray(rows, float)[None]
    n = a.shape[1]
    speed = np.full((1, n), 150.0)
    vel = heading_pitch_to_velocity(speed, a[..., 0], a[..., 2])
    state = AircraftState(
        t=0.0, pos=np.zeros((1, n, 3)) + 5000.0, vel=vel, speed=speed, psi=a[..., 0],
        theta=a[..., 2], psi_cmd=a[..., 1], theta_cmd=a[..., 3], vel_cmd=vel[..., ::-1].copy(),
        kind=np.full((1, n), UAS if uas else MANNED, np.int8), active=np.ones((1, n), bool),
        wp_index=np.zeros((1, n), np.int64), level=np.zeros((1, n), np.int8),
    )  # fmt: skip
    _assert_same(state, 1.0)


def test_plan_velocity_and_waypoint_sequencing_equal_the_reference() -> None:
    """hasim.saa.guidance_kernel against the stepper's numpy plan velocity and
    advance_waypoints: UAS with several waypoints (some at the aircraft's position,
    straight above it, or already finished), manned commands around +-pi, every
    capture and plane-passing case; the same bits, signed zeros included."""
    from hasim.dynamics.state import FlightPlan
    from hasim.saa import guidance_kernel as gk
    from hasim.saa.guidance import advance_waypoints
    from hasim.sim.motion import plan_velocity as _plan_velocity
    from hasim.sim.params import SimParams

    rng = np.random.default_rng(3)
    w, n, k = 4, 300, 3
    st_ = _state(rng, w, n, near_box=False)
    wps = st_.pos[:, :, None, :] + rng.normal(0, 3e4, (w, n, k, 3)) * np.array([1, 1, 0.05])
    wps[:, ::7, 0] = st_.pos[:, ::7]  # target at the position: level flight north
    wps[:, 1::7, 0, :2] = st_.pos[:, 1::7, :2]  # straight above or below
    near = rng.random((w, n)) < 0.3  # within the capture radius
    wps[near, 0] = st_.pos[near] + rng.normal(0, 100.0, (int(near.sum()), 3))
    nwp = rng.integers(1, k + 1, (w, n))
    idx = np.minimum(rng.integers(0, k + 1, (w, n)), nwp)  # some finished
    st_ = dataclasses.replace(st_, wp_index=idx.astype(np.int64))
    plan = FlightPlan(start=st_.pos.copy(), waypoints=wps, n_waypoints=nwp.astype(np.int64))
    params = SimParams()
    ref = _plan_velocity(st_, plan, params)
    got = _plan_velocity(st_, plan, params, gk)
    assert ref.tobytes() == got.tobytes()
    prev = st_.pos - st_.vel * 1.0
    for radius in (0.0, 500.0):
        r_idx, r_done = advance_waypoints(
            st_.pos, prev, st_.wp_index, wps, plan.n_waypoints, radius
        )
        g_idx, g_done = gk.advance_waypoints(
            st_.pos, prev, st_.wp_index, wps, plan.n_waypoints, radius
        )
        np.testing.assert_array_equal(r_idx, g_idx)
        np.testing.assert_array_equal(r_done, g_done)
        assert (r_idx > st_.wp_index).sum() > 30 and (r_idx == st_.wp_index).sum() > 100


def test_finished_manned_equals_the_reference() -> None:
    """hasim.saa.guidance_kernel.finished_manned against the numpy einsum: aircraft short
    of, past and exactly on their destination's plane, zero-length legs, UAS rows."""
    from hasim.dynamics.state import FlightPlan
    from hasim.saa import guidance_kernel as gk
    from hasim.sim.motion import Finish, finished_manned

    rng = np.random.default_rng(8)
    w, n = 3, 400
    st_ = _state(rng, w, n, near_box=False)
    start = st_.pos - rng.normal(0, 4e4, (w, n, 3)) * np.array([1, 1, 0])
    dest = st_.pos + rng.normal(0, 4e4, (w, n, 3)) * np.array([1, 1, 0.01])
    dest[:, ::9] = st_.pos[:, ::9]  # exactly on the plane: along == length^2
    dest[:, 1::9, :2] = start[:, 1::9, :2]  # zero-length leg: never finished
    plan = FlightPlan(
        start=start, waypoints=dest[:, :, None, :], n_waypoints=np.ones((w, n), np.int64)
    )
    fin = Finish.of(plan)
    ref = finished_manned(st_, fin)
    got = finished_manned(st_, fin, gk)
    np.testing.assert_array_equal(ref, got)
    manned = st_.kind == MANNED
    assert ref[manned].sum() > 100 and (~ref[manned]).sum() > 100 and not ref[~manned].any()


def test_uas_command_clip_equals_the_reference() -> None:
    """dynamics_kernel.uas_command against clip_uas_command where UAS (the held
    command elsewhere): speeds below, inside and above the band, climb and descent
    beyond the limits, no horizontal part, a zero command; the same bits."""
    from hasim.dynamics.dynamics_kernel import uas_command

    rng = np.random.default_rng(6)
    dyn = DynamicsParams()
    v = rng.normal(0, 150.0, (3, 400, 3)) * np.array([1.0, 1.0, 0.3])
    v[:, :30, :2] = 0.0
    v[:, 30:40] = 0.0
    v[:, 40:80, 2] *= 20.0
    uas = rng.random((3, 400)) < 0.6
    held = rng.normal(0, 100.0, v.shape)
    lim = np.array([dyn.uas_max_descent_mps, dyn.uas_max_climb_mps, dyn.uas_min_speed_mps,
                    dyn.uas_max_speed_mps])  # fmt: skip
    ref = np.where(uas[..., None], clip_uas_command(v, dyn), held)
    assert uas_command(v, uas, held, lim).tobytes() == ref.tobytes()


def test_state_replace_is_dataclasses_replace() -> None:
    """AircraftState.replace (the step loop's fast copy) equals dataclasses.replace, and
    an unknown field is a TypeError as there."""
    st_ = _state(np.random.default_rng(1), 2, 5, near_box=False)
    a = st_.replace(t=4.0, pos=st_.pos * 2.0)
    b = dataclasses.replace(st_, t=4.0, pos=st_.pos * 2.0)
    for f in dataclasses.fields(a):
        assert np.array_equal(np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name)))
    assert a.vel is st_.vel and st_.t == 12.0  # shares the untouched arrays; no mutation
    with pytest.raises(TypeError, match="no field"):
        st_.replace(bogus=1.0)
