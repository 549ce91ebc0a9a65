"""Level-k pilots (paper section III-A, DESIGN 6): greedy policies of a learned Q(s, a).

A :class:`LevelKPolicy` of level k (1 or 2) flies the greedy action of its NFQ
Q-function (:class:`~hasim.pilots.mlp.QFunction`) on its observation (paper III-B),
computed for every aircraft of every world in one forward pass. It was trained as
the best response to level-(k-1) pilots (:mod:`hasim.pilots.training.trainer`); one policy
exists per (level, distance horizon). :class:`Level0Policy` is its level-0
counterpart with the same :meth:`~LevelKPolicy.act_from_obs` API (always straight),
so that a dynamic level-k rule can ask every level "what would you do here?" in the
same way; :func:`hasim.pilots.policy_store.level_policy` returns either.

Navigation rules (``nav_rule``, stored in the sidecar). ``"clearance"`` (the shipped
policies): once the conflict has passed (no intruder detected, and the return probe
clear: :func:`hasim.pilots.clearance.clearance_mask`) the pilot flies back
to its planned track and level (:func:`hasim.pilots.clearance.clearance_actions`).
``"destination"`` (hasim 0.1): with nobody within the horizon in any direction
(:attr:`Observation.traffic` 0) and no intruder detected, :func:`navigation_actions`
picks the action that brings its commanded heading and pitch closest to the ideal
line to its destination. ``"off"``: the network decides everywhere. Without a rule,
the sign observation cannot tell "just after an avoidance" from "long after" and the
learned policies held their avoidance pitch for good (docs/pilots.md, "Known
limitations").

Ties between equal Q-values go to the lowest action index (``np.argmax``), so the
greedy policy is deterministic. An optional Boltzmann temperature (Q units, i.e.
reward units of paper eq 11) models bounded rationality: actions are then drawn with
probability proportional to ``exp(Q / T)`` from the run's generator.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Literal

import numpy as np

from hasim.dynamics.state import AircraftState
from hasim.pilots.actions import (
    N_ACTIONS,
    STRAIGHT,
)
from hasim.pilots.base import DecisionContext
from hasim.pilots.clearance import ClearanceParams, clearance_actions, clearance_mask
from hasim.pilots.encoding import EncodingMode, encode_all_actions
from hasim.pilots.greedy_table import (
    GreedyTable,
    all_action_inputs,
    build_table,
    memo_table,
    state_index,
)
from hasim.pilots.mlp import QFunction
from hasim.pilots.navigation import (
    DEFAULT_GOAL_ANGLE_RAD,
    in_goal_region,
    navigation_actions,
    navigation_mask,
)
from hasim.pilots.observation import Observation, ObservationParams
from hasim.types import BoolArray, FloatArray, Int8Array, IntArray
from hasim.units import nm_to_m

__all__ = [
    "DEFAULT_GOAL_ANGLE_RAD",
    "LEARNED_LEVELS",
    "NAV_RULES",
    "Level0Policy",
    "LevelKPolicy",
    "NavRule",
    "ValueTransform",
    "in_goal_region",
    "navigation_actions",
    "navigation_mask",
    "obs_params_for",
    "value_transform",
    "value_untransform",
]


LEARNED_LEVELS: tuple[int, ...] = (1, 2, 3)
"""Levels a learned (NFQ) policy can have: 1 and 2 ship, 3 is trainable (docs/pilots.md)."""
NavRule = Literal["off", "destination", "clearance"]
"""What a pilot flies where its network does not decide (module docstring)."""
NAV_RULES: tuple[str, ...] = ("off", "destination", "clearance")
ValueTransform = Literal["none", "sqrt"]
"""How the network output relates to Q: ``"none"`` (it is Q) or ``"sqrt"`` (it is h(Q))."""
_H_EPS: float = 1e-3
"""Linear term of the value rescaling h (Pohlen et al. 2018)."""


def value_transform(qv: FloatArray, kind: ValueTransform = "sqrt") -> FloatArray:
    """h(Q) = sign(Q) (sqrt(|Q| + 1) - 1) + eps Q (Pohlen et al. 2018), or Q for "none".

    h is odd and strictly increasing, so greedy actions are the same on h(Q) and Q.
    It compresses large costs (a loss of separation, hundreds of reward units) so that
    the network resolves the small differences between cruise actions (a few units).
    """
    if kind == "none":
        return qv
    out: FloatArray = np.sign(qv) * (np.sqrt(np.abs(qv) + 1.0) - 1.0) + _H_EPS * qv
    return out


def value_untransform(z: FloatArray, kind: ValueTransform = "sqrt") -> FloatArray:
    """Inverse of :func:`value_transform` (closed form)."""
    if kind == "none":
        return z
    e = _H_EPS
    root = (np.sqrt(1.0 + 4.0 * e * (np.abs(z) + 1.0 + e)) - 1.0) / (2.0 * e)
    out: FloatArray = np.sign(z) * (root * root - 1.0)
    return out


def _world_runs(world: IntArray) -> list[tuple[int, int]]:
    """[start, stop) of each run of equal values of a sorted world index (``np.nonzero``)."""
    cut = np.flatnonzero(world[1:] != world[:-1]) + 1
    edges = [0, *cut.tolist(), int(world.size)]
    return list(itertools.pairwise(edges))


def obs_params_for(horizon_nm: float) -> ObservationParams:
    """The default observation parameters with distance horizon ``horizon_nm`` (nm)."""
    if not (math.isfinite(horizon_nm) and horizon_nm > 0):
        raise ValueError(f"level-k: horizon must be a positive number of nm, got {horizon_nm}")
    return ObservationParams(horizon_m=nm_to_m(float(horizon_nm)))


class LevelKPolicy:
    """Greedy (or Boltzmann) pilot of a learned Q-function; implements ``PilotPolicy``.

    Args:
        q: the Q-function, Q(s, a) in reward units on the 15 inputs of ``encoding``.
        level: the level-k level (1 or 2).
        obs_params: observation parameters (their ``horizon_m`` is the distance horizon).
        encoding: network input mode, ``"sign"`` (paper) or ``"continuous"``.
        temperature: Boltzmann temperature in Q units; 0 (default) is greedy.
        goal_rule: fly straight in the goal region (:func:`in_goal_region`), where the
            Q-value of straight is known to be the best (0); the network decides
            everywhere else. On by default (it is how the policies are trained).
        goal_angle_rad: angle tolerance of the goal region, rad (:func:`in_goal_region`).
        nav_rule: ``"clearance"``, ``"destination"`` or ``"off"`` (module docstring;
            ``True``/``False`` are read as ``"destination"``/``"off"``). Off by
            default (a bare Q-function); the shipped policies store theirs.
        transform: the network output is Q (``"none"``) or h(Q) (``"sqrt"``, see
            :func:`value_transform`); :meth:`q_values` always returns Q.
        name: policy name (default ``"level{level}"``).
        meta: the sidecar metadata of a loaded policy (training config, validation ...).

    Attributes:
        name, level, obs_params, encoding, q, temperature, meta, goal_rule,
            goal_angle_rad, nav_rule, transform: as given.
        clearance: parameters of the clearance rule (the defaults of
            :class:`~hasim.pilots.clearance.ClearanceParams`; not stored in the sidecar).
        horizon_m: distance horizon, m.
        greedy_lookup: a greedy sign-encoded policy reads its actions from
            :meth:`greedy_table` instead of running the network (the same actions;
            False runs the network, the reference path).
    """

    def __init__(
        self,
        q: QFunction,
        level: int,
        obs_params: ObservationParams,
        encoding: EncodingMode = "sign",
        temperature: float = 0.0,
        name: str | None = None,
        meta: dict[str, Any] | None = None,
        goal_rule: bool = True,
        transform: ValueTransform = "none",
        goal_angle_rad: float = DEFAULT_GOAL_ANGLE_RAD,
        nav_rule: NavRule | bool = "off",
    ) -> None:
        if level not in LEARNED_LEVELS:
            raise ValueError(f"level-k: a learned policy has level 1, 2 or 3, got {level}")
        if encoding not in ("sign", "continuous"):
            raise ValueError(f"level-k: unknown encoding mode {encoding!r}")
        if not (math.isfinite(temperature) and temperature >= 0.0):
            raise ValueError(f"level-k: temperature must be >= 0, got {temperature}")
        self.q = q
        self.level = int(level)
        self.obs_params = obs_params
        self.encoding: EncodingMode = encoding
        self.temperature = float(temperature)
        self.goal_rule = bool(goal_rule)
        self.goal_angle_rad = float(goal_angle_rad)
        if isinstance(nav_rule, bool):
            nav_rule = "destination" if nav_rule else "off"
        if nav_rule not in NAV_RULES:
            raise ValueError(f"level-k: unknown navigation rule {nav_rule!r}")
        self.nav_rule: NavRule = nav_rule
        self.clearance = ClearanceParams()
        if transform not in ("none", "sqrt"):
            raise ValueError(f"level-k: unknown value transform {transform!r}")
        self.transform: ValueTransform = transform
        self.name = f"level{level}" if name is None else name
        self.meta: dict[str, Any] = {} if meta is None else meta
        self.greedy_lookup = True

    @property
    def horizon_m(self) -> float:
        """Distance horizon of the observation sector, m."""
        return self.obs_params.horizon_m

    def reset(self, state: AircraftState) -> None:
        """A static level-k pilot has no per-run memory."""

    def q_values(self, obs: Observation) -> FloatArray:
        """Q(s, a) of every action, reward units: fields (...) -> (..., 5)."""
        return value_untransform(
            self.q.value(encode_all_actions(obs, self.encoding)), self.transform
        )

    def act_from_obs(
        self, obs: Observation, rng: np.random.Generator | None = None, *, per_world: bool = False
    ) -> Int8Array:
        """Actions (...) int8 from observations: greedy, ties to the lowest action index.

        With a positive :attr:`temperature` the action is sampled from the softmax of
        ``Q / temperature`` (``rng`` is then required). With :attr:`goal_rule`, pilots
        in the goal region fly straight; the navigation rule then decides its pilots:
        ``"destination"``, those with nobody within the horizon fly
        :func:`navigation_actions`; ``"clearance"``, those
        :func:`~hasim.pilots.clearance.clearance_mask` selects fly back to their
        clearance (:func:`~hasim.pilots.clearance.clearance_actions`). A greedy policy
        runs the network only on the rows no rule decides (inactive rows: straight),
        world by world with ``per_world`` (see :meth:`_network`).
        """
        if self.temperature > 0.0:
            return self._rules(obs, self._choose(self.q_values(obs), rng))
        masks = self._masks(obs)
        rows = self._network_rows(obs.observer, masks)
        return self._rules(obs, self._network(obs, rows, rng, per_world), masks)

    def _masks(self, obs: Observation) -> tuple[BoolArray | None, BoolArray | None]:
        """Where the goal rule and where the navigation rule decide (None: rule off)."""
        goal = in_goal_region(obs, self.goal_angle_rad) if self.goal_rule else None
        nav = None
        if self.nav_rule == "destination":
            nav = navigation_mask(obs)
        elif self.nav_rule == "clearance":
            nav = clearance_mask(obs)
        return goal, nav

    def _network_rows(
        self, rows: BoolArray, masks: tuple[BoolArray | None, BoolArray | None]
    ) -> BoolArray:
        """``rows`` without the pilots a rule decides (``masks`` from :meth:`_masks`)."""
        for m in masks:
            if m is not None:
                rows = rows & ~m
        return rows

    def _network(
        self,
        obs: Observation,
        rows: BoolArray,
        rng: np.random.Generator | None,
        per_world: bool = False,
    ) -> Int8Array:
        """The network's actions on ``rows``; straight elsewhere.

        ``per_world``: evaluate the network world by world (``rows`` is (W, N)). A BLAS
        matrix product does not give a row the same bits in every batch size, so
        batched independent runs (:func:`hasim.sim.engine.simulate_worlds`) need it for
        each world's actions to be those of its run alone. Off, one product for all rows
        (Monte Carlo encounter batches, whose worlds are one study). A greedy
        sign-encoded policy looks its actions up in :meth:`greedy_table` instead (the
        actions any batch gives, :mod:`hasim.pilots.greedy_table`), unless a row falls
        on an unsure state or outside the sign values: then the network runs as above.
        """
        out = np.full(rows.shape, STRAIGHT, dtype=np.int8)
        idx = np.nonzero(rows)
        if (
            idx[0].size
            and self.greedy_lookup
            and self.temperature == 0.0
            and self.encoding == "sign"
        ):
            s, ok = state_index(obs, idx)
            if ok:
                act = self.greedy_table().actions[s]
                if int(act.min()) >= 0:  # no row on an unsure state
                    out[idx] = act
                    return out
        if idx[0].size:
            x = encode_all_actions(obs, self.encoding)[idx]
            if per_world:
                qv = np.concatenate([self.q.value(x[a:b]) for a, b in _world_runs(idx[0])])
            else:
                qv = self.q.value(x)
            out[idx] = self._choose(value_untransform(qv, self.transform), rng)
        return out

    def greedy_table(self) -> GreedyTable:
        """The greedy action of every sign-encoded state (:mod:`hasim.pilots.greedy_table`).

        Built from the network as it is now (keyed by its exact parameters and scaling,
        so a network trained further gets a new table) and shared within the process.
        """
        sc = self.q.scaling
        key = b"".join(
            [
                self.q.mlp.params.tobytes(),
                np.asarray(sc.x_offset, np.float64).tobytes(),
                np.asarray(sc.x_scale, np.float64).tobytes(),
                np.float64(sc.q_scale).tobytes(),
                self.transform.encode(),
            ]
        )

        def make() -> GreedyTable:
            z = self.q.value(all_action_inputs())
            return build_table(z, value_untransform(z, self.transform))

        return memo_table(key, make)

    def _rules(
        self,
        obs: Observation,
        act: Int8Array,
        masks: tuple[BoolArray | None, BoolArray | None] | None = None,
    ) -> Int8Array:
        """Apply the goal and navigation rules to the network's actions."""
        goal, mask = self._masks(obs) if masks is None else masks
        if goal is not None:
            act = np.where(goal, STRAIGHT, act).astype(np.int8)
        if mask is None:
            return act
        if self.nav_rule == "destination":
            act = np.where(mask, navigation_actions(obs), act).astype(np.int8)
        elif self.nav_rule == "clearance":
            if np.any(mask):
                guide = clearance_actions(obs, self.clearance)
                act = np.where(mask, guide, act).astype(np.int8)
        return act

    def _choose(self, qv: FloatArray, rng: np.random.Generator | None) -> Int8Array:
        """Greedy or Boltzmann actions from Q-values (..., 5)."""
        if self.temperature == 0.0:
            greedy: Int8Array = np.argmax(qv, axis=-1).astype(np.int8)
            return greedy
        if rng is None:
            raise ValueError("level-k: a Boltzmann policy (temperature > 0) needs an rng")
        z = np.exp((qv - qv.max(axis=-1, keepdims=True)) / self.temperature)
        cdf = np.cumsum(z / z.sum(axis=-1, keepdims=True), axis=-1)
        u = rng.random((*qv.shape[:-1], 1))
        drawn: Int8Array = np.minimum((u >= cdf).sum(axis=-1), N_ACTIONS - 1).astype(np.int8)
        return drawn

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """``act_from_obs`` of the (shared, cached) observation of this instant.

        The network runs only on the rows of ``ctx.controlled`` that no rule decides
        (the rows not controlled are returned as straight and ignored by the engine);
        greedy results there equal :meth:`act_from_obs`.
        """
        obs = ctx.observation(self.obs_params)
        masks = self._masks(obs)
        rows = self._network_rows(ctx.controlled, masks)
        return self._rules(obs, self._network(obs, rows, ctx.rng, ctx.per_world), masks)

    def __repr__(self) -> str:
        nm = self.horizon_m / nm_to_m(1.0)
        return f"LevelKPolicy(level={self.level}, horizon_nm={nm:g}, encoding={self.encoding!r})"


class Level0Policy:
    """Level-0 with the :class:`LevelKPolicy` API: always straight (paper III-A).

    Args:
        obs_params: observation parameters (only carried, so that every level of a
            dynamic rule exposes the same attributes; level-0 never looks).
    """

    level: int = 0
    encoding: EncodingMode = "sign"

    def __init__(self, obs_params: ObservationParams | None = None) -> None:
        self.name = "level0"
        self.obs_params = ObservationParams() if obs_params is None else obs_params

    @property
    def horizon_m(self) -> float:
        """Distance horizon, m (unused by level-0)."""
        return self.obs_params.horizon_m

    def reset(self, state: AircraftState) -> None:
        """Level-0 has no memory."""

    def act_from_obs(
        self, obs: Observation, rng: np.random.Generator | None = None, *, per_world: bool = False
    ) -> Int8Array:
        """Always :data:`~hasim.pilots.actions.STRAIGHT`, shape of the observation fields."""
        return np.full(obs.status.shape, STRAIGHT, dtype=np.int8)

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """Always straight (no observation is computed)."""
        return np.full(ctx.controlled.shape, STRAIGHT, dtype=np.int8)
