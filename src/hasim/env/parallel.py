"""PettingZoo ``ParallelEnv`` over :class:`hasim.env.core.EnvCore` (docs/env.md).

Agents are the manned aircraft's ids (``own``, ``intruder1`` in an encounter; the
scenario's ids otherwise); each observes the paper's 11 network inputs (a ``Box`` in
[-1, 1]) and plays one of the five actions (``Discrete(5)``: left, straight, right,
up, down) per decision period. An agent leaves :attr:`agents` when its aircraft
finishes or leaves the box (terminated) or the episode's time is over (truncated).
Infos carry the simulated time, eq 11's components of the step and ``los`` (the
aircraft was in loss of separation at some engine step of it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from hasim.env.core import EnvConfig, EnvCore, StepOut
from hasim.pilots.actions import N_ACTIONS, STRAIGHT
from hasim.pilots.encoding import STATE_DIM
from hasim.pilots.training.reward import COMPONENT_NAMES
from hasim.types import FloatArray

__all__ = ["HasimParallelEnv", "observation_box"]


def observation_box() -> spaces.Box:
    """The observation space: 11 inputs in [-1, 1] (float64; paper III-B)."""
    return spaces.Box(-1.0, 1.0, (STATE_DIM,), np.float64)


def infos_of(out: StepOut, k: int) -> dict[str, Any]:
    """Agent ``k``'s info: the simulated time, eq 11's components of the step and
    whether the aircraft was in loss of separation during it."""
    comps = {name: float(out.components[k, j]) for j, name in enumerate(COMPONENT_NAMES)}
    return {"t_s": float(out.t_s), "reward_components": comps, "los": bool(out.los[k])}


class HasimParallelEnv(ParallelEnv[str, FloatArray, int]):
    """The hasim airspace as a PettingZoo parallel environment (module doc)."""

    metadata: dict[str, Any] = {"name": "hasim_v0", "render_modes": []}  # noqa: RUF012

    def __init__(self, config: EnvConfig) -> None:
        self.core = EnvCore(config)
        self.possible_agents = list(self.core.preview_agents())
        self.agents: list[str] = []
        self._obs_space = {a: observation_box() for a in self.possible_agents}
        self._act_space = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        self.render_mode = None

    def observation_space(self, agent: str) -> spaces.Box:
        """The same Box object for an agent at every call."""
        return self._obs_space[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        """The same Discrete(5) object for an agent at every call."""
        return self._act_space[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, FloatArray], dict[str, dict[str, Any]]]:
        """Start an episode (``seed``: the environment's generator; else it goes on)."""
        out = self.core.reset(seed)
        ids = self.core.agent_ids
        if list(ids) != self.possible_agents:  # fixed by the configuration (a bug if not)
            raise RuntimeError(f"env: agents changed between episodes: {ids}")
        self.agents = list(ids)
        obs = {a: out.obs[k].copy() for k, a in enumerate(ids)}
        return obs, {a: infos_of(out, k) for k, a in enumerate(ids)}

    def step(
        self, actions: dict[str, int]
    ) -> tuple[
        dict[str, FloatArray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """One decision period; every live agent needs an action (0..4)."""
        if not self.agents:
            self.core.require_episode()
            raise RuntimeError("env: the episode is over; call reset()")
        live = list(self.agents)
        missing = [a for a in live if a not in actions]
        if missing:
            raise ValueError(f"env: no action for agent(s) {', '.join(missing)}")
        unknown = [a for a in actions if a not in live]
        if unknown:
            raise ValueError(f"env: action for agent(s) not live: {', '.join(map(str, unknown))}")
        ids = self.core.agent_ids
        act = np.full(len(ids), STRAIGHT, np.int64)
        for k, a in enumerate(ids):
            if a in actions:
                act[k] = int(actions[a])
        out = self.core.step(act)
        index = {a: k for k, a in enumerate(ids)}
        obs = {a: out.obs[index[a]].copy() for a in live}
        rew = {a: float(out.reward[index[a]]) for a in live}
        term = {a: bool(out.terminated[index[a]]) for a in live}
        trunc = {a: bool(out.truncated[index[a]]) and not term[a] for a in live}
        infos = {a: infos_of(out, index[a]) for a in live}
        self.agents = [a for a in live if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, infos

    def state(self) -> FloatArray:
        """Global state: every aircraft's position (m) and velocity (m/s), (N, 6)."""
        st = self.core.run.state
        out: FloatArray = np.concatenate([st.pos[0], st.vel[0]], axis=-1)
        return out

    def close(self) -> None:
        """Nothing to release."""
