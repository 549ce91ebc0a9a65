"""Pair pruning (hasim.geometry.pruning): pruned paths equal the all-pairs reference exactly."""

from __future__ import annotations

from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hasim.geometry.pruning as pruning
from hasim.geometry.cylinder import LOS_H_M, LOS_V_M, NMAC_H_M, NMAC_V_M, conflict_within, los
from hasim.geometry.pruning import (
    all_pairs,
    candidate_pairs,
    conflict_pairs,
    pairs_within,
    pairs_within_radius,
)
from hasim.kernels import kernels_available
from hasim.types import BoolArray, FloatArray
from hasim.units import FPM, FT, KM, KT, NM


def traffic(
    seed: int, w: int, n: int, inactive: float = 0.0
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Uniform traffic in a 600 km x 300 km x 45000 ft box; 150-550 kt, any heading,
    20% climbing or descending at up to 3000 ft/min."""
    rng = np.random.default_rng(seed)
    pos = np.stack(
        [
            rng.uniform(0.0, 600 * KM, (w, n)),
            rng.uniform(0.0, 300 * KM, (w, n)),
            rng.uniform(0.0, 45000 * FT, (w, n)),
        ],
        axis=-1,
    )
    speed = rng.uniform(150.0, 550.0, (w, n)) * KT
    hdg = rng.uniform(-np.pi, np.pi, (w, n))
    vz = np.where(rng.random((w, n)) < 0.2, rng.uniform(-3000, 3000, (w, n)) * FPM, 0.0)
    vel = np.stack([speed * np.sin(hdg), speed * np.cos(hdg), vz], axis=-1)
    active = rng.random((w, n)) >= inactive
    return pos, vel, active


def _brute_conflicts(
    pos: FloatArray, vel: FloatArray, active: BoolArray, d: float, h: float, t: float
) -> tuple[np.ndarray, ...]:
    w, i, j = all_pairs(active)
    c, t_in, _ = conflict_within(pos[w, j] - pos[w, i], vel[w, j] - vel[w, i], d, h, t)
    return w[c], i[c], j[c], t_in[c]


def _as_set(w: np.ndarray, i: np.ndarray, j: np.ndarray) -> set[tuple[int, int, int]]:
    return set(zip(w.tolist(), i.tolist(), j.tolist(), strict=True))


def _assert_sorted_unique(w: np.ndarray, i: np.ndarray, j: np.ndarray) -> None:
    assert w.dtype == np.int64 and i.dtype == np.int64 and j.dtype == np.int64
    assert (i < j).all()
    key = np.stack([w, i, j], axis=1)
    assert len(key) == 0 or (np.diff(np.lexsort((j, i, w))) == 1).all()
    assert len(_as_set(w, i, j)) == len(w)


@pytest.mark.parametrize(("w", "inactive"), [(1, 0.0), (3, 0.1)])
@pytest.mark.parametrize("lookahead", [300.0, 120.0])
def test_pruned_conflicts_equal_all_pairs_2000(w: int, inactive: float, lookahead: float) -> None:
    """2000 aircraft per world: pruned == all-pairs (same arrays), candidates a superset."""
    pos, vel, active = traffic(7 + w, w, 2000, inactive)
    pruned = conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead, method="pruned")
    full = conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead, method="all")
    assert pruned[0].size > 100 * w  # hundreds of conflicts per world: a real comparison
    for a, b in zip(pruned, full, strict=True):
        assert np.array_equal(a, b)
    _assert_sorted_unique(*pruned[:3])
    assert np.array_equal(
        conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead)[0], pruned[0]
    )
    cand = candidate_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead)
    _assert_sorted_unique(*cand)
    assert _as_set(*pruned[:3]) <= _as_set(*cand)
    assert cand[0].size < 0.01 * w * 2000 * 1999 / 2  # the pruning prunes
    assert active[cand[0], cand[1]].all() and active[cand[0], cand[2]].all()


def test_pruned_conflicts_match_independent_reference() -> None:
    """The blocked all-pairs path equals a plain all_pairs + conflict_within reference."""
    pos, vel, active = traffic(3, 2, 300, 0.2)
    ref = _brute_conflicts(pos, vel, active, LOS_H_M, LOS_V_M, 300.0)
    for method in ("all", "pruned"):
        got = conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, 300.0, method=method)
        for a, b in zip(got, ref, strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("w", [1, 3])
def test_pairs_within_equals_brute_force(w: int) -> None:
    """LoS and NMAC proximity now: cKDTree path == all pairs + exact test."""
    pos, _, active = traffic(11 + w, w, 2000, 0.1 if w > 1 else 0.0)
    bw, bi, bj = all_pairs(active)
    r = pos[bw, bj] - pos[bw, bi]
    near = los(r, 20 * NM, 3000 * FT)  # superset of the tested volumes: filter once
    bw, bi, bj, r = bw[near], bi[near], bj[near], r[near]
    for d, h in ((LOS_H_M, LOS_V_M), (NMAC_H_M, NMAC_V_M), (20 * NM, 3000 * FT)):
        got = pairs_within(pos, active, d, h)
        keep = los(r, d, h)
        for a, b in zip(got, (bw[keep], bi[keep], bj[keep]), strict=True):
            assert np.array_equal(a, b)
    assert pairs_within(pos, active, LOS_H_M, LOS_V_M)[0].size > 10 * w
    radius = 30 * KM
    got = pairs_within_radius(pos, active, radius)
    bw, bi, bj = all_pairs(active)
    r = pos[bw, bj] - pos[bw, bi]
    keep = r[:, 0] ** 2 + r[:, 1] ** 2 + r[:, 2] ** 2 < radius * radius
    assert keep.sum() > 100
    for a, b in zip(got, (bw[keep], bi[keep], bj[keep]), strict=True):
        assert np.array_equal(a, b)


def test_small_and_degenerate_inputs() -> None:
    pos = np.zeros((2, 3, 3))
    vel = np.zeros((2, 3, 3))
    none = np.zeros((2, 3), bool)
    for out in (
        candidate_pairs(pos, vel, none, LOS_H_M, LOS_V_M, 300.0),
        conflict_pairs(pos, vel, none, LOS_H_M, LOS_V_M, 300.0, method="pruned")[:3],
        all_pairs(none),
    ):
        assert all(a.size == 0 and a.dtype == np.int64 for a in out)
    one = none.copy()
    one[1, 2] = True
    assert candidate_pairs(pos, vel, one, LOS_H_M, LOS_V_M, 300.0)[0].size == 0
    # Identical aircraft (all bounds tie) in two worlds; world 0 has one inactive.
    act = np.ones((2, 3), bool)
    act[0, 1] = False
    w, i, j = candidate_pairs(pos, vel, act, LOS_H_M, LOS_V_M, 0.0)
    assert (w.tolist(), i.tolist(), j.tolist()) == ([0, 1, 1, 1], [0, 0, 0, 1], [2, 1, 2, 2])
    w, i, j, t = conflict_pairs(pos, vel, act, LOS_H_M, LOS_V_M, 0.0, method="pruned")
    assert w.tolist() == [0, 1, 1, 1] and (t == 0.0).all()
    with pytest.raises(ValueError):
        candidate_pairs(pos, vel, act, -1.0, LOS_V_M, 10.0)
    with pytest.raises(ValueError):
        conflict_pairs(pos, vel, act, LOS_H_M, LOS_V_M, 10.0, method="grid")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        pairs_within(pos[0], act, LOS_H_M, LOS_V_M)


LATTICE = st.integers(-6, 6).map(lambda k: k * 0.5 * LOS_H_M)  # ties at exactly D/2 steps
COORD = st.one_of(LATTICE, st.floats(-4e4, 4e4, allow_nan=False))
ZCOORD = st.one_of(st.integers(-4, 4).map(lambda k: k * 0.5 * LOS_V_M), st.floats(-2e3, 2e3))
VCOMP = st.one_of(st.just(0.0), st.floats(-300.0, 300.0, allow_nan=False))


@st.composite
def tiny_worlds(draw: st.DrawFn) -> tuple[FloatArray, FloatArray, BoolArray]:
    w = draw(st.integers(1, 3))
    n = draw(st.integers(2, 9))
    xyz = st.tuples(COORD, COORD, ZCOORD)
    pos = np.array(draw(st.lists(xyz, min_size=w * n, max_size=w * n))).reshape(w, n, 3)
    vxyz = st.tuples(VCOMP, VCOMP, st.one_of(st.just(0.0), st.floats(-20.0, 20.0)))
    vel = np.array(draw(st.lists(vxyz, min_size=w * n, max_size=w * n))).reshape(w, n, 3)
    active = np.array(draw(st.lists(st.booleans(), min_size=w * n, max_size=w * n)))
    return pos, vel, active.reshape(w, n)


@settings(max_examples=200, deadline=None)
@given(tiny_worlds(), st.sampled_from([0.0, 30.0, 120.0, 300.0]))
def test_tiny_worlds_pruned_equals_all(
    state: tuple[FloatArray, FloatArray, BoolArray], lookahead: float
) -> None:
    """Random tiny worlds (with lattice ties): every path equals the brute-force reference."""
    pos, vel, active = state
    ref = _brute_conflicts(pos, vel, active, LOS_H_M, LOS_V_M, lookahead)
    cand = candidate_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead)
    _assert_sorted_unique(*cand)
    assert _as_set(*ref[:3]) <= _as_set(*cand)
    for method in ("pruned", "all"):
        got = conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead, method=method)
        for a, b in zip(got, ref, strict=True):
            assert np.array_equal(a, b)
    bw, bi, bj = all_pairs(active)
    keep = los(pos[bw, bj] - pos[bw, bi])
    with mock.patch.object(pruning, "AUTO_ALL_PAIRS_MAX_N", 0):  # force the cKDTree paths
        got_w = pairs_within(pos, active, LOS_H_M, LOS_V_M)
        got_r = pairs_within_radius(pos, active, LOS_H_M)
    for a, b in zip(got_w, (bw[keep], bi[keep], bj[keep]), strict=True):
        assert np.array_equal(a, b)
    r = pos[bw, bj] - pos[bw, bi]
    keep = np.einsum("pk,pk->p", r, r) < LOS_H_M**2
    for a, b in zip(got_r, (bw[keep], bi[keep], bj[keep]), strict=True):
        assert np.array_equal(a, b)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.one_of(st.integers(-3, 3).map(float), st.floats(-10, 10)), min_size=1, max_size=40)
)
def test_dense_rank_preserves_order_with_ties(xs: list[float]) -> None:
    """The sweep's integer keys: rank[a] <= rank[b] exactly when x[a] <= x[b] (ties included)."""
    x = np.array(xs)
    rank = pruning._dense_rank(x)
    assert np.array_equal(rank[:, None] <= rank[None, :], x[:, None] <= x[None, :])


def test_outlier_boxes_and_spread_out_worlds() -> None:
    """A few huge swept boxes over many small ones (grid coarsening) and far-apart worlds."""
    pos, vel, active = traffic(21, 2, 600)
    vel[0, :5] = np.array([3000.0, 2000.0, 0.0])  # 5 very fast aircraft cross the whole box
    vel[1, :3, 2] = 200.0
    pos[1] += np.array([1e6, -2e6, 0.0])  # world 1 elsewhere: worlds must still not mix
    for lookahead in (0.0, 300.0):
        pruned = conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead, method="pruned")
        full = conflict_pairs(pos, vel, active, LOS_H_M, LOS_V_M, lookahead, method="all")
        for a, b in zip(pruned, full, strict=True):
            assert np.array_equal(a, b)
    assert (pruned[1][pruned[0] == 0] < 5).any()  # the fast aircraft do conflict


def test_grid_coarsens_when_a_box_spans_everything() -> None:
    """1000 unit boxes and one box over the whole area: listings stay O(M), cover each box."""
    rng = np.random.default_rng(2)
    lo = rng.uniform(0.0, 1000.0, (1001, 2))
    hi = lo + 1.0
    lo[0], hi[0] = 0.0, 1001.0
    length = np.mean(hi - lo, axis=0)
    box, cell_b, cell_c, first_b, first_c, n_b, n_c = pruning._grid(lo, hi, length, 1)
    assert box.size <= 16 * 1001 + 4096 and n_b * n_c > 1
    assert np.array_equal(np.unique(box), np.arange(1001))
    assert (cell_b >= first_b[box]).all() and (cell_c >= first_c[box]).all()
    assert (box == 0).sum() == n_b * n_c  # the big box is listed in every cell
    assert np.bincount(box)[1:].max() <= 4  # unit boxes touch at most 2 x 2 coarse cells
    assert pruning._cells(lo[:, 0], hi[:, 0], float(length[0]))[2] > n_b  # it was coarsened


needs_numba = pytest.mark.skipif(not kernels_available(), reason="numba not installed")


def _same_candidates(pos: FloatArray, vel: FloatArray, active: BoolArray, *dht: float) -> int:
    from hasim.geometry.pruning_kernel import candidate_pairs as compiled

    ref = candidate_pairs(pos, vel, active, *dht)
    got = compiled(pos, vel, active, *dht)
    for a, b in zip(ref, got, strict=True):
        assert a.dtype == b.dtype == np.int64 and np.array_equal(a, b)
    return int(ref[0].size)


@needs_numba
@settings(max_examples=200, deadline=None)
@given(tiny_worlds(), st.sampled_from([0.0, 30.0, 120.0, 300.0]))
def test_compiled_candidates_equal_the_reference_on_tiny_worlds(
    state: tuple[FloatArray, FloatArray, BoolArray], lookahead: float
) -> None:
    """The kernel's candidate pairs are the reference's, ties on the box bounds included."""
    _same_candidates(*state, LOS_H_M, LOS_V_M, lookahead)


@needs_numba
def test_compiled_candidates_equal_the_reference_on_crowded_and_odd_traffic() -> None:
    """Crowded boxes (the observation's window and horizon reaches), inactive aircraft,
    outliers, far-apart worlds, all-tied and empty worlds: the same arrays."""
    pos, vel, active = traffic(21, 3, 2000, inactive=0.1)
    vel[0, :5] = np.array([3000.0, 2000.0, 0.0])
    pos[2] += np.array([1e6, -2e6, 0.0])
    assert _same_candidates(pos, vel, active, LOS_H_M, LOS_V_M, 20.0) > 100
    assert _same_candidates(pos, vel, active, 10 * NM, 10 * NM, 0.0) > 1000
    assert _same_candidates(pos, vel, active, LOS_H_M, LOS_V_M, 300.0) > 1000
    act = np.ones((3, 4), bool)
    act[1] = False
    act[2, 1:] = False
    assert _same_candidates(np.zeros((3, 4, 3)), np.zeros((3, 4, 3)), act, 1.0, 1.0, 5.0) == 6
    # 300 boxes on one point: 44850 pairs, past the sweep's first buffer (8 x 300)
    pile = np.zeros((1, 300, 3))
    assert _same_candidates(pile, pile, np.ones((1, 300), bool), 1.0, 1.0, 5.0) == 44850
