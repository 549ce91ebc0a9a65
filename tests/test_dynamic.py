"""Dynamic level-k pilots (paper III-A, DESIGN 6; hasim.pilots.dynamic).

The level policies are stand-ins, so nothing here depends on trained weights: level 0
goes straight, the rule "level 1" turns right and the rule "level 2" pitches up when
their own observation reports a detected intruder (status 1), else straight. One test
uses a randomly initialised NFQ network through the same ``act_from_obs`` API.

Geometry (heading clockwise from north, SI units): aircraft 0 at the origin flies
north at 200 m/s; in the conflict scene aircraft 1 flies south towards it from 15 km,
closing at 400 m/s, so the 5 nm LoS cylinder is entered after (15000 - 9260) / 400 =
14.4 s: inside the 20 s window and the 10 nm horizon, and each sees the other dead
ahead (status 1 for both). In the clear scene aircraft 1 is 30 km to the east.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from conftest import make_plan, make_state
from hasim.dynamics.state import MANNED, UAS, AircraftState, FlightPlan
from hasim.pilots.actions import DOWN, LEFT, RIGHT, STRAIGHT, UP
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.dynamic import (
    BEST_REPLY,
    CAPPED_REPLY,
    CAUTIOUS_PRIOR,
    CONSISTENT_REPLY,
    WARY_PRIOR,
    DynamicLevelK,
    LevelActor,
    best_response_level,
    with_current_levels,
)
from hasim.pilots.encoding import encode_all_actions
from hasim.pilots.level0 import Level0
from hasim.pilots.mlp import MLP, QFunction, Scaling
from hasim.pilots.observation import Observation, ObservationParams, observe
from hasim.scenarios.encounters import EncounterParams, generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.types import Int8Array
from hasim.units import NM

D2R = math.pi / 180.0
PARAMS = ObservationParams()


class RulePolicy:
    """Stand-in level-k policy: ``on_conflict`` when status 1, else straight; counts calls."""

    def __init__(self, level: int, on_conflict: int) -> None:
        self.level = level
        self.name = f"rule{level}"
        self.obs_params = PARAMS
        self.on_conflict = on_conflict
        self.calls: list[float] = []

    def act_from_obs(self, obs: Observation, *, per_world: bool = False) -> Int8Array:
        self.calls.append(float(obs.range_m.sum()))
        return np.where(obs.status == 1, self.on_conflict, STRAIGHT).astype(np.int8)

    def reset(self, state: AircraftState) -> None:
        """No memory."""

    def decide(self, ctx: DecisionContext) -> Int8Array:
        return self.act_from_obs(ctx.observation(self.obs_params))


class QPolicy:
    """Stand-in level-k policy: greedy on a randomly initialised NFQ Q-network where a
    conflict is detected, straight elsewhere (as the trained policies' rules do)."""

    def __init__(self, level: int, seed: int) -> None:
        self.level = level
        self.q = QFunction(MLP(rng=np.random.default_rng(seed)), Scaling.identity(15))

    def act_from_obs(self, obs: Observation, *, per_world: bool = False) -> Int8Array:
        q = self.q.value(encode_all_actions(obs))
        out: Int8Array = np.where(obs.status == 1, np.argmax(q, axis=-1), STRAIGHT).astype(np.int8)
        return out


def rules() -> list[RulePolicy]:
    return [RulePolicy(0, STRAIGHT), RulePolicy(1, RIGHT), RulePolicy(2, UP)]


def two(conflict: bool, kind1: int = MANNED) -> tuple[AircraftState, FlightPlan]:
    """Aircraft 0 north-bound at the origin; aircraft 1 head-on (conflict) or far east."""
    x1 = 0.0 if conflict else 30000.0
    st = make_state(
        [[0.0, 0.0, 6000.0], [x1, 15000.0, 6000.0]],
        [200.0, 200.0],
        [0.0, math.pi],
        kind=[MANNED, kind1],
    )
    return st, make_plan(st, [[[0.0, 5e5, 6000.0]], [[x1, -5e5, 6000.0]]])


def ctx(
    st: AircraftState, plan: FlightPlan, prev: list[int], ctrl: list[bool] | None = None
) -> DecisionContext:
    c = np.array([ctrl if ctrl is not None else [True, False]])
    return DecisionContext(st, plan, c, np.array([prev], np.int8), np.random.default_rng(0))


def test_scenes_are_what_the_docstring_says() -> None:
    o = observe(*two(True))
    assert o.status.tolist() == [[1, 1]] and o.intruder.tolist() == [[1, 0]]
    assert o.t_los[0, 0] == pytest.approx((15000.0 - 5 * NM) / 400.0, abs=1e-9)
    assert observe(*two(False)).status.tolist() == [[0, 0]]


@pytest.mark.parametrize("variant", ["belief", "capped", "literal"])
@pytest.mark.parametrize("base", [1, 2])
def test_no_conflict_stays_at_base_level(variant: Any, base: int) -> None:
    dyn = DynamicLevelK(base, rules(), PARAMS, variant)
    st, plan = two(False)
    dyn.reset(st)
    for prev in ([STRAIGHT, STRAIGHT], [RIGHT, UP]):
        a = dyn.decide(ctx(st, plan, prev, [True, True]))
        assert dyn.current_level.tolist() == [[base, base]]
        assert a.tolist() == [[STRAIGHT, STRAIGHT]]
    np.testing.assert_array_equal(dyn.belief, np.broadcast_to(dyn.prior, (1, 2, 3)))
    assert not dyn.evidence.any()


@pytest.mark.parametrize(("base", "expected", "action"), [(1, 2, UP), (2, 2, UP)])
def test_literal_goes_one_level_up_capped_at_2(base: int, expected: int, action: int) -> None:
    dyn = DynamicLevelK(base, rules(), PARAMS, "literal")
    st, plan = two(True)
    dyn.reset(st)
    a = dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    assert dyn.current_level[0, 0] == expected and a[0, 0] == action
    assert dyn.current_level[0, 1] == base  # not controlled: reported at its base level
    assert a[0, 1] == STRAIGHT


@pytest.mark.parametrize(
    ("base", "intruder_did", "belief", "plays"),
    [
        (1, RIGHT, [2 / 9, 5 / 9, 2 / 9], 2),  # acted like level 1: best response level 2
        (1, STRAIGHT, [5 / 9, 2 / 9, 2 / 9], 1),  # like level 0: level 1
        (1, UP, [2 / 9, 2 / 9, 5 / 9], 2),  # like level 2: min(3, 2) = 2, capped
        (2, RIGHT, [2 / 9, 5 / 9, 2 / 9], 2),
        (2, STRAIGHT, [5 / 9, 2 / 9, 2 / 9], 1),  # a level-2 pilot may move down to 1
        (2, UP, [2 / 9, 2 / 9, 5 / 9], 2),
        (1, DOWN, [1 / 3, 1 / 3, 1 / 3], 1),  # no level predicted it: no mass added
    ],
)
def test_capped_plays_best_response_to_evidenced_level(
    base: int, intruder_did: int, belief: list[float], plays: int
) -> None:
    """The 0.1 rule ("capped"): uniform prior, reply min(m + 1, 2), ties to the base."""
    dyn = DynamicLevelK(base, rules(), PARAMS, "capped")
    st, plan = two(True)
    dyn.reset(st)
    a0 = dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    # First conflict decision: no evidence yet, uniform belief -> the tie keeps the base.
    assert dyn.current_level[0, 0] == base and not dyn.evidence.any()
    assert a0[0, 0] == (RIGHT if base == 1 else UP)
    # Predictions stored for every aircraft: aircraft 1 saw a conflict too.
    assert dyn.prev_pred is not None and dyn.prev_pred[:, 0, 1].tolist() == [STRAIGHT, RIGHT, UP]
    a1 = dyn.decide(ctx(st, plan, [int(a0[0, 0]), intruder_did]))
    np.testing.assert_allclose(dyn.belief[0, 0], belief, rtol=0, atol=1e-15)
    assert dyn.belief[0, 0].sum() == pytest.approx(1.0, abs=1e-15)
    assert dyn.current_level[0, 0] == plays
    assert a1[0, 0] == {1: RIGHT, 2: UP}[plays]
    assert dyn.belief_about[0, 0] == 1
    np.testing.assert_array_equal(dyn.belief[0, 1], 1 / 3)  # not controlled: untouched


@pytest.mark.parametrize(
    ("base", "intruder_did", "belief", "plays"),
    [
        (1, RIGHT, [1 / 3, 1 / 2, 1 / 6], 2),  # acted like level 1: its best response 2
        (1, STRAIGHT, [2 / 3, 1 / 6, 1 / 6], 1),  # like level 0: level 1
        (1, UP, [1 / 3, 1 / 6, 1 / 2], 1),  # like level 2 (the top): what it expects, 1
        (1, DOWN, [1 / 2, 1 / 4, 1 / 4], 1),  # no level predicted it: the cautious prior
        (2, RIGHT, [1 / 6, 1 / 2, 1 / 3], 2),  # from the wary prior (1/4, 1/4, 1/2)
        (2, STRAIGHT, [1 / 2, 1 / 6, 1 / 3], 1),
        (2, UP, [1 / 6, 1 / 6, 2 / 3], 1),  # level 2 meets level 2: down to 1
        (2, DOWN, [1 / 4, 1 / 4, 1 / 2], 1),  # no level predicted it: the wary prior
    ],
)
def test_belief_plays_the_consistent_reply(
    base: int, intruder_did: int, belief: list[float], plays: int
) -> None:
    """The default: the cautious prior (0.5, 0.25, 0.25) at base 1, the wary prior
    (0.25, 0.25, 0.5) at base 2; reply m + 1 below the top, 1 at it."""
    dyn = DynamicLevelK(base, rules(), PARAMS)
    assert dyn.variant == "belief" and dyn.hold and dyn.reply == "consistent"
    np.testing.assert_array_equal(dyn.prior, CAUTIOUS_PRIOR if base == 1 else WARY_PRIOR)
    st, plan = two(True)
    dyn.reset(st)
    a0 = dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    # First conflict decision, no evidence: the prior says "it will not manoeuvre for me"
    # (level 0) or, at base 2, "it is as sophisticated as I am" (level 2); the reply to
    # either is level 1.
    assert dyn.current_level[0, 0] == 1 and a0[0, 0] == RIGHT and not dyn.evidence.any()
    a1 = dyn.decide(ctx(st, plan, [int(a0[0, 0]), intruder_did]))
    np.testing.assert_allclose(dyn.belief[0, 0], belief, rtol=0, atol=1e-15)
    assert dyn.current_level[0, 0] == plays
    assert a1[0, 0] == {1: RIGHT, 2: UP}[plays]


@pytest.mark.parametrize(
    ("base", "intruder_did", "plays", "action"),
    [
        (2, UP, 3, LEFT),  # evidence of level 2: the best response is level 3
        (2, RIGHT, 2, UP),  # evidence of level 1: level 2, as with the consistent reply
        (1, STRAIGHT, 1, RIGHT),  # evidence of level 0: level 1
    ],
)
def test_best_reply_plays_level_3_against_a_level_2_intruder(
    base: int, intruder_did: int, plays: int, action: int
) -> None:
    """reply="best": m + 1 at every level, with a (stand-in) level-3 policy turning left
    (from the cautious prior; from the wary one a base-2 pilot plays level 3 at once)."""
    np.testing.assert_array_equal(BEST_REPLY, [1, 2, 3])
    pol = [*rules(), RulePolicy(3, LEFT)]
    wary = DynamicLevelK(2, pol, PARAMS, reply="best")
    st, plan = two(True)
    wary.reset(st)
    wary.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    assert wary.current_level[0, 0] == 3
    dyn = DynamicLevelK(base, pol, PARAMS, reply="best", prior=CAUTIOUS_PRIOR)
    st, plan = two(True)
    dyn.reset(st)
    a0 = dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    assert dyn.current_level[0, 0] == 1 and a0[0, 0] == RIGHT  # the prior's reply: 1
    a1 = dyn.decide(ctx(st, plan, [int(a0[0, 0]), intruder_did]))
    assert dyn.current_level[0, 0] == plays and a1[0, 0] == action


def test_level_3_policy_is_only_flown_by_the_best_reply() -> None:
    """The default reply never plays (nor calls) a level-3 policy it is given."""
    l3 = RulePolicy(3, LEFT)
    dyn = DynamicLevelK(2, [*rules(), l3], PARAMS)
    st, plan = two(True)
    dyn.reset(st)
    a0 = dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    dyn.decide(ctx(st, plan, [int(a0[0, 0]), UP]))
    assert dyn.current_level[0, 0] == 1 and l3.calls == []


def test_belief_holds_the_level_while_anybody_is_within_the_horizon() -> None:
    """After a conflict the level stays while the intruder is within 10 nm (no detection:
    it flies away), and returns to the base level once nobody is."""
    dyn = DynamicLevelK(1, rules(), PARAMS)
    st, plan = two(True)
    dyn.reset(st)
    dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    dyn.decide(ctx(st, plan, [RIGHT, RIGHT]))
    assert dyn.current_level[0, 0] == 2
    # The intruder 10 km ahead, flying away: within the horizon, no conflict predicted.
    away = make_state([[0.0, 0.0, 6000.0], [0.0, 10000.0, 6000.0]], [200.0, 200.0], [0.0, 0.0])
    plan_a = make_plan(away, [[[0.0, 5e5, 6000.0]], [[0.0, 5e5, 6000.0]]])
    o = observe(away, plan_a)
    assert o.status[0, 0] == 0 and o.traffic[0, 0] == 1
    a = dyn.decide(ctx(away, plan_a, [UP, STRAIGHT]))
    assert dyn.current_level[0, 0] == 2 and a[0, 0] == STRAIGHT  # held; level 2 sees nothing
    clear, plan_c = two(False)
    assert observe(clear, plan_c).traffic[0, 0] == 0
    dyn.decide(ctx(clear, plan_c, [STRAIGHT, STRAIGHT]))
    assert dyn.current_level[0, 0] == 1
    capped = DynamicLevelK(1, rules(), PARAMS, "capped")  # no hold: base as soon as it ends
    capped.reset(st)
    capped.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    capped.decide(ctx(st, plan, [RIGHT, RIGHT]))
    assert capped.current_level[0, 0] == 2
    capped.decide(ctx(away, plan_a, [UP, STRAIGHT]))
    assert capped.current_level[0, 0] == 1


def test_evidence_accumulates_with_the_fixed_increment() -> None:
    dyn = DynamicLevelK(1, rules(), PARAMS, "capped", increment=0.5)
    st, plan = two(True)
    dyn.reset(st)
    b = np.full(3, 1 / 3)
    dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    for did, lv in [(RIGHT, 1), (RIGHT, 1), (STRAIGHT, 0)]:
        dyn.decide(ctx(st, plan, [RIGHT, did]))
        b[lv] += 0.5
        b /= b.sum()
        np.testing.assert_allclose(dyn.belief[0, 0], b, rtol=0, atol=1e-15)
    assert dyn.current_level[0, 0] == 2  # 1 is still the most likely level


@pytest.mark.parametrize("variant", ["belief", "capped"])
def test_coinciding_predictions_and_uas_give_no_evidence(variant: Any) -> None:
    # Previous decision in the clear scene: every level predicted "straight" for 1.
    dyn = DynamicLevelK(1, rules(), PARAMS, variant)
    clear, plan_c = two(False)
    dyn.reset(clear)
    dyn.decide(ctx(clear, plan_c, [STRAIGHT, STRAIGHT]))
    conflict, plan = two(True)
    dyn.decide(ctx(conflict, plan, [STRAIGHT, STRAIGHT]))
    assert dyn.belief_about[0, 0] == 1 and not dyn.evidence.any()
    np.testing.assert_array_equal(dyn.belief[0, 0], dyn.prior)
    # A UAS intruder has no pilot action: the belief never moves.
    uas, plan_u = two(True, kind1=UAS)
    dyn.reset(uas)
    for _ in range(3):
        dyn.decide(ctx(uas, plan_u, [STRAIGHT, RIGHT]))
        assert not dyn.evidence.any() and dyn.current_level[0, 0] == 1
    np.testing.assert_array_equal(dyn.belief[0, 0], dyn.prior)


def test_evidence_uses_the_intruders_own_observation() -> None:
    """0 overtakes 1 from behind: 0 detects 1, but 1 cannot see 0 (behind it, outside its
    110 deg half-angle), so 1's own observation has status 0 and every level predicts
    "straight" for it. Using 0's observation instead would predict a turn."""
    st = make_state([[0.0, 0.0, 6000.0], [0.0, 12000.0, 6000.0]], [250.0, 100.0], [0.0, 0.0])
    plan = make_plan(st, [[[0.0, 5e5, 6000.0]], [[0.0, 5e5, 6000.0]]])
    assert observe(st, plan).status.tolist() == [[1, 0]]
    dyn = DynamicLevelK(1, rules(), PARAMS, "belief")
    dyn.reset(st)
    dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    assert dyn.prev_pred is not None and dyn.prev_pred[:, 0, 1].tolist() == [STRAIGHT] * 3
    dyn.decide(ctx(st, plan, [RIGHT, RIGHT]))
    assert not dyn.evidence.any()
    np.testing.assert_array_equal(dyn.belief[0, 0], dyn.prior)


@pytest.mark.parametrize("variant", ["belief", "capped"])
def test_returns_to_base_after_conflict_and_keeps_the_belief_through_a_gap(variant: Any) -> None:
    dyn = DynamicLevelK(1, rules(), PARAMS, variant)
    st, plan = two(True)
    clear, plan_c = two(False)
    dyn.reset(st)
    dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    dyn.decide(ctx(st, plan, [RIGHT, RIGHT]))
    assert dyn.current_level[0, 0] == 2
    learnt = dyn.belief.copy()
    a = dyn.decide(ctx(clear, plan_c, [UP, RIGHT]))
    assert dyn.current_level[0, 0] == 1 and a[0, 0] == STRAIGHT  # back to base at once
    np.testing.assert_array_equal(dyn.belief, learnt)  # no attended intruder: untouched
    dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))  # same intruder again; predictions
    assert dyn.belief_about[0, 0] == 1 and not dyn.evidence.any()  # (clear scene) coincide
    np.testing.assert_array_equal(dyn.belief, learnt)
    assert dyn.current_level[0, 0] == 2


def test_a_new_intruder_resets_the_belief() -> None:
    """Three aircraft: 0 first attends 1 (head-on), then 2 (head-on, while 1 is far off)."""

    def scene(y1: float, y2: float) -> tuple[AircraftState, FlightPlan]:
        st = make_state(
            [[0.0, 0.0, 6000.0], [0.0, y1, 6000.0], [0.0, y2, 6000.0]],
            [200.0, 200.0, 200.0],
            [0.0, math.pi, math.pi],
        )
        dest = [[[0.0, 5e5, 6000.0]], [[0.0, -5e5, 6000.0]], [[0.0, -5e5, 6000.0]]]
        return st, make_plan(st, dest)

    first, p1 = scene(15000.0, 60000.0)
    second, p2 = scene(60000.0, 15000.0)
    assert observe(first, p1).intruder[0, 0] == 1 and observe(second, p2).intruder[0, 0] == 2
    dyn = DynamicLevelK(1, rules(), PARAMS, "capped")
    dyn.reset(first)
    ctrl = [True, False, False]
    dyn.decide(ctx(first, p1, [STRAIGHT] * 3, ctrl))
    dyn.decide(ctx(first, p1, [RIGHT, RIGHT, STRAIGHT], ctrl))
    assert dyn.belief[0, 0, 1] == pytest.approx(5 / 9)
    dyn.decide(ctx(second, p2, [RIGHT, RIGHT, STRAIGHT], ctrl))
    # Reset to the prior for intruder 2; its last action ("straight" while it saw
    # nothing) is predicted by every level, so no evidence either.
    assert dyn.belief_about[0, 0] == 2
    np.testing.assert_array_equal(dyn.belief[0, 0], 1 / 3)


def test_replies_and_their_tie_rule() -> None:
    assert CAPPED_REPLY.tolist() == [1, 2, 2] and CONSISTENT_REPLY.tolist() == [1, 2, 1]
    consistent = [
        ([0.6, 0.2, 0.2], 2, 1),
        ([0.2, 0.6, 0.2], 2, 2),
        ([0.2, 0.2, 0.6], 1, 1),  # top-level intruder: the level it expects
        ([0.2, 0.2, 0.6], 2, 1),
        ([0.4, 0.2, 0.4], 1, 1),  # tie {0, 2}: both replies are 1
        ([0.2, 0.4, 0.4], 1, 1),  # base 1 answers the tied level 2
        ([0.2, 0.4, 0.4], 2, 2),  # base 2 answers the tied level 1
        ([0.4, 0.4, 0.2], 2, 2),
    ]
    for belief, base, level in consistent:
        got = best_response_level(np.array(belief), base, CONSISTENT_REPLY)
        assert got == level, (belief, base)
    cases = [
        ([0.6, 0.2, 0.2], 1, 1),
        ([0.6, 0.2, 0.2], 2, 1),
        ([0.2, 0.6, 0.2], 1, 2),
        ([0.2, 0.2, 0.6], 2, 2),
        ([1 / 3, 1 / 3, 1 / 3], 1, 1),  # tie: base 1 answers the tied level 0
        ([1 / 3, 1 / 3, 1 / 3], 2, 2),  # tie: base 2 answers the tied level 1
        ([0.4, 0.4, 0.2], 1, 1),
        ([0.2, 0.4, 0.4], 1, 2),  # base 1 answers none of {1, 2}: their response 2
        ([0.4, 0.2, 0.4], 2, 2),
    ]
    for belief, base, level in cases:
        assert best_response_level(np.array(belief), base, CAPPED_REPLY) == level, (belief, base)


def test_each_level_policy_is_called_once_per_decision() -> None:
    pol = rules()
    dyn_a = DynamicLevelK(1, pol, PARAMS, "belief")
    dyn_b = DynamicLevelK(2, pol, PARAMS, "belief")
    e = generate_encounters(6, np.random.default_rng(2))
    assign = np.tile(np.array([0, 1]), (6, 1))
    simulate(e.state, e.plan, SimParams(duration_s=60.0), PilotSet((dyn_a, dyn_b), assign), _rng())
    assert [len(p.calls) for p in pol] == [12, 12, 12]  # decisions at t = 0, 5, ..., 55 s


def _rng() -> np.random.Generator:
    return np.random.default_rng(0)


class Logged:
    """Wraps a dynamic pilot; logs (t, status, level, controlled, actions) at each decision,
    and the traffic flag of each decision in ``traffic``."""

    def __init__(self, inner: DynamicLevelK) -> None:
        self.inner = inner
        self.name = inner.name
        self.log: list[tuple[float, Any, Any, Any, Any]] = []
        self.traffic: list[Any] = []

    @property
    def current_level(self) -> Int8Array:
        return self.inner.current_level

    def reset(self, state: AircraftState) -> None:
        self.inner.reset(state)
        self.log.clear()
        self.traffic.clear()

    def decide(self, c: DecisionContext) -> Int8Array:
        a = self.inner.decide(c)
        o = c.observation(self.inner.obs_params)
        self.log.append((c.state.t, o.status.copy(), self.current_level.copy(), c.controlled, a))
        self.traffic.append(o.traffic.copy())
        return a


def _closed_loop(
    n: int,
    seed: int,
    variant: Any = "belief",
    base: int = 1,
    duration: float = 200.0,
    opponent: int = 1,
) -> tuple[Logged, Any]:
    """Dynamic (aircraft 0) vs a stand-in level ``opponent`` (aircraft 1), n encounters."""
    pol = rules()
    dyn = Logged(DynamicLevelK(base, pol, PARAMS, variant))
    e = generate_encounters(n, np.random.default_rng(seed), EncounterParams(hmd_max_m=2 * NM))
    assign = np.tile(np.array([0, 1]), (n, 1))
    res = simulate(
        e.state,
        e.plan,
        SimParams(duration_s=duration),
        PilotSet((dyn, pol[opponent]), assign),
        _rng(),
    )
    return dyn, res


@pytest.mark.parametrize(
    ("variant", "base", "opponent", "switch_to"),
    [
        ("capped", 1, 1, 2),
        ("capped", 2, 0, 1),
        ("literal", 1, 0, 2),
        ("literal", 2, 1, None),
        ("belief", 2, 2, 1),
    ],
)
def test_closed_loop_switches_only_on_conflict_never_above_2(
    variant: Any, base: int, opponent: int, switch_to: int | None
) -> None:
    dyn, _ = _closed_loop(60, 5, variant, base, opponent=opponent)
    switched = 0
    prev = None
    for (_, status, level, ctrl, _), traffic in zip(dyn.log, dyn.traffic, strict=True):
        assert level.min() >= 1 and level.max() <= 2
        off = level != base
        if dyn.inner.hold:  # off base: on a conflict, or held from the last decision
            kept = off & (status == 0)
            assert not kept.any() or (prev is not None and np.all(level[kept] == prev[kept]))
            assert not np.any(off & ~ctrl)
            np.testing.assert_array_equal(level[traffic == 0], base)  # nobody near: base
        else:
            assert not np.any(off & ~((status == 1) & ctrl))  # only on a detected conflict
            np.testing.assert_array_equal(level[status == 0], base)  # back to base without one
        switched += int(off.sum())
        prev = level
    conflicts = sum(int(((s == 1) & c).sum()) for _, s, _, c, _ in dyn.log)
    assert conflicts > 0
    if switch_to is None:
        assert switched == 0  # base 2, literal: "one level up" is capped at 2
    else:
        assert switched > 0  # the rule did act in these encounters
        assert all(np.all(lv[lv != base] == switch_to) for _, _, lv, _, _ in dyn.log)


def test_vectorised_over_worlds_equals_one_world_at_a_time() -> None:
    n = 8
    batch, res = _closed_loop(n, 11, duration=150.0)
    e = generate_encounters(n, np.random.default_rng(11), EncounterParams(hmd_max_m=2 * NM))
    for w in range(n):
        pol = rules()
        one = Logged(DynamicLevelK(1, pol, PARAMS, "belief"))
        s = e.state
        st = s.world(w)
        pl = FlightPlan(
            e.plan.start[w : w + 1], e.plan.waypoints[w : w + 1], e.plan.n_waypoints[w : w + 1]
        )
        r1 = simulate(
            st, pl, SimParams(duration_s=150.0), PilotSet((one, pol[1]), np.array([[0, 1]])), _rng()
        )
        np.testing.assert_array_equal(r1.final_state.pos[0], res.final_state.pos[w])
        for (_, s_b, l_b, _, a_b), (_, s_1, l_1, _, a_1) in zip(batch.log, one.log, strict=True):
            assert l_b[w].tolist() == l_1[0].tolist() and a_b[w].tolist() == a_1[0].tolist()
            assert s_b[w].tolist() == s_1[0].tolist()


def test_deterministic() -> None:
    a, ra = _closed_loop(20, 3, duration=120.0)
    b, rb = _closed_loop(20, 3, duration=120.0)
    np.testing.assert_array_equal(ra.final_state.pos, rb.final_state.pos)
    for x, y in zip(a.log, b.log, strict=True):
        np.testing.assert_array_equal(x[2], y[2])
        np.testing.assert_array_equal(x[4], y[4])


def test_with_current_levels_sets_only_the_dynamic_pilots_aircraft() -> None:
    st, plan = two(True)
    st = st.replace(level=np.array([[1, 0]], np.int8))
    dyn = DynamicLevelK(1, rules(), PARAMS, "literal")
    dyn.reset(st)
    dyn.decide(ctx(st, plan, [STRAIGHT, STRAIGHT]))
    pilots = PilotSet((dyn, Level0()), np.array([[0, 1]]))
    out = with_current_levels(st, pilots)
    assert out.level.tolist() == [[2, 0]] and out.level.dtype == np.int8
    assert st.level.tolist() == [[1, 0]]  # the input state is not mutated
    gone = st.replace(active=np.array([[False, True]]))
    assert with_current_levels(gone, pilots).level.tolist() == [[1, 0]]
    assert with_current_levels(st, PilotSet((Level0(),), np.array([[0, 0]]))) is st


@pytest.mark.parametrize("variant", ["belief", "literal"])
def test_nfq_network_stand_in_runs_closed_loop(variant: Any) -> None:
    """The act_from_obs API with (random) Q-networks: valid actions, levels in {1, 2};
    literal: level 2 exactly on a detected conflict; belief: the base level wherever
    nobody is within the horizon (the hold ends there)."""
    pol: list[LevelActor] = [RulePolicy(0, STRAIGHT), QPolicy(1, 1), QPolicy(2, 2)]
    assert all(isinstance(p, LevelActor) for p in pol)
    dyn = Logged(DynamicLevelK(1, pol, PARAMS, variant))
    e = generate_encounters(30, np.random.default_rng(4), EncounterParams(hmd_max_m=2 * NM))
    pilots = PilotSet((dyn,), np.zeros((30, 2), np.int64))
    simulate(e.state, e.plan, SimParams(duration_s=300.0), pilots, _rng())
    conflicts = 0
    for (_, status, level, ctrl, a), traffic in zip(dyn.log, dyn.traffic, strict=True):
        assert set(np.unique(level)) <= {1, 2} and a.min() >= LEFT and a.max() <= DOWN
        np.testing.assert_array_equal(level[traffic == 0], 1)
        if variant == "literal":
            np.testing.assert_array_equal(level, np.where((status == 1) & ctrl, 2, 1))
        conflicts += int(((status == 1) & ctrl).sum())
    assert conflicts > 0


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="base_level"):
        DynamicLevelK(0, rules())
    with pytest.raises(ValueError, match="base_level"):
        DynamicLevelK(3, rules())
    with pytest.raises(ValueError, match="variant"):
        DynamicLevelK(1, rules(), variant="eager")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="level 0, 1 and 2"):
        DynamicLevelK(1, rules()[:2])
    with pytest.raises(ValueError, match="level 0, 1 and 2"):
        DynamicLevelK(1, {**dict(enumerate(rules())), 4: RulePolicy(4, LEFT)})
    with pytest.raises(ValueError, match="plays level 3"):
        DynamicLevelK(2, rules(), reply="best")
    with pytest.raises(ValueError, match="for level 3 has level 2"):
        DynamicLevelK(2, [*rules(), RulePolicy(2, LEFT)], reply="best")
    with pytest.raises(ValueError, match="has level 2"):
        DynamicLevelK(1, {0: rules()[0], 1: rules()[2], 2: rules()[2]})
    with pytest.raises(ValueError, match="prior"):
        DynamicLevelK(1, rules(), prior=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="reply"):
        DynamicLevelK(1, rules(), reply="up")  # type: ignore[arg-type]


def test_engine_records_the_level_played() -> None:
    """Recorded state.level changes only at decisions where the pilot detected a conflict."""

    class Capture:
        every_s = 1.0

        def __init__(self) -> None:
            self.rows: list[tuple[float, Any]] = []

        def record(self, state: AircraftState, in_los: Any) -> None:
            self.rows.append((state.t, state.level.copy()))

        def close(self) -> None:
            """Nothing to flush."""

    pol = rules()
    dyn = Logged(DynamicLevelK(1, pol, PARAMS, "belief"))
    e = generate_encounters(40, np.random.default_rng(5), EncounterParams(hmd_max_m=2 * NM))
    st = e.state.replace(level=np.ones((40, 2), np.int8))  # both start at level 1
    cap = Capture()
    pilots = PilotSet((dyn, pol[1]), np.tile(np.array([0, 1]), (40, 1)))
    simulate(st, e.plan, SimParams(duration_s=200.0), pilots, _rng(), recorder=cap)
    decisions = {t: (status, level, ctrl) for t, status, level, ctrl, _ in dyn.log}
    prev = cap.rows[0][1]
    changes = 0
    for t, level in cap.rows[1:]:
        moved = level[:, 0] != prev[:, 0]
        if moved.any():
            t_dec = t - 1.0  # the decision at the start of the step that ended at t
            assert t_dec in decisions, t
            status, lv, _ = decisions[t_dec]
            np.testing.assert_array_equal(level[moved, 0], lv[moved, 0])
            now_off = moved & (level[:, 0] != 1)
            assert np.all(status[now_off, 0] == 1)
            changes += int(moved.sum())
        prev = level
    assert changes > 0
    assert all(np.all(level[:, 1] == 1) for _, level in cap.rows)  # static level 1: as built
