"""Gymnasium ``Env`` for one trainee among policy-flown others (docs/env.md).

The level-k training set-up (paper III-A; :mod:`hasim.pilots.training.env`): the
trainee is one manned aircraft (the encounter's ownship by default); every other
manned aircraft flies ``others`` (e.g. ``"level0"`` to train level 1, ``"level1"``
to train level 2). Observation: the 11 network inputs (``Box`` in [-1, 1]); action:
``Discrete(5)``; reward: paper eq 11. ``terminated`` when the trainee's aircraft
finishes or leaves the box, ``truncated`` when the episode's time is over (an
encounter: its last CPA time plus ``tail_s``, 60 s as in training).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from hasim.dynamics.state import MANNED
from hasim.env.core import EnvConfig, EnvCore
from hasim.env.parallel import infos_of, observation_box
from hasim.pilots.actions import N_ACTIONS

__all__ = ["HasimSingleAgentEnv"]


class HasimSingleAgentEnv(gym.Env[NDArray[Any], np.int64]):
    """One trainee's view of a hasim episode (module doc)."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(self, config: EnvConfig, agent: str | None = None) -> None:
        if agent is None:
            agent = "own" if config.source == "encounter" else _first_manned(config)
        config = dataclasses.replace(config, agents=(agent,))
        self.core = EnvCore(config)
        self.agent = self.core.preview_agents()[0]
        self.observation_space = observation_box()
        self.action_space = spaces.Discrete(N_ACTIONS)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[Any], dict[str, Any]]:
        """Start an episode (``seed`` re-seeds the environment's generator)."""
        super().reset(seed=seed)
        out = self.core.reset(seed)
        return out.obs[0].copy(), infos_of(out, 0)

    def step(self, action: Any) -> tuple[NDArray[Any], float, bool, bool, dict[str, Any]]:
        """One decision period with the trainee's ``action`` (0..4)."""
        if not self.action_space.contains(action):
            raise ValueError(
                f"env: action must be an integer in 0..{N_ACTIONS - 1}, got {action!r}"
            )
        out = self.core.step(np.array([int(action)], np.int64))
        term = bool(out.terminated[0])
        trunc = bool(out.truncated[0]) and not term
        return out.obs[0].copy(), float(out.reward[0]), term, trunc, infos_of(out, 0)


def _first_manned(config: EnvConfig) -> str:
    scene = EnvCore(dataclasses.replace(config, agents="manned")).preview_scene()
    return scene.ids[int(np.flatnonzero(scene.state.kind[0] == MANNED)[0])]
