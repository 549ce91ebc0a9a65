"""Pilot observation space and network encoding (paper III-B, DESIGN 6).

Own aircraft 0 sits at the origin flying north (heading 0) level at 200 m/s towards a
destination 500 km north unless stated; heading is clockwise from north, so "left" is
west (negative x). Every negative case has a positive control that changes one
parameter, so the test can fail both ways.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_plan, make_state
from hasim.dynamics.state import MANNED, UAS, AircraftState, FlightPlan
from hasim.geometry.angles import wrap_pi
from hasim.geometry.cylinder import conflict_within
from hasim.kernels import kernels_available
from hasim.pilots.actions import ACTION_CODES, DOWN, LEFT, RIGHT, STRAIGHT, UP
from hasim.pilots.encoding import (
    INPUT_DIM,
    OBSERVATION_SPEC_VERSION,
    encode,
    encode_all_actions,
)
from hasim.pilots.observation import Observation, ObservationParams, observe
from hasim.pilots.observation_reference import observe_scalar
from hasim.units import FT, NM

D2R = math.pi / 180.0
DEST = [0.0, 500e3, 0.0]


def scene(
    intruders: list[tuple[list[float], float, float, float]],
    own: tuple[list[float], float, float, float] = ([0.0, 0.0, 0.0], 200.0, 0.0, 0.0),
    dest: list[float] = DEST,
    kinds: list[int] | None = None,
) -> tuple[AircraftState, FlightPlan]:
    """One world: own aircraft 0 then the intruders, each (pos m, speed m/s, psi deg, theta deg)."""
    ac = [own, *intruders]
    st = make_state(
        [a[0] for a in ac],
        [a[1] for a in ac],
        [a[2] * D2R for a in ac],
        [a[3] * D2R for a in ac],
        kind=kinds,
    )
    ahead = [
        [[a[0][0] + 1e6 * math.sin(a[2] * D2R), a[0][1] + 1e6 * math.cos(a[2] * D2R), a[0][2]]]
        for a in intruders
    ]
    return st, make_plan(st, [[dest], *ahead])


def own_obs(st: AircraftState, plan: FlightPlan, **kw: float) -> Observation:
    return observe(st, plan, dataclasses.replace(ObservationParams(), **kw))


def field(o: Observation, name: str, i: int = 0) -> float:
    return float(getattr(o, name)[0, i])


# ---------------------------------------------------------------- hand-built geometries


def test_ahead_left_climbing_crossing_from_left() -> None:
    # Intruder ahead-left, below, flying east (from our left to our right), climbing 3 deg.
    st, plan = scene([([-8000.0, 8000.0, -250.0], 200.0, 90.0, 3.0)])
    o = observe(st, plan)
    assert field(o, "status") == 1 and field(o, "intruder") == 1
    assert field(o, "phi_h") == pytest.approx(-math.pi / 4, abs=1e-12)  # left: negative
    assert field(o, "phi_v") == pytest.approx(math.atan2(-250.0, 8000.0 * math.sqrt(2)), abs=1e-12)
    assert field(o, "enc_h") == -0.5  # C#2 crossing from the left
    assert field(o, "enc_v") == 0.5  # C#7 below, converging (it climbs towards us)
    assert field(o, "range_rate") < 0
    x = encode(o, np.array([[STRAIGHT, STRAIGHT]]))[0, 0]
    assert x[2:7].tolist() == [1.0, -1.0, -1.0, -0.5, 0.5]
    # Seen from the intruder: we are to its right, crossing from the right, above converging.
    assert field(o, "phi_h", 1) > 0 and field(o, "enc_h", 1) == 0.5
    assert field(o, "enc_v", 1) == -1.0


def test_intruder_behind_is_outside_fov_but_it_sees_us() -> None:
    # Faster aircraft 11 km behind, same track: LoS predicted in 13.4 s.
    st, plan = scene([([0.0, -11000.0, 0.0], 280.0, 0.0, 0.0)], own=([0, 0, 0], 150.0, 0.0, 0.0))
    r, v = st.pos[0, 1] - st.pos[0, 0], st.vel[0, 1] - st.vel[0, 0]
    assert bool(conflict_within(r, v, 5 * NM, 1000 * FT, 20.0)[0])
    o = observe(st, plan)
    assert field(o, "status") == 0 and field(o, "intruder") == -1
    assert field(o, "phi_h") == 0.0 and field(o, "enc_h") == 0.0
    assert field(o, "status", 1) == 1 and field(o, "intruder", 1) == 0
    assert field(o, "enc_h", 1) == 1.0  # C#4 overtaking
    assert field(o, "phi_h", 1) == pytest.approx(0.0, abs=1e-12)
    # A full-circle field of view sees it (positive control).
    assert field(own_obs(st, plan, half_angle_h_rad=math.pi), "status") == 1


@pytest.mark.parametrize(
    ("dz", "theta_deg", "code"),
    [
        (280.0, -2.0, -1.0),  # C#5 above, converging (descends towards us)
        (100.0, 2.0, -0.5),  # C#6 above, climbing away
        (100.0, 0.0, -0.5),  # C#6 above, level: not converging
        (-280.0, 2.0, 0.5),  # C#7 below, climbing towards us
        (-100.0, -2.0, 1.0),  # C#8 below, descending away
    ],
)
def test_vertical_encounter_types(dz: float, theta_deg: float, code: float) -> None:
    st, plan = scene([([0.0, 15000.0, dz], 200.0, 180.0, theta_deg)])
    o = observe(st, plan)
    assert field(o, "status") == 1
    assert field(o, "enc_v") == code
    assert field(o, "enc_h") == -1.0  # C#1 head-on
    assert np.sign(field(o, "phi_v")) == np.sign(dz)
    closing = 200.0 + 200.0 * math.cos(theta_deg * D2R)  # horizontal closing speed
    assert field(o, "t_los") == pytest.approx((15000.0 - 5 * NM) / closing, abs=1e-9)


def test_outside_horizon() -> None:
    # Head-on 20 km (10.8 nm) away, 600 m/s closing: LoS at 17.9 s, inside the window.
    st, plan = scene([([0.0, 20000.0, 0.0], 400.0, 180.0, 0.0)])
    assert field(observe(st, plan), "status") == 0
    assert field(own_obs(st, plan, horizon_m=12 * NM), "status") == 1


def test_outside_fov_horizontally_and_vertically() -> None:
    # Intruder 12 km away at bearing 120 deg (right, behind the wing line), its relative
    # velocity (200 m/s) pointing straight at us; own speed 100 m/s.
    b = 120.0 * D2R
    p = [12000.0 * math.sin(b), 12000.0 * math.cos(b), 0.0]
    vj = np.array([0.0, 100.0]) - 200.0 * np.array([math.sin(b), math.cos(b)])
    psi_j = math.degrees(math.atan2(vj[0], vj[1]))  # about -41 deg
    st, plan = scene([(p, float(np.hypot(*vj)), psi_j, 0.0)], own=([0, 0, 0], 100.0, 0.0, 0.0))
    r, v = st.pos[0, 1] - st.pos[0, 0], st.vel[0, 1] - st.vel[0, 0]
    assert bool(conflict_within(r, v, 5 * NM, 1000 * FT, 20.0)[0]) and float(r @ v) < 0
    assert field(observe(st, plan), "status", 0) == 0
    o = own_obs(st, plan, half_angle_h_rad=130 * D2R)
    assert field(o, "status") == 1 and field(o, "phi_h") == pytest.approx(b, abs=1e-12)
    assert field(o, "t_los") == pytest.approx((12000.0 - 5 * NM) / 200.0, abs=1e-9)
    assert field(o, "enc_h") == 1.0  # relative heading -41 deg: same direction (C#4)
    # Vertically: steep above (elevation 40 deg), descending onto us.
    st, plan = scene([([0.0, 3000.0, 2517.0], 200.0, 180.0, -40.0)])
    r, v = st.pos[0, 1] - st.pos[0, 0], st.vel[0, 1] - st.vel[0, 0]
    assert bool(conflict_within(r, v, 5 * NM, 1000 * FT, 20.0)[0])
    assert field(observe(st, plan), "status") == 0
    assert field(own_obs(st, plan, half_angle_v_rad=45 * D2R), "status") == 1


def test_beyond_window() -> None:
    # Overtaking a slower aircraft ahead at 30 m/s: LoS entry in 40 s.
    st, plan = scene([([0.0, 5 * NM + 1200.0, 0.0], 120.0, 0.0, 0.0)], own=([0, 0, 0], 150, 0, 0))
    o = observe(st, plan)
    assert field(o, "status") == 0
    o = own_obs(st, plan, window_s=60.0)
    assert field(o, "status") == 1 and field(o, "t_los") == pytest.approx(40.0, abs=1e-9)
    assert field(o, "enc_h") == 1.0  # C#4


def test_already_in_los_counts_even_diverging_and_behind() -> None:
    st, plan = scene([([2000.0, -3000.0, 100.0], 250.0, 150.0, 0.0)])  # behind-right, opening
    o = observe(st, plan)
    assert field(o, "range_rate") > 0
    assert field(o, "status") == 1 and field(o, "t_los") == 0.0
    assert abs(field(o, "phi_h")) > 110 * D2R
    # Out of LoS vertically (1100 ft): nothing.
    st, plan = scene([([2000.0, -3000.0, 1100 * FT], 250.0, 150.0, 0.0)])
    assert field(observe(st, plan), "status") == 0


def test_diverging_and_miss_are_not_detected() -> None:
    st, plan = scene([([0.0, 10000.0, 0.0], 250.0, 0.0, 0.0)], own=([0, 0, 0], 150, 0, 0))
    assert field(observe(st, plan), "status") == 0  # ahead and faster: opening
    # Opposite direction on a parallel track 6 nm to the left: closing, no LoS.
    st, plan = scene([([-6 * NM, 12000.0, 0.0], 200.0, 180.0, 0.0)])
    o = observe(st, plan)
    assert field(o, "status") == 0
    st, plan = scene([([-4 * NM, 12000.0, 0.0], 200.0, 180.0, 0.0)])  # 4 nm: LoS at 16 s
    assert field(observe(st, plan), "status") == 1


@pytest.mark.parametrize(
    ("dpsi_deg", "code"),
    [
        *[(180.0, -1.0), (140.0, -1.0), (-150.0, -1.0)],  # C#1 head-on
        *[(130.0, -0.5), (90.0, -0.5), (60.0, -0.5)],  # C#2 crossing from the left
        *[(-60.0, 0.5), (-90.0, 0.5), (-130.0, 0.5)],  # C#3 crossing from the right
        *[(40.0, 1.0), (0.0, 1.0), (-20.0, 1.0)],  # C#4 same direction
    ],
)
def test_horizontal_encounter_types(dpsi_deg: float, code: float) -> None:
    # Collision course, 11 km apart: the relative motion brings the intruder onto us.
    own_v = np.array([0.0, 280.0])
    sp = 150.0 if abs(dpsi_deg) < 45 else 250.0
    iv = sp * np.array([math.sin(dpsi_deg * D2R), math.cos(dpsi_deg * D2R)])
    p = (own_v - iv) * 11000.0 / np.linalg.norm(own_v - iv)
    st, plan = scene([([p[0], p[1], 0.0], sp, dpsi_deg, 0.0)], own=([0, 0, 0], 280.0, 0.0, 0.0))
    o = observe(st, plan)
    assert field(o, "status") == 1
    assert field(o, "enc_h") == code
    if 45 < abs(dpsi_deg) < 180:  # crossing: it comes from the side its heading points away from
        assert np.sign(field(o, "phi_h")) == -np.sign(dpsi_deg)


def test_several_intruders_attend_earliest_los() -> None:
    slow_close = ([0.0, 5 * NM + 1500.0, 0.0], 150.0, 0.0, 0.0)  # overtaken: LoS at 15 s
    fast_far = ([-1000.0, 16000.0, 0.0], 250.0, 180.0, 0.0)  # head-on: LoS at 14.9 s
    fast_farther = ([1000.0, 17000.0, 0.0], 250.0, 180.0, 0.0)  # LoS at 17.1 s
    st, plan = scene([slow_close, fast_farther, fast_far], own=([0, 0, 0], 250.0, 0.0, 0.0))
    o = observe(st, plan)
    assert field(o, "n_detected") == 3 and field(o, "intruder") == 3
    assert field(o, "t_los") < 15.0 and field(o, "enc_h") == -1.0
    # Two already in LoS (entry 0): the nearer is attended.
    st, plan = scene([([0.0, 6000.0, 0.0], 200.0, 0.0, 0.0), ([0.0, 4000.0, 0.0], 200.0, 0.0, 0.0)])
    o = observe(st, plan)
    assert field(o, "intruder") == 2 and field(o, "t_los") == 0.0


def test_inactive_never_observe_nor_observed_and_uas_are_intruders() -> None:
    st, plan = scene([([0.0, 15000.0, 0.0], 200.0, 180.0, 0.0)], kinds=[MANNED, UAS])
    o = observe(st, plan)
    assert field(o, "status") == 1 and field(o, "intruder") == 1  # a UAS is an intruder
    off = st.replace(active=np.array([[True, False]]))
    o = observe(off, plan)
    assert field(o, "status") == 0 and field(o, "status", 1) == 0
    assert not bool(o.observer[0, 1]) and field(o, "beta_h", 1) == 0.0


@pytest.mark.parametrize(
    ("dest", "sh", "sv"),
    [
        ([-50e3, 300e3, 0.0], 1, 0),  # destination to the left: flying right of the line
        ([50e3, 300e3, 0.0], -1, 0),  # to the right
        ([0.0, 300e3, 10e3], 0, -1),  # above: flying below the line
        ([0.0, 300e3, -10e3], 0, 1),  # below
        ([-3e3, 300e3, 3e3], 0, 0),  # within the 1 deg deadband (0.57 deg each)
        ([0.0, -300e3, 0.0], 1, 0),  # behind: beta_h = pi
    ],
)
def test_beta_signs_and_deadband(dest: list[float], sh: int, sv: int) -> None:
    st, plan = scene([], dest=dest)
    o = observe(st, plan)
    assert field(o, "sgn_beta_h") == sh and field(o, "sgn_beta_v") == sv
    exp_h = wrap_pi(-math.atan2(dest[0], dest[1]))
    exp_v = -math.atan2(dest[2], math.hypot(dest[0], dest[1]))
    assert field(o, "beta_h") == pytest.approx(exp_h, abs=1e-12)
    assert field(o, "beta_v") == pytest.approx(exp_v, abs=1e-12)
    x = encode(o, np.array([[UP]]))[0, 0]
    assert x[:2].tolist() == [sh, sv]
    tight = own_obs(st, plan, beta_deadband_rad=1e-9)
    assert field(tight, "sgn_beta_h") == np.sign(exp_h)


def test_paper_figure_example_angles() -> None:
    # Paper Fig. 3 example: phi_H = -40 deg, phi_V = +35 deg (level own aircraft).
    e, b, rng = 35 * D2R, -40 * D2R, 6000.0
    p = [rng * math.cos(e) * math.sin(b), rng * math.cos(e) * math.cos(b), rng * math.sin(e)]
    st, plan = scene([(p, 250.0, 180.0, -45.0)])
    o = own_obs(st, plan, half_angle_v_rad=40 * D2R)
    assert field(o, "status") == 1
    assert field(o, "phi_h") == pytest.approx(b, abs=1e-12)
    assert field(o, "phi_v") == pytest.approx(e, abs=1e-12)


def test_traffic_in_any_direction_within_the_horizon() -> None:
    # 8 nm behind, flying away: outside the sector and no conflict, yet traffic
    st, plan = scene([([0.0, -8 * NM, 0.0], 150.0, 180.0, 0.0)])
    o = observe(st, plan)
    assert field(o, "status") == 0 and field(o, "traffic") == 1
    assert field(o, "traffic", 1) == 1  # symmetric: we are within its horizon too
    # positive control: 12 nm behind is beyond the 10 nm horizon
    st, plan = scene([([0.0, -12 * NM, 0.0], 150.0, 180.0, 0.0)])
    assert field(observe(st, plan), "traffic") == 0
    # 4.99 nm and 900 ft: in LoS now, so traffic even with a 5 nm horizon (3-D range > 5 nm)
    st, plan = scene([([4.99 * NM, 0.0, 900 * FT], 150.0, 90.0, 0.0)])
    o = own_obs(st, plan, horizon_m=5 * NM)
    assert field(o, "traffic") == 1 and field(o, "status") == 1
    st, plan = scene([([5.01 * NM, 0.0, 900 * FT], 150.0, 90.0, 0.0)])
    assert field(own_obs(st, plan, horizon_m=5 * NM), "traffic") == 0


def test_command_angles_to_the_ideal_line() -> None:
    # flying north, destination 100 km east and 1 km up; commands: heading 45 deg, pitch 10 deg
    st, plan = scene([], dest=[100e3, 0.0, 1000.0])
    st = dataclasses.replace(st, psi_cmd=np.array([[45 * D2R]]), theta_cmd=np.array([[10 * D2R]]))
    o = observe(st, plan)
    assert field(o, "beta_h_cmd") == pytest.approx(-45 * D2R, abs=1e-12)  # left of the line
    assert field(o, "beta_v_cmd") == pytest.approx(10 * D2R - math.atan2(1000.0, 100e3), abs=1e-12)
    assert field(o, "pitch_cmd") == pytest.approx(10 * D2R, abs=1e-15)
    assert field(o, "beta_h") == pytest.approx(-90 * D2R, abs=1e-12)  # the velocity: north


# ---------------------------------------------------------------- oracles: scalar and pruned


def random_worlds(
    rng: np.random.Generator, w: int, n: int, box: float
) -> tuple[AircraftState, FlightPlan]:
    from hasim.dynamics.state import heading_pitch_to_velocity

    pos = np.stack(
        [
            rng.uniform(-box, box, (w, n)),
            rng.uniform(-box, box, (w, n)),
            rng.uniform(-700, 700, (w, n)),
        ],
        axis=-1,
    )
    sp = rng.uniform(77.0, 283.0, (w, n))
    psi = rng.uniform(-math.pi, math.pi, (w, n))
    th = rng.uniform(-10 * D2R, 10 * D2R, (w, n))
    vel = heading_pitch_to_velocity(sp, psi, th)
    kind = rng.choice([MANNED, UAS], size=(w, n), p=[0.8, 0.2]).astype(np.int8)
    st = AircraftState(
        t=0.0,
        pos=pos,
        vel=vel,
        speed=sp,
        psi=psi,
        theta=th,
        psi_cmd=psi,
        theta_cmd=th,
        vel_cmd=vel,
        kind=kind,
        active=rng.random((w, n)) > 0.1,
        wp_index=np.zeros((w, n), np.int64),
        level=np.zeros((w, n), np.int8),
    )
    dest = pos + rng.uniform(-300e3, 300e3, (w, n, 3)) * np.array([1.0, 1.0, 0.02])
    plan = FlightPlan(
        start=pos.copy(), waypoints=dest[:, :, None, :], n_waypoints=np.ones((w, n), np.int64)
    )
    # commands that differ from the flown heading and pitch (a turn or pitch in progress)
    st = dataclasses.replace(
        st,
        psi_cmd=wrap_pi(psi + rng.choice([-1.0, 0.0, 1.0], (w, n)) * math.pi / 4),
        theta_cmd=rng.choice([-10.0, 0.0, 10.0], (w, n)) * D2R,
    )
    return st, plan


def test_vectorised_equals_scalar_reference() -> None:
    rng = np.random.default_rng(1)
    n_det = n_multi = n_traffic = n_closing = n_opening = 0
    for n in (2, 3, 5, 8):
        st, plan = random_worlds(rng, 60, n, 9000.0)
        prev = rng.integers(0, 5, (60, n)).astype(np.int8)
        for params in (
            ObservationParams(),
            ObservationParams(horizon_m=5 * NM, half_angle_h_rad=60 * D2R),
        ):
            o = observe(st, plan, params, prev)
            for w in range(60):
                for i in range(n):
                    ref = observe_scalar(st, plan, params, prev, w, i)
                    for name in (
                        "intruder",
                        "status",
                        "n_detected",
                        "sgn_beta_h",
                        "sgn_beta_v",
                        "enc_h",
                        "enc_v",
                        "prev_action",
                        "traffic",
                        "return_conflict",
                        "pitch_cmd",
                    ):
                        assert getattr(o, name)[w, i] == ref[name], (name, w, i)
                    for name in (
                        *("phi_h", "phi_v", "beta_h", "beta_v", "dev_angle", "range_rate"),
                        *("beta_h_cmd", "beta_v_cmd", "course_err", "course_err_cmd"),
                        *("pitch", "plan_slope"),
                    ):
                        assert abs(getattr(o, name)[w, i] - ref[name]) <= 1e-12, (
                            name,
                            w,
                            i,
                        )
                    assert abs(o.range_m[w, i] - ref["range_m"]) <= 1e-12 * max(1.0, ref["range_m"])
                    for name in ("cross_track_m", "alt_offset_m", "speed"):
                        assert abs(getattr(o, name)[w, i] - ref[name]) <= 1e-6, (name, w, i)
                    assert abs(o.t_los[w, i] - ref["t_los"]) <= 1e-9 * max(1.0, ref["t_los"])
            n_det += int(o.status.sum())
            n_multi += int((o.n_detected >= 2).sum())
            n_traffic += int((o.traffic & (o.status == 0)).sum())
            n_closing += int((o.return_conflict & (o.status == 0)).sum())
            n_opening += int((o.traffic & ~o.return_conflict.astype(bool)).sum())
    assert n_det > 300  # the random states exercise detection, not just empty skies
    assert n_traffic > 100  # and traffic in the horizon without a predicted conflict
    assert n_multi > 20  # and the choice among several detected intruders
    assert n_closing > 50 and n_opening > 50  # probes in conflict and clear both occur


def test_dense_equals_pruned_n300() -> None:
    """All pairs, sweep-and-prune, and sweep-and-prune by the compiled candidate kernel."""
    rng = np.random.default_rng(7)
    n_traffic = 0
    for w, n, box in ((1, 300, 40000.0), (3, 120, 40000.0), (1, 300, 200000.0)):
        st, plan = random_worlds(rng, w, n, box)
        a = observe(st, plan, method="dense")
        pruned = [observe(st, plan, method="pruned")]
        if kernels_available():  # the candidate pairs by the compiled kernel: the same bits
            pruned.append(observe(st, plan, method="pruned", kernels="compiled"))
        assert int(a.status.sum()) > 20 and int(a.n_detected.max()) >= 2
        n_traffic += int((a.traffic.astype(bool) & (a.status == 0)).sum())
        for b in pruned:
            for f in dataclasses.fields(Observation):
                np.testing.assert_array_equal(
                    getattr(a, f.name), getattr(b, f.name), err_msg=f.name
                )
    # the sparse world has traffic that is not a detection (beyond the LoS candidates)
    assert n_traffic > 20


# ---------------------------------------------------------------- encoding


def test_encoding_layout_and_continuous() -> None:
    st, plan = scene([([-8000.0, 8000.0, -250.0], 200.0, 90.0, 3.0)], dest=[-50e3, 300e3, 10e3])
    o = observe(st, plan, prev_action=np.array([[LEFT, DOWN]], np.int8))
    x = encode(o, np.array([[RIGHT, UP]]))
    assert x.shape == (1, 2, INPUT_DIM) and OBSERVATION_SPEC_VERSION.startswith("obs-")
    assert x[0, 0].tolist() == [1, -1, 1, -1, -1, -0.5, 0.5, 0, 0, 0, 1, 0, 1, 0, 0]
    np.testing.assert_array_equal(x[0, 1, 7:11], ACTION_CODES[DOWN])
    c = encode(o, np.array([[RIGHT, UP]]), mode="continuous")
    exp = [o.beta_h[0, 0] / math.pi, o.beta_v[0, 0] / (math.pi / 2)]
    exp += [1.0, o.phi_h[0, 0] / math.pi, o.phi_v[0, 0] / (math.pi / 2)]
    np.testing.assert_allclose(c[0, 0, :5], exp, atol=1e-15)
    np.testing.assert_array_equal(c[..., 5:], x[..., 5:])
    assert np.all(np.abs(c) <= 1.0)
    allx = encode_all_actions(o, mode="continuous")
    assert allx.shape == (1, 2, 5, INPUT_DIM)
    for a in range(5):
        np.testing.assert_array_equal(
            allx[:, :, a], encode(o, np.full((1, 2), a), mode="continuous")
        )
    with pytest.raises(ValueError, match="action codes"):
        encode(o, np.array([[5, 0]]))
    with pytest.raises(ValueError, match="mode"):
        encode(o, np.array([[0, 0]]), mode="bogus")  # type: ignore[arg-type]


def test_compiled_cylinder_conflict_equals_conflict_within() -> None:
    """The observation kernel's cylinder test against conflict_within on 20000 seeded
    rows (still horizontally or vertically, inside now, touching the boundary)."""
    pytest.importorskip("numba")
    from hasim.pilots.observation_kernel import cylinder_conflict

    rng = np.random.default_rng(9)
    r = rng.normal(0, 12000.0, (20000, 3)) * np.array([1.0, 1.0, 0.05])
    v = rng.normal(0, 250.0, (20000, 3)) * np.array([1.0, 1.0, 0.05])
    v[:2000, :2] = 0.0
    v[2000:4000, 2] = 0.0
    r[4000:5000] *= 0.05
    r[5000:5100, 2] = 304.8
    for la in (0.0, 20.0, 120.0):
        c, t_in, _ = conflict_within(r, v, 9260.0, 304.8, la)
        got = [cylinder_conflict(*a, *b, 9260.0, 304.8, la) for a, b in zip(r, v, strict=True)]
        assert np.array_equal(c, [g[0] for g in got])
        assert t_in.tobytes() == np.array([g[1] for g in got]).tobytes()
        assert c.sum() > 500


def test_compiled_wrap_pi_and_mod_equal_numpys_bits() -> None:
    """The tail kernel's wrap_pi and np.mod against numpy on 40000 seeded angles, the
    boundaries (+-pi, the floats next to them, multiples of 2 pi) and signed zeros."""
    pytest.importorskip("numba")
    from hasim.pilots.observation_tail_kernel import npmod
    from hasim.pilots.observation_tail_kernel import wrap_pi as wrap_kernel

    rng = np.random.default_rng(21)
    pi = math.pi
    edges = [pi, -pi, 0.0, -0.0, 2 * pi, -2 * pi, 3 * pi, -3 * pi, 1e-300, -1e-300, 1e6]
    edges += [float(np.nextafter(e, s)) for e in (pi, -pi) for s in (-9.0, 9.0)]
    x = np.concatenate([rng.uniform(-4 * pi, 4 * pi, 40000), edges])
    want = wrap_pi(x)
    got = np.array([wrap_kernel(float(a)) for a in x])
    assert want.tobytes() == got.tobytes()
    b = np.array([2 * pi, -2 * pi, 3.0, -0.5])
    for bb in b:
        m = np.array([npmod(float(a), float(bb)) for a in x])
        assert np.mod(x, bb).tobytes() == m.tobytes()
    assert np.count_nonzero(np.abs(x) > pi) > 10000  # the wrapping branch ran


@pytest.mark.skipif(not kernels_available(), reason="numba is not installed")
@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.0, 1.0, 1e-12, 1e4]),
    st.sampled_from([0.0, 1.0, 1e-7]),
)
def test_compiled_frames_and_paths_equal_numpys_bits(seed: int, scale: float, vz: float) -> None:
    """frames + on_track by the kernel: every array of every aircraft, bit for bit,
    with zero speeds, offsets, pitches and slopes (of both signs) among them."""
    from hasim.geometry.track import TrackOffsets
    from hasim.pilots.observation_pairs import frames, heading_pitch, on_track
    from hasim.pilots.observation_prep_kernel import frames_and_paths

    rng = np.random.default_rng(seed)
    m = 64
    P = rng.normal(0.0, 5e4, (3, m))
    V = rng.normal(0.0, 150.0, (3, m)) * scale
    V[2] *= vz
    V[:, :4] = 0.0  # standing still
    V[2, 4:12:2], V[2, 5:12:2] = 0.0, -0.0  # level, pitch +-0
    terms = {
        k: rng.normal(0.0, s, m)
        for k, s in (("course", 3.0), ("cross", 2e3), ("height", 300.0), ("slope", 0.1))
    }
    for x in terms.values():  # exact zeros of both signs
        r = rng.random(m)
        x[r < 0.2], x[r < 0.1] = -0.0, 0.0
    terms = {k: x[None] for k, x in terms.items()}
    trk = TrackOffsets(distance=np.abs(terms["cross"]), progress=np.zeros((1, m)), **terms)
    psi, theta = heading_pitch(V)
    want = (frames(psi, theta), *on_track(P, V, trk))
    got = frames_and_paths(
        P, V, psi, theta, *(terms[k].ravel() for k in terms), np.tan(terms["slope"].ravel())
    )
    for name, a, b in zip(("F", "foot", "vp", "rejoin", "t1", "u"), want, got, strict=True):
        np.testing.assert_array_equal(a, b, err_msg=name)
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), name  # signed zeros too
