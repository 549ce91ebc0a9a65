"""The compiled apply_actions (hasim.pilots.actions_kernel) gives numpy's bits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.pilots.actions import (
    DOWN,
    LEFT,
    N_ACTIONS,
    PITCH_STEP_RAD,
    RIGHT,
    STRAIGHT,
    TURN_RAD,
    UP,
    apply_actions,
)

pytest.importorskip("numba")

_EDGES = [math.pi, -math.pi, 0.0, -0.0, math.pi - TURN_RAD, -math.pi + TURN_RAD, 3.0, -3.0,
          math.nextafter(math.pi, 0.0), math.nextafter(-math.pi, 0.0), 7.0, -9.5]  # fmt: skip


def _both(psi: np.ndarray, th: np.ndarray, act: np.ndarray, mask: np.ndarray, mp: float) -> None:
    from hasim.pilots.actions_kernel import apply_actions as compiled

    ref = apply_actions(psi, th, act, mask, mp)
    out = compiled(psi, th, act, mask, mp)
    for a, b in zip(ref, out, strict=True):
        assert a.tobytes() == b.tobytes()  # signed zeros too


def test_worked_actions() -> None:
    """Right from 170 deg wraps to -145 deg; up twice is clipped at the pitch limit;
    the masked-out pilot keeps its commands."""
    psi = np.radians([[170.0, 10.0, 0.0]])
    th = np.array([[PITCH_STEP_RAD, 0.0, -0.05]])
    act = np.array([[RIGHT, UP, LEFT]], np.int8)
    new_psi, new_th = apply_actions(psi, th, act, np.array([[True, True, False]]))
    np.testing.assert_allclose(np.degrees(new_psi), [[-145.0, 10.0, 0.0]])
    np.testing.assert_allclose(new_th, [[PITCH_STEP_RAD, PITCH_STEP_RAD, -0.05]])
    _both(psi, th, act, np.array([[True, True, False]]), PITCH_STEP_RAD)


def test_edges_and_every_action() -> None:
    rng = np.random.default_rng(4)
    n = len(_EDGES) * N_ACTIONS
    psi = np.tile(np.array(_EDGES), N_ACTIONS)[None].repeat(2, 0)
    th = rng.choice([-PITCH_STEP_RAD, 0.0, -0.0, PITCH_STEP_RAD, 0.3], (2, n))
    act = np.repeat(np.array([LEFT, STRAIGHT, RIGHT, UP, DOWN], np.int8), len(_EDGES))
    mask = rng.random((2, n)) < 0.8
    for mp in (PITCH_STEP_RAD, 0.25):
        _both(psi, th, np.broadcast_to(act, (2, n)).copy(), mask, mp)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-20.0, 20.0), st.floats(-0.5, 0.5), st.integers(0, N_ACTIONS - 1),
            st.booleans(),
        ),
        min_size=1, max_size=30,
    ),
)  # fmt: skip
def test_hypothesis(rows: list[tuple[float, float, int, bool]]) -> None:
    psi, th, act, mask = (np.array([list(c)]) for c in zip(*rows, strict=True))
    _both(psi.astype(float), th.astype(float), act.astype(np.int8), mask.astype(bool), 0.2)
