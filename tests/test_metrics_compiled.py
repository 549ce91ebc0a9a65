"""The compiled per-step metrics agree with the numpy reference (hasim.sim.metrics_kernel).

Pairs in proximity against :func:`hasim.geometry.pruning.pairs_within` (cKDTree and
the exact cylinder test), the distance and height to the plan against
:func:`hasim.sim.metrics.polyline_offsets`, and whole runs: every field of the
metrics summary equal after 600 steps of 191 aircraft.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.geometry.pruning import pairs_within
from hasim.kernels import import_kernels
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.saa.base import SaaParams
from hasim.sim.engine import simulate
from hasim.sim.metrics import polyline_offsets
from hasim.sim.params import SimParams
from hasim.units import FT, NM

pytest.importorskip("numba")
K = import_kernels("hasim.sim.metrics_kernel")


@pytest.mark.parametrize("seed", range(5))
def test_pairs_within_equal_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w, n = 3, 300
    pos = np.stack([rng.uniform(-80e3, 80e3, (w, n)), rng.uniform(-80e3, 80e3, (w, n)),
                    rng.uniform(3e3, 6e3, (w, n))], -1)  # fmt: skip
    pos[0, 10] = pos[0, 11]  # coincident
    pos[1, 5, :2] = pos[1, 6, :2] + [2 * 5 * NM, 0.0]  # exactly on the D boundary
    pos[1, 5, 2] = pos[1, 6, 2]
    active = rng.random((w, n)) > 0.1
    d, h = 2 * 5 * NM, 2 * 1000 * FT
    ref = pairs_within(pos, active, d, h)
    out = K.pairs_within(pos, active, d, h)
    assert ref[0].size > 50
    for a, b in zip(ref, out, strict=True):
        np.testing.assert_array_equal(b, a)


small = st.integers(-20, 20).map(lambda k: 1852.0 * k)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(small, small, st.integers(-8, 8).map(lambda k: 152.4 * k)),
                min_size=2, max_size=12))  # fmt: skip
def test_pairs_within_hypothesis(rows: list[tuple[float, float, float]]) -> None:
    pos = np.asarray(rows, float)[None]
    active = np.ones(pos.shape[:2], bool)
    for d, h in ((5 * NM, 1000 * FT), (3704.0, 304.8)):  # boundaries on the integer grid
        ref = pairs_within(pos, active, d, h)
        out = K.pairs_within(pos, active, d, h)
        for a, b in zip(ref, out, strict=True):
            np.testing.assert_array_equal(b, a)


def test_track_distance_and_height_equal_the_reference() -> None:
    rng = np.random.default_rng(4)
    w, n, k = 2, 50, 5
    verts = rng.uniform(-50e3, 50e3, (w, n, k, 3))
    verts[..., 2] = rng.uniform(3e3, 9e3, (w, n, k))
    verts[0, :, 2] = verts[0, :, 1]  # repeated vertices: empty segments
    p = rng.uniform(-60e3, 60e3, (w, n, 3))
    p[1, :5, :2] = verts[1, :5, 2, :2]  # on a vertex: equal distances to two segments
    dist, _, height = polyline_offsets(p, verts)
    kd, kh = np.empty((w, n)), np.empty((w, n))
    for i, j in np.ndindex(w, n):
        kd[i, j], z_foot = K.foot_distance_height(p[i, j, 0], p[i, j, 1], verts[i, j])
        kh[i, j] = p[i, j, 2] - z_foot
    np.testing.assert_array_equal(kd, dist)
    np.testing.assert_array_equal(kh, height)


def test_engine_metrics_equal_for_600_steps() -> None:
    from test_saa_compiled import _crowd

    state, plan = _crowd(191, 11, 4)
    saa = SaaParams(resolver="mvp", lookahead_s=300.0, r_h_m=5 * NM, r_v_m=1000 * FT)
    params = SimParams(duration_s=600.0, saa=saa, saa_equipped="all")
    pilots = PilotSet((Level0(),), np.zeros((1, 191), np.int64))
    ref = simulate(state, plan, params, pilots, np.random.default_rng(0)).metrics
    fast = dataclasses.replace(params, kernels="compiled")
    out = simulate(state, plan, fast, pilots, np.random.default_rng(0)).metrics
    assert ref.los_events.sum() > 0 and ref.pair_w.size > 0
    for f in dataclasses.fields(ref):
        np.testing.assert_array_equal(getattr(out, f.name), getattr(ref, f.name), f.name)


def test_pairs_within_more_pairs_than_the_first_buffer() -> None:
    """300 coincident aircraft: 44850 pairs, past the first buffer (8 per aircraft)."""
    pos = np.zeros((1, 300, 3))
    active = np.ones((1, 300), bool)
    ref = pairs_within(pos, active, 1.0, 1.0)
    out = K.pairs_within(pos, active, 1.0, 1.0)
    assert out[0].size == 300 * 299 // 2
    for a, b in zip(ref, out, strict=True):
        np.testing.assert_array_equal(b, a)


def test_fold_aircraft_equals_the_reference_update() -> None:
    """One metrics step on both paths from the same state: distance flown, time active,
    deviation integrals; inactive aircraft (``prev.active`` false) are not counted."""
    from hasim.sim.metrics import MetricsAccumulator
    from test_saa_compiled import _crowd

    state, plan = _crowd(300, 5, 3)
    rng = np.random.default_rng(8)
    prev = dataclasses.replace(state, active=rng.random(state.active.shape) > 0.2)
    moved = dataclasses.replace(state, pos=state.pos + rng.normal(0, 150.0, state.pos.shape))
    accs = []
    for k in ("numpy", "compiled"):
        acc = MetricsAccumulator(prev, plan, SimParams(kernels=k))  # type: ignore[arg-type]
        for _ in range(2):
            acc.update(prev, moved, np.zeros(state.active.shape, np.int64),
                       np.zeros(state.active.shape, bool), 1.0)  # fmt: skip
        accs.append(acc)
    for name in ("flown", "active_time", "dev_sum", "vdev_sum"):
        a, b = getattr(accs[0], name), getattr(accs[1], name)
        assert a.tobytes() == b.tobytes(), name
    assert (accs[0].flown[~prev.active] == 0).all() and (accs[0].flown[prev.active] > 0).all()


def test_fold_pairs_equals_the_reference_over_several_instants() -> None:
    """Large worlds' pair metrics on both paths over instants where pairs enter, stay
    in and leave LoS and NMAC, in two worlds with UAS (every pair type): the same
    events by type, time in LoS, pair table, and aircraft in LoS, bit for bit."""
    from hasim.sim.metrics import MetricsAccumulator
    from test_saa_compiled import _crowd

    state, plan = _crowd(240, 9, 4)
    rng = np.random.default_rng(2)
    pos = state.pos[0] * np.array([0.02, 0.02, 1.0]) + np.array([0.0, 0.0, -2000.0])  # crowded
    pos[:, 2] = rng.uniform(3000.0, 3600.0, pos.shape[0])

    def stack(a: np.ndarray) -> np.ndarray:
        return np.stack([a, a[::-1]])  # world 1: the slots reversed

    kind = stack(state.kind[0])
    base = dataclasses.replace(
        state, pos=stack(pos), vel=stack(state.vel[0]), kind=kind,
        active=stack(rng.random(pos.shape[0]) > 0.1), speed=stack(state.speed[0]),
        psi=stack(state.psi[0]), theta=stack(state.theta[0]), psi_cmd=stack(state.psi_cmd[0]),
        theta_cmd=stack(state.theta_cmd[0]), vel_cmd=stack(state.vel_cmd[0]),
        wp_index=stack(state.wp_index[0]), level=stack(state.level[0]),
    )  # fmt: skip
    plan2 = dataclasses.replace(
        plan, start=stack(plan.start[0]), waypoints=stack(plan.waypoints[0]),
        n_waypoints=stack(plan.n_waypoints[0]),
    )  # fmt: skip
    accs = [
        MetricsAccumulator(base, plan2, SimParams(kernels=k))  # type: ignore[arg-type]
        for k in ("numpy", "compiled")
    ]
    for t in range(6):
        now = dataclasses.replace(base, pos=base.pos + rng.normal(0, 300.0, base.pos.shape))
        for acc in accs:
            acc.update_pairs(now, 1.0 + 0.1 * t)
    a, b = accs
    assert a.los_events.sum() > 50 and a.nmac_events.sum() > 5 and (a.los_events[:, 1] > 0).all()
    for name in ("los_events", "nmac_events", "time_in_los", "prev_los", "prev_nmac", "in_los"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    for name in ("keys", "min_h", "min_v", "los", "nmac"):
        assert getattr(a.sparse, name).tobytes() == getattr(b.sparse, name).tobytes(), name
