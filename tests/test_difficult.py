"""The "difficult to resolve" oracle (issue 5; docs/difficult.md).

Under test: :mod:`hasim.studies.encounters.difficult` and its search.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from conftest import make_plan, make_state
from hasim.dynamics.integrate import step_dynamics
from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.pilots.actions import N_ACTIONS, STRAIGHT, apply_actions
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.level0 import Level0
from hasim.pilots.observation import ObservationParams, observe
from hasim.scenarios.encounters import EncounterSet, generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.studies.encounters import difficult as D
from hasim.studies.encounters import search as S
from hasim.studies.encounters.difficult import (
    ESCAPE,
    HOPELESS,
    LOS_FIRST,
    NO_LOS,
    UNDECIDED,
    SearchParams,
    label_difficult,
)
from hasim.types import Int8Array
from hasim.units import FT, KT, NM, deg_to_rad, nm_to_m

R_H, R_V = 5.0 * NM, 1000.0 * FT
DYN = DynamicsParams()
ALT = 20000.0 * FT


class Scripted:
    """Plays per-world joint action sequences from per-world start times, then straight."""

    name = "scripted"

    def __init__(self, t_start: np.ndarray, seq: np.ndarray) -> None:
        self.t_start, self.seq = t_start, seq  # (W,) s (NaN: never), (W, D, 2) actions

    def reset(self, state: AircraftState) -> None:
        """No memory."""

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """Action ``seq[w, (t - t_start) / 5]`` of each pilot, straight outside it (or -1)."""
        idx = np.round((ctx.state.t - self.t_start) / 5.0)
        ok = np.isfinite(idx) & (idx >= 0) & (idx < self.seq.shape[1])
        i = np.where(ok, idx, 0).astype(np.int64)
        a = self.seq[np.arange(i.size), i]
        a = np.where(ok[:, None] & (a >= 0), a, STRAIGHT)
        return a.astype(np.int8)


def _sim_los(
    e: EncounterSet | tuple[AircraftState, FlightPlan], policy: object, t: float
) -> np.ndarray:
    state, plan = (e.state, e.plan) if isinstance(e, EncounterSet) else e
    ps = PilotSet((policy,), np.zeros((state.n_worlds, 2), np.int64))  # type: ignore[arg-type]
    res = simulate(
        state, plan, SimParams(duration_s=t, saa_equipped="none"), ps, np.random.default_rng(0)
    )
    return np.asarray(res.metrics.los_events.sum(axis=1) > 0)


def _head_on(
    speed_kt: float, range_nm: float, dz_ft: float = 0.0
) -> tuple[AircraftState, FlightPlan]:
    """Aircraft 0 at the origin flying east, aircraft 1 ``range_nm`` east flying west."""
    r = nm_to_m(range_nm)
    s = make_state(
        [[0.0, 0.0, ALT], [r, 0.0, ALT + dz_ft * FT]],
        [speed_kt * KT, speed_kt * KT],
        [deg_to_rad(90.0), deg_to_rad(-90.0)],
    )
    far = 200.0 * NM
    return s, make_plan(s, [[[far, 0.0, ALT]], [[r - far, 0.0, ALT + dz_ft * FT]]])


@pytest.fixture(scope="module")
def enc() -> EncounterSet:
    return generate_encounters(400, np.random.default_rng(77))


@pytest.fixture(scope="module")
def labels(enc: EncounterSet) -> dict[float, D.DifficultResult]:
    return {h: label_difficult(enc.state, enc.plan, h) for h in (5.0, 7.5, 10.0)}


# --- hand-built encounters --------------------------------------------------------------


def test_slow_head_on_is_resolvable_and_the_escape_replays() -> None:
    s, p = _head_on(250.0, 20.0)  # 500 kt closure, detection ~20 s before the LoS
    r = label_difficult(s, p, 10.0)
    assert r.reason[0] == ESCAPE and not r.difficult[0]
    # detection at a decision instant, and not at the one before (straight flight)
    t = float(r.t_detect_s[0])
    assert t % 5.0 == 0.0 and t > 0.0
    closing = 2 * 250.0 * KT
    rng_at = nm_to_m(20.0) - closing * t
    assert rng_at - R_H <= 20.0 * closing + 1e-6  # LoS predicted within the 20 s window
    assert rng_at + 5.0 * closing - R_H > 20.0 * closing  # not yet 5 s earlier
    seq = r.escape[:, : r.depth[0] + 1]
    assert _sim_los((s, p), Level0(), 300.0)[0]  # straight flight loses separation
    assert not _sim_los((s, p), Scripted(r.t_detect_s, seq), 300.0)[0]  # the escape does not


def test_fast_head_on_detected_at_six_nm_is_hopeless() -> None:
    s, p = _head_on(550.0, 5.95)  # 1100 kt closure: LoS 1.7 s after detection at t = 0
    r = label_difficult(s, p, 6.0)
    assert r.t_detect_s[0] == 0.0
    assert r.reason[0] == HOPELESS and r.difficult[0]


def test_starting_in_los_and_los_before_detection_are_difficult() -> None:
    s, p = _head_on(300.0, 4.0)
    r = label_difficult(s, p, 10.0)
    assert r.reason[0] == LOS_FIRST and r.difficult[0] and np.isnan(r.t_detect_s[0])
    # 5 nm horizon, same altitude: the sphere can only contain the intruder in LoS
    s, p = _head_on(300.0, 20.0)
    r5 = label_difficult(s, p, 5.0)
    assert r5.reason[0] == LOS_FIRST and r5.difficult[0]
    assert label_difficult(s, p, 10.0).reason[0] == ESCAPE


def test_no_conflict_is_not_difficult() -> None:
    s, p = _head_on(300.0, 20.0, dz_ft=3000.0)  # 3000 ft apart: never a LoS
    r = label_difficult(s, p, 10.0)
    assert r.reason[0] == NO_LOS and not r.difficult[0]


def test_bad_input() -> None:
    s, p = _head_on(300.0, 20.0)
    three = make_state([[0, 0, ALT], [1e4, 0, ALT], [2e4, 0, ALT]], [150.0] * 3, [0.0] * 3)
    with pytest.raises(ValueError, match="2 active manned"):
        label_difficult(three, make_plan(three, [[[0, 9e4, ALT]]] * 3), 10.0)
    bad = s.replace(psi_cmd=s.psi + deg_to_rad(170.0))
    with pytest.raises(ValueError, match="135 deg"):
        label_difficult(bad, p, 10.0)


# --- properties on random encounters ---------------------------------------------------


def test_difficult_implies_level0_los(
    enc: EncounterSet, labels: dict[float, D.DifficultResult]
) -> None:
    los0 = _sim_los(enc, Level0(), 400.0)
    assert los0.mean() > 0.95  # the generator builds conflicts
    for h, r in labels.items():
        assert not np.any(r.difficult & ~los0), h  # difficult => LoS for any policy
        assert r.difficult.mean() <= los0.mean()
        assert not np.any(r.reason == UNDECIDED)


def test_larger_horizon_never_more_difficult(labels: dict[float, D.DifficultResult]) -> None:
    d5, d75, d10 = (labels[h] for h in (5.0, 7.5, 10.0))
    assert not np.any(d10.difficult & ~d75.difficult)
    assert not np.any(d75.difficult & ~d5.difficult)
    t = [np.where(np.isnan(r.t_detect_s), np.inf, r.t_detect_s) for r in (d10, d75, d5)]
    assert np.all(t[0] <= t[1]) and np.all(t[1] <= t[2])
    # the share is largest at 5 nm and not trivial there
    assert d5.difficult.mean() > 0.5 > d75.difficult.mean() >= d10.difficult.mean()


def test_escapes_replay_in_the_simulator(
    enc: EncounterSet, labels: dict[float, D.DifficultResult]
) -> None:
    for h in (5.0, 7.5):
        r = labels[h]
        esc = r.reason == ESCAPE
        assert esc.sum() > 20
        los = _sim_los(enc, Scripted(r.t_detect_s, r.escape), 400.0)
        assert not np.any(los & esc), h


def test_deterministic(enc: EncounterSet, labels: dict[float, D.DifficultResult]) -> None:
    r = label_difficult(enc.state, enc.plan, 7.5)
    for f in dataclasses.fields(r):
        np.testing.assert_array_equal(getattr(r, f.name), getattr(labels[7.5], f.name))


# --- brute force ------------------------------------------------------------------------


def _los_now(s: AircraftState) -> np.ndarray:
    d = s.pos[:, 1] - s.pos[:, 0]
    return np.asarray((np.hypot(d[:, 0], d[:, 1]) < R_H) & (np.abs(d[:, 2]) < R_V))


def _take(s: AircraftState, i: np.ndarray) -> AircraftState:
    return s.take_worlds(i)


def brute_force(
    state: AircraftState,
    plan: FlightPlan,
    horizon_nm: float,
    depth: int,
    t_end: float,
    responders: tuple[bool, bool] = (True, True),
    own_detection: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_detect, LoS first, an escape exists) by enumerating all 25^depth joint prefixes
    (then straight) with ``step_dynamics`` and ``observe``; LoS counted up to ``t_end``.

    A pilot that does not respond, or (``own_detection``) has not yet detected the other
    on the prefix's own path, flies straight whatever the prefix says: many prefixes
    collapse onto one, and an escape exists iff some prefix escapes."""
    obs = ObservationParams(horizon_m=nm_to_m(horizon_nm))
    resp = np.array(responders)
    w = state.n_worlds
    t_det, first = np.full(w, np.nan), np.zeros(w, bool)
    at = [None] * w
    s, todo = state, np.ones(w, bool)
    for k in range(round(t_end) + 1):
        first |= todo & _los_now(s)
        todo &= ~first
        if k % 5 == 0:
            sees = observe(s, plan, obs).status == 1
            det = todo & ((sees & resp).any(axis=1) if own_detection else sees.any(axis=1))
            for i in np.nonzero(det)[0]:
                t_det[i], at[i] = s.t, _take(s, np.array([i]))
            todo &= ~det
        s, _ = step_dynamics(s, 1.0, DYN)
    escape = todo.copy()  # never detected and no LoS up to t_end
    seqs = np.array(list(itertools.product(range(N_ACTIONS * N_ACTIONS), repeat=depth)))
    worlds = [i for i in range(w) if at[i] is not None]
    if not worlds:
        return t_det, first, escape
    reps = np.repeat(np.arange(len(worlds)), len(seqs))
    big = AircraftState(
        0.0,
        *(
            np.concatenate([getattr(at[i], f.name) for i in worlds])[reps]
            for f in dataclasses.fields(state)[1:]
            if f.name != "alert"  # (no DAA alerting here)
        ),
    )
    horizon = (t_end - t_det[worlds])[reps]
    joint = np.tile(seqs, (len(worlds), 1))
    alive = np.ones(reps.size, bool)
    big_plan = FlightPlan(*(np.concatenate([getattr(plan, f)[[i]] for i in worlds])[reps]
                            for f in ("start", "waypoints", "n_waypoints")))  # fmt: skip
    free = np.broadcast_to(resp, (reps.size, 2)).copy()
    if own_detection:
        free &= False
    for step in range(round(horizon.max())):
        if step % 5 == 0 and step // 5 < depth:
            if own_detection:
                free |= resp & (observe(big, big_plan, obs).status == 1)
            j = joint[:, step // 5]
            a = np.stack([j // N_ACTIONS, j % N_ACTIONS], axis=1).astype(np.int8)
            a = np.where(free, a, STRAIGHT).astype(np.int8)
            pc, tc = apply_actions(
                big.psi_cmd, big.theta_cmd, a, np.ones_like(a, bool), DYN.max_pitch_rad
            )
            big = big.replace(psi_cmd=pc, theta_cmd=tc)
        big, _ = step_dynamics(big, 1.0, DYN)
        alive &= ~(_los_now(big) & (step + 1 <= horizon + 1e-9))
        if not np.any(alive) and step >= 5 * depth:
            break
    for n, i in enumerate(worlds):
        escape[i] = alive[reps == n].any()
    return t_det, first, escape


@pytest.fixture(scope="module")
def hard_mix() -> tuple[EncounterSet, np.ndarray]:
    """30 encounters at 7.5 nm: hopeless ones, deep escapes, and random ones."""
    e = generate_encounters(2500, np.random.default_rng(11))
    r = label_difficult(e.state, e.plan, 7.5)
    hop = np.nonzero(r.reason == HOPELESS)[0][:10]
    deep = np.nonzero((r.reason == ESCAPE) & (r.depth >= 2))[0][:10]
    rest = np.setdiff1d(np.arange(e.state.n_worlds), np.concatenate([hop, deep]))[:10]
    assert hop.size >= 5 and deep.size >= 5
    return e, np.concatenate([hop, deep, rest])


def _subset(e: EncounterSet, i: np.ndarray) -> tuple[AircraftState, FlightPlan]:
    p = e.plan
    return _take(e.state, i), FlightPlan(p.start[i], p.waypoints[i], p.n_waypoints[i])


def test_agrees_with_brute_force(hard_mix: tuple[EncounterSet, np.ndarray]) -> None:
    e, idx = hard_mix
    s, p = _subset(e, idx)
    t_end = 300.0
    r = label_difficult(s, p, 7.5, search=SearchParams(max_depth=2, t_end_s=t_end))
    t_det, first, escape = brute_force(s, p, 7.5, 2, t_end)
    np.testing.assert_array_equal(r.t_detect_s, t_det)
    np.testing.assert_array_equal(r.reason == LOS_FIRST, first)
    np.testing.assert_array_equal(np.isin(r.reason, [ESCAPE, NO_LOS]), escape)
    # the unlimited oracle agrees where it decided within two decisions
    full = label_difficult(s, p, 7.5, search=SearchParams(t_end_s=t_end))
    assert np.all(full.difficult[r.difficult]) and not np.any(full.difficult[escape])


@pytest.mark.parametrize(("responders", "horizon_nm"), [((True, False), 10.0), ((True, True), 7.5)])
def test_per_pairing_label_agrees_with_brute_force(
    responders: tuple[bool, bool], horizon_nm: float
) -> None:
    """The per-pairing label (responders only, each from its own detection) against the
    enumeration of every prefix with the same gating, at two decisions."""
    e = generate_encounters(1200, np.random.default_rng(5))
    kw = {"responders": responders, "own_detection": True}
    r = label_difficult(e.state, e.plan, horizon_nm, **kw)
    hop = np.nonzero(r.reason == HOPELESS)[0][:8]
    first = np.nonzero(r.reason == LOS_FIRST)[0][:4]
    deep = np.nonzero((r.reason == ESCAPE) & (r.depth >= 1))[0][:8]
    idx = np.concatenate([hop, first, deep, np.arange(6)])
    assert hop.size + first.size >= 4 or responders == (True, True)
    s, p = _subset(e, idx)
    t_end = 300.0
    got = label_difficult(s, p, horizon_nm, search=SearchParams(max_depth=2, t_end_s=t_end), **kw)
    t_det, los_first, escape = brute_force(s, p, horizon_nm, 2, t_end, responders, True)
    np.testing.assert_array_equal(got.t_detect_s, t_det)
    np.testing.assert_array_equal(got.reason == LOS_FIRST, los_first)
    np.testing.assert_array_equal(np.isin(got.reason, [ESCAPE, NO_LOS]), escape)


def test_hopeless_survives_three_decisions_of_brute_force(
    hard_mix: tuple[EncounterSet, np.ndarray],
) -> None:
    e, idx = hard_mix
    s, p = _subset(e, idx[:4])
    r = label_difficult(s, p, 7.5)
    assert np.all(r.reason == HOPELESS)
    _, first, escape = brute_force(s, p, 7.5, 3, 300.0)
    assert not np.any(escape | first)


# --- the two lemmas of the search -------------------------------------------------------


def _random_nodes(n: int, seed: int) -> AircraftState:
    """States after random commands and a random time of flight (manned, level-ish)."""
    rng = np.random.default_rng(seed)
    e = generate_encounters(n, rng)
    s = e.state
    turns = rng.integers(-2, 3, s.psi.shape) * deg_to_rad(45.0)
    pitch = rng.integers(-1, 2, s.psi.shape) * DYN.max_pitch_rad
    s = s.replace(psi_cmd=s.psi + turns, theta_cmd=pitch)
    for _ in range(int(rng.integers(0, 60))):
        s, _ = step_dynamics(s, 1.0, DYN)
    return s


def test_deviation_and_altitude_bounds_hold_for_random_continuations() -> None:
    rng = np.random.default_rng(5)
    base = _random_nodes(400, 9)
    room = np.minimum(base.pos[..., 2] - DYN.floor_m, DYN.ceiling_m - base.pos[..., 2]).min(axis=1)
    base = _take(base, np.nonzero(room > 50.0 * 45.0)[0])  # no altitude-box clip in 40 s
    th_max = DYN.max_pitch_rad
    dhat = S.deviation_table(SearchParams(), DYN, th_max, 40)
    n_rep = 8
    reps = np.repeat(np.arange(base.n_worlds), n_rep)
    cont = _take(base, reps)
    hold = _take(base, reps)
    ext = {sgn: _take(base, reps) for sgn in (1, -1)}
    acts = rng.integers(0, N_ACTIONS, (reps.size, 2, 8)).astype(np.int8)
    worst_h, worst_z = 0.0, -np.inf
    for s in range(40):
        if s % 5 == 0:
            a = acts[:, :, s // 5]
            pc, tc = apply_actions(cont.psi_cmd, cont.theta_cmd, a, np.ones_like(a, bool), th_max)
            cont = cont.replace(psi_cmd=pc, theta_cmd=tc)
            for sgn, x in ext.items():
                up = np.full(a.shape, 3 if sgn > 0 else 4, np.int8)
                pc, tc = apply_actions(x.psi_cmd, x.theta_cmd, up, np.ones_like(a, bool), th_max)
                ext[sgn] = x.replace(theta_cmd=tc)
        cont, _ = step_dynamics(cont, 1.0, DYN)
        hold, _ = step_dynamics(hold, 1.0, DYN)
        ext = {sgn: step_dynamics(x, 1.0, DYN)[0] for sgn, x in ext.items()}
        dev = np.hypot(*(cont.pos[..., :2] - hold.pos[..., :2]).transpose(2, 0, 1))
        ratio = dev / (cont.speed * dhat[s + 1])
        worst_h = max(worst_h, float(ratio.max()))
        z = cont.pos[..., 2]
        worst_z = max(
            worst_z, float((z - ext[1].pos[..., 2]).max()), float((ext[-1].pos[..., 2] - z).max())
        )
    assert worst_h <= 1.0  # never outside the bound
    assert worst_h > 0.3  # and the bound is not vacuous
    assert worst_z <= 1e-6


def _near_conflict_nodes(n: int, seed: int) -> AircraftState:
    """States 10-30 s before the straight-flight CPA, after random commands and 0-14 s of lag."""
    rng = np.random.default_rng(seed)
    e = generate_encounters(n, rng)
    t = e.t_cpa_s[:, 0] - rng.uniform(10.0, 30.0, n)
    s = e.state.replace(pos=e.state.pos + e.state.vel * t[:, None, None])  # exact: settled
    turns = rng.integers(-2, 3, s.psi.shape) * deg_to_rad(45.0)
    pitch = rng.integers(-1, 2, s.psi.shape) * DYN.max_pitch_rad
    s = s.replace(psi_cmd=s.psi + turns, theta_cmd=pitch)
    stop = rng.integers(0, 15, n)
    snap = s
    for k in range(1, 15):
        s, _ = step_dynamics(s, 1.0, DYN)
        m = stop == k
        snap = AircraftState(
            0.0,
            *(
                np.where(m.reshape(-1, *[1] * (getattr(s, f.name).ndim - 1)), getattr(s, f.name),
                         getattr(snap, f.name))
                for f in dataclasses.fields(s)[1:]
                if f.name != "alert"
            ),
        )  # fmt: skip
    return snap


@pytest.mark.parametrize("near", [False, True])
def test_far_field_certificate_is_never_wrong(near: bool) -> None:
    s = _near_conflict_nodes(3000, 21) if near else _random_nodes(3000, 21)
    c = S.SearchContext(
        SearchParams(), DYN, math.exp(-0.05), math.exp(-0.1), 0.0, np.zeros(1), DYN.max_pitch_rad
    )
    cert = S.far_safe(S.Nodes.from_state(s), c) & ~_los_now(s)
    assert 0.05 < cert.mean() < 0.95
    x = _take(s, np.nonzero(cert)[0])
    for _ in range(900):
        x, _ = step_dynamics(x, 1.0, DYN)
        assert not np.any(_los_now(x))
