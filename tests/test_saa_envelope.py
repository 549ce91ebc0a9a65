"""The envelope step after a resolver (hasim.saa.envelope, DESIGN 5)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.saa.base import to_sphere_space
from hasim.saa.envelope import Envelope, _conflict, _grid, clip_to_envelope, feasible_command
from hasim.units import FPM, KT

K = 20.0  # z scale of sphere space
R = 12000.0
T = 120.0


def _env(m: int) -> Envelope:
    return Envelope(
        np.full(m, 200 * KT), np.full(m, 360 * KT), np.full(m, -3000 * FPM), np.full(m, 3000 * FPM)
    )


def _inside(v: np.ndarray, env: Envelope) -> bool:
    s = np.linalg.norm(v, axis=-1)
    return bool(
        np.all(s >= env.speed_min - 1e-9)
        and np.all(s <= env.speed_max + 1e-9)
        and np.all(v[:, 2] >= env.vz_min - 1e-9)
        and np.all(v[:, 2] <= env.vz_max + 1e-9)
    )


coord = st.floats(-60000, 60000, allow_nan=False)
vel = st.floats(-300, 300, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(vel, vel, st.floats(-30, 30)), min_size=1, max_size=5))
def test_clip_stays_in_envelope_and_keeps_heading(rows: list[tuple[float, float, float]]) -> None:
    v = np.array(rows, dtype=float)
    env = _env(len(rows))
    out = clip_to_envelope(v, env)
    assert np.all(np.isfinite(out)) and _inside(out, env)
    h = np.hypot(v[:, 0], v[:, 1]) > 1e-6
    cross = out[:, 0] * v[:, 1] - out[:, 1] * v[:, 0]
    assert np.allclose(cross[h], 0.0, atol=1e-6 * np.abs(v[h]).sum(axis=1).max(initial=1.0))


@settings(max_examples=150, deadline=None)
@given(coord, coord, st.floats(-3000, 3000), vel, vel, st.floats(-20, 20), vel, vel)
def test_feasible_command_flyable_and_clear_when_possible(
    rx: float, ry: float, rz: float, ix: float, iy: float, iz: float, ux: float, uy: float
) -> None:
    r = to_sphere_space(np.array([[rx, ry, rz]]), K)
    v_int = to_sphere_space(np.array([[ix, iy, iz]]), K)
    v_ideal = np.array([[ux, uy, 0.0]]) * 3.0  # often far outside the envelope
    env = _env(1)
    out = feasible_command(v_ideal, r, v_int, K, R, T, env)
    assert np.all(np.isfinite(out)) and _inside(out, env)
    conflict, _, _ = _conflict(r, to_sphere_space(out, K), v_int, R, T)
    # whenever some grid command clears the conflict, the chosen one does

    cand = _grid(env, clip_to_envelope(v_ideal, env), np.deg2rad(5.0), 3)
    c_conf, _, _ = _conflict(r[:, None], to_sphere_space(cand, K), v_int[:, None], R, T)
    if not np.all(c_conf):
        assert not conflict[0]


def test_clipped_command_kept_when_it_clears() -> None:
    """A resolver answer that is flyable and clears is flown unchanged."""
    r = np.array([[50000.0, 0.0, 0.0]])
    v_int = np.array([[-150.0, 0.0, 0.0]])
    v_ideal = np.array([[150.0, 60.0, 0.0]])  # 161 m/s (313 kt): inside the envelope
    out = feasible_command(v_ideal, r, v_int, K, R, T, _env(1))
    np.testing.assert_array_equal(out, v_ideal)


def test_speed_up_beyond_envelope_becomes_a_turn() -> None:
    """Faster intruder from behind: SAA1-like speed-up is infeasible, a turn clears it."""
    r = np.array([[-14000.0, 0.0, 0.0]])  # intruder behind
    v_int = np.array([[450 * KT, 0.0, 0.0]])
    v_ideal = np.array([[440 * KT, 20.0, 0.0]])  # needs 440 kt: outside the envelope
    out = feasible_command(v_ideal, r, v_int, K, R, T, _env(1))
    conflict, _, _ = _conflict(r, to_sphere_space(out, K), v_int, R, T)
    assert not conflict[0]
    assert np.linalg.norm(out) <= 360 * KT + 1e-9


def test_stacked_envelope_takes_the_same_rows() -> None:
    """An envelope built from one (4, W, N) array takes the rows the four-array one
    takes (index arrays and (w, i) tuples), keeps them stacked for the kernels, and
    the compiled path reads that array without a copy."""
    from hasim.saa.compiled import _bounds

    rng = np.random.default_rng(5)
    b = rng.uniform(-20.0, 250.0, (4, 3, 7))
    stacked, plain = Envelope.of_bounds(b), Envelope(b[0].copy(), b[1].copy(), b[2], b[3])
    for rows in ((np.array([0, 2, 2]), np.array([6, 0, 3])), np.array([1, 0])):
        a, c = stacked.take(rows), plain.take(rows)
        for f in ("speed_min", "speed_max", "vz_min", "vz_max"):
            assert np.array_equal(getattr(a, f), getattr(c, f))
        assert a.stacked is not None and c.stacked is None
        assert _bounds(a) is a.stacked and np.array_equal(_bounds(c), a.stacked)
