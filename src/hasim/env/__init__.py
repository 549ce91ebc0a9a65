"""Reinforcement-learning environments over the engine (docs/env.md; extra ``rl``).

* :func:`parallel_env`: a PettingZoo ``ParallelEnv``, one agent per manned pilot;
* :func:`single_agent_env`: a Gymnasium ``Env`` for one trainee among policy-flown
  others (the level-k training set-up, paper III-A).

Both are thin shells over :class:`hasim.env.core.EnvCore` (numpy only), which steps
the engine of ``hasim run`` one decision period at a time. PettingZoo and Gymnasium
are imported only when an environment is made.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hasim.env.core import EnvConfig, EnvCore, GivenActions, StepOut
from hasim.io import UserError

if TYPE_CHECKING:
    from hasim.env.parallel import HasimParallelEnv
    from hasim.env.single import HasimSingleAgentEnv

__all__ = [
    "GYM_ID",
    "EnvConfig",
    "EnvCore",
    "GivenActions",
    "RlExtraMissingError",
    "StepOut",
    "parallel_env",
    "single_agent_env",
]


class RlExtraMissingError(UserError, ImportError):
    """PettingZoo or Gymnasium is not installed (one-line message naming the extra)."""


def _need(module: str) -> None:
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise RlExtraMissingError(
            f"hasim.env needs {module}: pip install 'hasim[rl]' (pettingzoo, gymnasium)"
        )


def parallel_env(scenario: Any = "encounter", **options: Any) -> HasimParallelEnv:
    """A PettingZoo ``ParallelEnv`` of ``scenario`` (:class:`EnvConfig` fields as options).

    Example: ``parallel_env()`` (the paper's single encounter, two learning pilots),
    ``parallel_env("airspace")`` (188 pilots among 3 SAA-flown UAS),
    ``parallel_env("crossing.toml", agents=["OWN"], others="level1")``.
    """
    _need("pettingzoo")
    from hasim.env.parallel import HasimParallelEnv

    return HasimParallelEnv(EnvConfig(scenario=scenario, **options))


def single_agent_env(
    scenario: Any = "encounter", *, agent: str | None = None, **options: Any
) -> HasimSingleAgentEnv:
    """A Gymnasium ``Env`` for one trainee (``agent``; default the encounter's ownship,
    else the first manned aircraft) among the others (``others``: their pilot)."""
    _need("gymnasium")
    from hasim.env.single import HasimSingleAgentEnv

    options.setdefault("tail_s", 60.0)  # the training episodes' tail (TrainConfig.tail_s)
    return HasimSingleAgentEnv(EnvConfig(scenario=scenario, **options), agent)


GYM_ID = "hasim/Encounter-v0"
"""``gymnasium.make(GYM_ID, **options)`` is :func:`single_agent_env` (registered when
:mod:`hasim.env` is imported with Gymnasium installed)."""


def _register() -> None:
    import importlib.util

    if importlib.util.find_spec("gymnasium") is None:
        return
    import gymnasium

    if GYM_ID not in gymnasium.registry:
        gymnasium.register(GYM_ID, entry_point="hasim.env:single_agent_env")


_register()
