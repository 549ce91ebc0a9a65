"""The worlds an environment episode flies (docs/env.md): encounter, airspace, a file.

Each builder returns a :class:`Scene`: one world (W = 1) of the engine, its aircraft
ids, the policies of the aircraft that are not agents, and the generator the engine
draws from. The three sources:

* ``"encounter"``: the paper's single encounter (paper IV-A; DESIGN 8.1): one ownship
  ``own`` and ``n_intruders`` intruders ``intruder1``... drawn by
  :func:`hasim.scenarios.encounters.generate_encounters` from the environment's
  generator; no SAA; the episode lasts the last CPA time plus ``tail_s``, in whole
  decision periods plus one (the length of the level-k validation runs,
  :func:`hasim.pilots.training.env.run_pair`).
* ``"airspace"``: the crowded airspace of the responsibility study (paper II; 188
  manned aircraft, 3 UAS flown by their SAA): :func:`hasim.studies.airspace.run.expand`
  of the given :class:`~hasim.studies.airspace.run.AirspaceRunConfig` and a run seed,
  so ``reset(seed=s)`` flies the study's run ``s`` (same traffic, level assignment,
  duration and engine generator).
* a scenario file (path) or a validated :class:`~hasim.scenarios.schema.ScenarioConfig`:
  built as ``hasim run`` builds it; the engine generator is the environment's, so
  ``reset(seed=s)`` draws what ``hasim run --seed s`` draws.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.pilots.base import PilotPolicy
from hasim.scenarios.encounters import EncounterParams, generate_encounters
from hasim.scenarios.schema import ScenarioConfig
from hasim.sim.params import SimParams
from hasim.studies.airspace.run import AirspaceRunConfig
from hasim.types import IntArray

Kernels = Literal["numpy", "compiled"]
"""The engine's kernel paths (:attr:`hasim.sim.params.SimParams.kernels`)."""

__all__ = ["Kernels", "Scene", "airspace_scene", "encounter_scene", "file_scene", "load_file"]


@dataclass(frozen=True)
class Scene:
    """One world to fly (module doc).

    Attributes:
        state: initial state, W = 1.
        plan: flight plans.
        params: simulation parameters (``duration_s`` is the episode's length).
        ids: aircraft id of every slot.
        policies: the scenario's own pilot policies.
        assignment: (1, N) index into ``policies`` of every slot, -1 for none (UAS).
        rng: the generator the engine draws from.
        run_seed: the airspace run seed (None for the other sources).
    """

    state: AircraftState
    plan: FlightPlan
    params: SimParams
    ids: tuple[str, ...]
    policies: tuple[PilotPolicy, ...]
    assignment: IntArray
    rng: np.random.Generator
    run_seed: int | None = None


def encounter_scene(
    rng: np.random.Generator,
    n_intruders: int,
    tail_s: float,
    params: EncounterParams | None,
    kernels: Kernels | None,
) -> Scene:
    """A random encounter from ``rng`` (module doc); every aircraft level-0 until assigned."""
    from hasim.pilots.level0 import Level0
    from hasim.pilots.training.env import episode_duration_s

    enc = generate_encounters(1, rng, params, n_intruders=n_intruders)
    duration = episode_duration_s(enc.t_cpa_s + tail_s, SimParams(saa_equipped="none"))
    sim = SimParams(
        saa_equipped="none",
        duration_s=duration,
        kernels="numpy" if kernels is None else kernels,
    )
    ids = ("own", *(f"intruder{k}" for k in range(1, n_intruders + 1)))
    assign = np.zeros(enc.state.active.shape, np.int64)
    return Scene(enc.state, enc.plan, sim, ids, (Level0(),), assign, rng)


def airspace_scene(cfg: AirspaceRunConfig, run_seed: int) -> Scene:
    """The responsibility study's run ``run_seed`` of ``cfg`` (module doc)."""
    from hasim.scenarios.build import build_scenario
    from hasim.studies.airspace.run import expand

    exp = expand(cfg, run_seed)
    built = build_scenario(exp.scenario)
    return Scene(
        built.state,
        built.plan,
        built.params,
        built.ids,
        built.pilots.policies,
        built.pilots.assignment,
        np.random.default_rng(exp.engine_seed),
        run_seed,
    )


def load_file(scenario: str | Path | ScenarioConfig) -> ScenarioConfig:
    """A scenario config from a path (validated, :func:`hasim.scenarios.loader.load_scenario`)."""
    if isinstance(scenario, ScenarioConfig):
        return scenario
    from hasim.scenarios.loader import load_scenario

    return load_scenario(Path(scenario))


def file_scene(cfg: ScenarioConfig, rng: np.random.Generator, kernels: Kernels | None) -> Scene:
    """The scenario as ``hasim run`` builds it; the engine draws from ``rng``."""
    import dataclasses

    from hasim.runner.batching import check_fits
    from hasim.scenarios.build import build_scenario

    built = build_scenario(cfg)
    check_fits(built.state.n_aircraft, built.state.n_worlds, cfg.name or "scenario")
    params = built.params if kernels is None else dataclasses.replace(built.params, kernels=kernels)
    return Scene(
        built.state,
        built.plan,
        params,
        built.ids,
        built.pilots.policies,
        built.pilots.assignment,
        rng,
    )
