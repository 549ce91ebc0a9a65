"""Dynamic level-k pilots (paper section III-A, DESIGN 6 "Dynamic level-k").

A dynamic pilot of base level ``b`` (1 or 2) flies the level-``b`` policy until it
detects a trajectory conflict (intruder status 1, :mod:`hasim.pilots.observation`);
then it plays the level its reasoning about the intruder gives. Intruders are of level
0, 1 or 2 (the population of paper IV-B); a reply may be level 3 when a level-3 policy
is given (reply ``"best"``). Three variants:

``"belief"`` (default)
    Each pilot keeps a belief over its attended intruder's level in {0, 1, 2}. A new
    intruder starts from the prior of the pilot's base level: for base 1 the
    *cautious* prior (:data:`CAUTIOUS_PRIOR`: most mass on level 0, the level-1
    pilot's own model: once a conflict exists it does not count on the intruder to
    manoeuvre for it); for base 2 the *wary* prior (:data:`WARY_PRIOR`: most mass on
    level 2, an intruder as sophisticated as itself, where level-k vs level-k fails).
    Both reply level 1 at a conflict's first decision. At every decision where pilot i
    attends an intruder j, the evidence is which of the level-0/1/2 policies would
    have taken the action j actually took at the previous decision
    (``ctx.prev_action[w, j]``), each policy applied to the observation that
    :func:`~hasim.pilots.observation.observe` computed for j at that decision; the
    belief adds ``increment`` (0.5) to every matching level and is renormalised
    (variant B of
    ``shared/notes/nfq-and-levelk.md`` section 3). The update is skipped when the
    three policies predicted the same action (no information) or when j is not a
    manned aircraft (a UAS has no pilot action). On a conflict i plays the
    *consistent reply* to the most likely level m (:data:`CONSISTENT_REPLY`): level
    m + 1, the best response the hierarchy defines, below the top; against a
    top-level intruder (m = 2), level 1, the level that intruder's own model expects,
    so that both pilots' assumptions hold (a level-2 pilot is the best response to a
    level-1 one). Reply ``"best"`` (:data:`BEST_REPLY`) plays m + 1 everywhere, level
    3 against a level-2 intruder, with a trained level-3 policy (tried and measured
    worse with the NFQ level 3 of ``benchmarks/level3_trial.py``: docs/pilots.md).
    Ties: the base level when it is the reply to one of the tied
    levels, else the reply to the highest tied level (:func:`best_response_level`).
    The level is *held* while anybody is within the distance horizon
    (``Observation.traffic``) and goes back to ``b`` once nobody is: switching back
    to the base policy while the intruder is still close undid the avoidance
    (measured in docs/pilots.md, "Dynamic level-k").
``"capped"``
    The rule of hasim 0.1: uniform prior, reply ``min(m + 1, 2)`` (:data:`CAPPED_REPLY`),
    level only while a conflict is detected. A base-2 pilot against a level-2
    intruder stays level 2, so it cannot change the level-k vs level-k outcome.
``"literal"``
    On any detected conflict play ``min(b + 1, 2)`` (the paper's Fig. 9 read
    literally: "one level up"), only while the conflict is detected.

Assumptions of the evidence step (documented model choices):

* the intruder's manoeuvre (its discrete action) is identifiable from ADS-B position
  and velocity reports within one decision period (5 s), so ``prev_action[w, j]`` is
  what i has seen j do;
* the intruder's destination (its intent, which defines its ideal trajectory and
  hence beta_H, beta_V) is known to i, and j observes with i's own distance horizon
  and field of view (the level policies of one horizon model every intruder);
* the belief belongs to one intruder: it is reset to the prior when i attends a
  different aircraft than the one it is about (the first evidence about the new one,
  from the previous decision, is used at once). A decision without an attended
  intruder leaves the belief untouched, so a detection that flickers off and on for
  the same intruder keeps what was learnt.

Everything is vectorised over worlds and aircraft; each level policy's
``act_from_obs`` is called once per decision for all aircraft (the same call gives
the action of the pilots flying that level and the predictions of every aircraft
used as evidence at the next decision). Calls are shared through the decision
context's cache by every dynamic group with the same observation parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Literal, Protocol, get_args, runtime_checkable

import numpy as np

from hasim.dynamics.state import MANNED, AircraftState
from hasim.pilots.actions import STRAIGHT
from hasim.pilots.base import DecisionContext, with_current_levels
from hasim.pilots.observation import Observation, ObservationParams
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

__all__ = [
    "BEST_REPLY",
    "CAPPED_REPLY",
    "CAUTIOUS_PRIOR",
    "CONSISTENT_REPLY",
    "DEFAULT_INCREMENT",
    "MAX_LEVEL",
    "REPLIES",
    "REPLY_LEVEL_MAX",
    "UNIFORM_PRIOR",
    "VARIANTS",
    "WARY_PRIOR",
    "DynamicLevelK",
    "LevelActor",
    "Reply",
    "Variant",
    "best_response_level",
    "with_current_levels",
]

Variant = Literal["belief", "capped", "literal"]
VARIANTS: tuple[str, ...] = get_args(Variant)
"""The dynamic variants (module docstring); ``"belief"`` is the default."""
Reply = Literal["consistent", "capped", "best"]
MAX_LEVEL: int = 2
"""The highest level of an intruder (and of a base level): the belief is over 0..2."""
N_LEVELS: int = MAX_LEVEL + 1
CONSISTENT_REPLY: IntArray = np.array([1, 2, 1], dtype=np.int64)
"""Level played against an intruder of level m (indexed by m): m + 1 below the top,
and 1 against a top-level intruder (the level its own model expects)."""
CAPPED_REPLY: IntArray = np.minimum(np.arange(N_LEVELS) + 1, MAX_LEVEL).astype(np.int64)
"""The 0.1 rule: ``min(m + 1, 2)``, indexed by m."""
BEST_REPLY: IntArray = (np.arange(N_LEVELS) + 1).astype(np.int64)
"""Best response at every level, ``m + 1``: level 3 against a level-2 intruder (needs a
trained level-3 policy, the best response to level 2)."""
REPLY_LEVEL_MAX: int = MAX_LEVEL + 1
"""The highest level a dynamic pilot can play (a reply, never a base level)."""
REPLIES: dict[str, IntArray] = {
    "consistent": CONSISTENT_REPLY,
    "capped": CAPPED_REPLY,
    "best": BEST_REPLY,
}
"""Reply tables by name."""
CAUTIOUS_PRIOR: tuple[float, float, float] = (0.5, 0.25, 0.25)
"""Prior of a base-1 belief pilot over a new intruder's level (0, 1, 2): most mass on 0."""
WARY_PRIOR: tuple[float, float, float] = (0.25, 0.25, 0.5)
"""Prior of a base-2 belief pilot over a new intruder's level (0, 1, 2): most mass on 2
(chosen on development seeds 11 and 12: docs/pilots.md, "How it was chosen")."""
UNIFORM_PRIOR: tuple[float, float, float] = (1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0)
"""Prior of the capped variant."""
DEFAULT_INCREMENT: float = 0.5
"""Belief mass added to each level whose prediction matched (variant B of the notes)."""
TIE_RTOL: float = 1e-12
"""Beliefs within this relative distance of the maximum count as tied (rounding only)."""
_DEFAULTS: dict[str, tuple[tuple[float, float, float], Reply, bool]] = {
    "belief": (CAUTIOUS_PRIOR, "consistent", True),
    "capped": (UNIFORM_PRIOR, "capped", False),
    "literal": (UNIFORM_PRIOR, "capped", False),
}
"""Per variant: default prior, reply table and hold."""


@runtime_checkable
class LevelActor(Protocol):
    """A level-k policy as the dynamic rule uses it: greedy actions from observations."""

    level: int

    def act_from_obs(self, obs: Observation, *, per_world: bool = False) -> Int8Array:
        """(W, N) action codes of every aircraft for ``obs`` (fields (W, N)).

        ``per_world``: each world's actions independent of the other worlds' (the
        :attr:`~hasim.pilots.base.DecisionContext.per_world` of the decision).
        """
        ...


def best_response_level(
    belief: FloatArray, base_level: int, reply: IntArray = CONSISTENT_REPLY
) -> Int8Array:
    """The level a belief pilot plays on a conflict, (...,) int8.

    ``reply[m]`` for the most likely intruder level ``m = argmax belief``. On a tie
    the base level is kept when it is the reply to one of the tied levels (the
    evidence does not contradict what the base level assumes); otherwise the reply to
    the highest tied level is played.

    Args:
        belief: (..., 3) probabilities of the intruder being level 0, 1, 2.
        base_level: the pilot's base level (1 or 2).
        reply: (3,) level played against each intruder level (:data:`REPLIES`).
    """
    top = belief.max(axis=-1, keepdims=True)
    tied = belief >= top - TIE_RTOL * np.abs(top)
    keep = np.any(tied & (reply == base_level), axis=-1)
    highest = MAX_LEVEL - np.argmax(tied[..., ::-1], axis=-1)
    out: Int8Array = np.where(keep, base_level, reply[highest]).astype(np.int8)
    return out


class DynamicLevelK:
    """Dynamic level-k pilot (a :class:`~hasim.pilots.base.PilotPolicy`).

    Args:
        base_level: level flown without a conflict, 1 or 2.
        policies: the level-0, 1 and 2 policies of one distance horizon (and the
            level-3 one for reply ``"best"``), as a sequence indexed by level or a
            mapping level -> policy.
        obs_params: observation parameters (default: the level-1 policy's
            ``obs_params`` if it has one, else :class:`ObservationParams`).
        variant: ``"belief"`` (default), ``"capped"`` or ``"literal"`` (module docstring).
        increment: belief mass added to each matching level before renormalising.
        prior: initial belief over a new intruder's level (0, 1, 2); normalised
            (default: the variant's; for ``"belief"`` :data:`CAUTIOUS_PRIOR` at base
            level 1 and :data:`WARY_PRIOR` at base level 2).
        reply: the reply table of the belief (``"consistent"``, ``"capped"`` or
            ``"best"``; default: the variant's).
        hold: keep a conflict's level while anybody is within the horizon (default:
            the variant's, on for ``"belief"``).
        name: policy name (default ``"dynamic"``).

    Attributes:
        current_level: (W, N) int8, the level each aircraft played at the last
            decision (the base level where no conflict was detected, and for
            aircraft this policy does not control). Copy it into ``state.level``
            with :func:`with_current_levels`.
        belief: (W, N, 3) belief over the attended intruder's level.
        belief_about: (W, N) the intruder the belief is about (-1: none yet).
        evidence: (W, N) True where the last decision updated the belief.
        prev_obs: the observation of the previous decision (None before the first).
        prev_pred: (3, W, N) each level policy's action for every aircraft at the
            previous decision (belief variants; None before the first).
    """

    def __init__(
        self,
        base_level: int,
        policies: Sequence[LevelActor] | Mapping[int, LevelActor],
        obs_params: ObservationParams | None = None,
        variant: Variant = "belief",
        *,
        increment: float = DEFAULT_INCREMENT,
        prior: Sequence[float] | None = None,
        reply: Reply | None = None,
        hold: bool | None = None,
        name: str = "dynamic",
    ) -> None:
        if base_level not in (1, 2):
            raise ValueError(f"dynamic pilot: base_level must be 1 or 2, got {base_level!r}")
        if variant not in VARIANTS:
            raise ValueError(
                f"dynamic pilot: variant must be one of {', '.join(VARIANTS)}, got {variant!r}"
            )
        if not (math.isfinite(increment) and increment > 0):
            raise ValueError(f"dynamic pilot: increment must be > 0, got {increment!r}")
        pol = dict(policies) if isinstance(policies, Mapping) else dict(enumerate(policies))
        if sorted(pol) not in (list(range(N_LEVELS)), list(range(REPLY_LEVEL_MAX + 1))):
            raise ValueError(
                "dynamic pilot: need the level 0, 1 and 2 policies (and optionally level 3), "
                f"got {sorted(pol)}"
            )
        for k, p in pol.items():
            if getattr(p, "level", k) != k:
                raise ValueError(f"dynamic pilot: policy given for level {k} has level {p.level}")
        d_prior, d_reply, d_hold = _DEFAULTS[variant]
        if variant == "belief" and base_level == 2:
            d_prior = WARY_PRIOR
        pr = np.asarray(d_prior if prior is None else prior, dtype=np.float64)
        if pr.shape != (N_LEVELS,) or not np.all(np.isfinite(pr)) or np.any(pr <= 0):
            raise ValueError(f"dynamic pilot: prior must be 3 positive numbers, got {prior!r}")
        reply = d_reply if reply is None else reply
        if reply not in REPLIES:
            raise ValueError(f"dynamic pilot: reply must be one of {', '.join(REPLIES)}")
        self.name = name
        self.base_level = int(base_level)
        self.variant: Variant = variant
        self.increment = float(increment)
        self.prior: FloatArray = pr / pr.sum()
        self.reply: Reply = reply
        self.reply_table: IntArray = REPLIES[reply]
        if variant != "literal" and int(self.reply_table.max()) not in pol:
            raise ValueError(
                f"dynamic pilot: reply {reply!r} plays level {int(self.reply_table.max())}; "
                "give that level's policy"
            )
        self.hold = d_hold if hold is None else bool(hold)
        self.policies: tuple[LevelActor, ...] = tuple(pol[k] for k in sorted(pol))
        if obs_params is None:
            own = getattr(self.policies[1], "obs_params", None)
            obs_params = own if isinstance(own, ObservationParams) else ObservationParams()
        self.obs_params = obs_params
        up = min(self.base_level + 1, MAX_LEVEL)
        literal = variant == "literal"
        played = {int(k) for k in self.reply_table}
        self.needed_levels: tuple[int, ...] = (
            tuple(sorted({self.base_level, up})) if literal else tuple(sorted({0, 1, 2} | played))
        )
        self.current_level: Int8Array = np.zeros((0, 0), np.int8)
        self.belief: FloatArray = np.zeros((0, 0, N_LEVELS))
        self.belief_about: IntArray = np.zeros((0, 0), np.int64)
        self.evidence: BoolArray = np.zeros((0, 0), bool)
        self.prev_obs: Observation | None = None
        self.prev_pred: Int8Array | None = None

    def __repr__(self) -> str:
        return (
            f"DynamicLevelK(base_level={self.base_level}, variant={self.variant!r}, "
            f"reply={self.reply!r}, hold={self.hold}, horizon_m={self.obs_params.horizon_m})"
        )

    def _init(self, w: int, n: int) -> None:
        self.current_level = np.full((w, n), self.base_level, np.int8)
        self.belief = np.broadcast_to(self.prior, (w, n, N_LEVELS)).copy()
        self.belief_about = np.full((w, n), -1, np.int64)
        self.evidence = np.zeros((w, n), bool)
        self.prev_obs = None
        self.prev_pred = None

    def reset(self, state: AircraftState) -> None:
        """Start a run: beliefs at the prior, base level everywhere, no memory."""
        self._init(state.n_worlds, state.n_aircraft)

    def level_actions(self, ctx: DecisionContext, level: int, obs: Observation) -> Int8Array:
        """Level ``level``'s actions for every aircraft (one call per instant, cached)."""
        policy = self.policies[level]
        key = ("levelk-act", id(policy), self.obs_params)
        if key not in ctx.cache:
            a = np.asarray(
                policy.act_from_obs(obs, per_world=True)
                if ctx.per_world
                else policy.act_from_obs(obs)
            )
            if a.shape != obs.status.shape:
                raise ValueError(
                    f"level-{level} policy returned actions of shape {a.shape}, "
                    f"expected {obs.status.shape}"
                )
            ctx.cache[key] = a.astype(np.int8, copy=False)
        out: Int8Array = ctx.cache[key]
        return out

    def _update_belief(self, ctx: DecisionContext, has: BoolArray, j: IntArray) -> None:
        """Variant B: add ``increment`` to the levels that predicted j's last action."""
        self.evidence = np.zeros_like(has)
        if self.prev_pred is None or self.prev_obs is None:
            return
        took = np.take_along_axis(ctx.prev_action, j, axis=1)
        pred = np.take_along_axis(self.prev_pred, j[None], axis=2)  # (3, W, N)
        seen = np.take_along_axis(self.prev_obs.observer, j, axis=1)
        manned = np.take_along_axis(ctx.state.kind, j, axis=1) == MANNED
        coincide = (pred[0] == pred[1]) & (pred[1] == pred[2])
        ev = has & seen & manned & ~coincide
        match = np.moveaxis(pred == took[None], 0, -1) & ev[..., None]
        upd = self.belief + self.increment * match
        self.belief = np.where(ev[..., None], upd / upd.sum(axis=-1, keepdims=True), self.belief)
        self.evidence = ev

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """Observe, update the beliefs, pick each pilot's level, act (module docstring).

        Returns:
            (W, N) action codes; entries outside ``ctx.controlled`` are "straight".
        """
        obs = ctx.observation(self.obs_params)
        shape = obs.status.shape
        if self.current_level.shape != shape:
            self._init(*shape)
        att = obs.intruder
        if self.variant != "literal" and ctx.kernels == "compiled":
            from hasim.pilots.dynamic_compiled import decide_compiled

            return decide_compiled(self, ctx, obs, att, TIE_RTOL)
        has = ctx.controlled & (obs.status == 1) & (att >= 0)
        j = np.where(att >= 0, att, 0).astype(np.int64)
        if self.variant == "literal":
            on_conflict = np.full(shape, min(self.base_level + 1, MAX_LEVEL), np.int8)
        else:
            new = has & (att != self.belief_about)
            self.belief = np.where(new[..., None], self.prior, self.belief)
            self.belief_about = np.where(new, att, self.belief_about)
            self._update_belief(ctx, has, j)
            on_conflict = best_response_level(self.belief, self.base_level, self.reply_table)
        idle: Int8Array = np.full(shape, self.base_level, np.int8)
        if self.hold:  # keep the conflict's level while anybody is within the horizon
            idle = np.where(ctx.controlled & (obs.traffic == 1), self.current_level, idle)
        level = np.where(has, on_conflict, idle).astype(np.int8)
        acts = {k: self.level_actions(ctx, k, obs) for k in self.needed_levels}
        action = np.full(shape, STRAIGHT, np.int8)
        for k, a in acts.items():
            action = np.where(level == k, a, action)
        action = np.where(ctx.controlled, action, STRAIGHT).astype(np.int8)
        self.current_level = level
        self.prev_obs = obs
        if self.variant != "literal":
            self.prev_pred = np.stack([acts[0], acts[1], acts[2]])
        return action
