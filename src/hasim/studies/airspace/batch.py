"""The ``"airspace"`` run kind of the study runner, and its batched path.

:data:`AIRSPACE_RUN` executes one run (:func:`hasim.studies.airspace.run.simulate_airspace`)
or several seeds of one config as worlds of one engine call
(:func:`simulate_airspace_batch`, :mod:`hasim.runner.batching`): every seed keeps its
own traffic, levels and auto duration, and each summary equals the one-run summary
of that seed bit for bit (``tests/test_batch.py``), apart from ``timings``.

Runs that differ only where the simulation cannot see it share their worlds
(:func:`simulation_config`, :func:`simulate_airspace_runs`): in ``manned`` mode nobody
is equipped with sense and avoid, so the resolver is never called and the runs of one
seed under every resolver are one simulation; each run's summary still names its own
resolver. The references of a study's seeds are computed once, before its batches
(:class:`hasim.runner.batching.PreparingRunKind`: :func:`reference_worlds`), and
handed to each batch that needs them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hasim.runner.batching import world_bytes_estimate
from hasim.runner.runs import canonical_json
from hasim.studies.airspace.interaction import REFERENCES, encounter_tracker, world_references
from hasim.studies.airspace.reference import WorldReference
from hasim.studies.airspace.run import (
    AirspaceRunConfig,
    Expanded,
    expand,
    parse_airspace_run,
    simulate_airspace,
)
from hasim.studies.airspace.summary import reference_config, reference_key, run_summary

__all__ = [
    "AIRSPACE_RUN",
    "reference_worlds",
    "simulate_airspace_batch",
    "simulate_airspace_runs",
    "simulation_config",
]


def simulation_config(cfg: AirspaceRunConfig) -> dict[str, Any]:
    """The config as its simulation sees it (JSON): without ``resolver`` in ``manned``
    mode, where no aircraft is equipped (:func:`hasim.studies.airspace.levels.apply_mode`),
    so every resolver gives the same bits (tested)."""
    data: dict[str, Any] = cfg.model_dump(mode="json", exclude_none=True)
    if cfg.mode == "manned":
        data.pop("resolver", None)
    return data


def simulate_airspace_batch(cfg: AirspaceRunConfig, seeds: Sequence[int]) -> list[dict[str, Any]]:
    """The summaries of (cfg, seed) for every seed, simulated as worlds of one call.

    Each equals :func:`simulate_airspace`'s summary of that seed (the same bits,
    :func:`hasim.sim.engine.simulate_worlds`; every world keeps its own auto
    duration), apart from ``timings``: the batch's wall times, with ``batch_worlds``.
    Without trajectories or snapshots (run those one by one).

    Raises:
        hasim.io.UserError: the trained pilots cannot be loaded.
        ValueError: the seeds' worlds differ in their number of aircraft.
    """
    return simulate_airspace_runs([(cfg, s) for s in seeds])


def _worlds(
    cfg: AirspaceRunConfig, seeds: Sequence[int]
) -> tuple[list[Expanded], Any, list[float]]:
    """The seeds' expanded runs, their worlds built as one batch, and each one's duration, s.

    Raises:
        ValueError: the seeds' worlds differ in their number of aircraft.
    """
    from hasim.scenarios.build import build_batch

    exps = [expand(cfg, s) for s in seeds]
    built = build_batch([e.scenario for e in exps], own_durations=True)
    if len({len([i for i in ids if not i.startswith("_pad")]) for ids in built.world_ids}) > 1:
        raise ValueError("airspace batch: the seeds' worlds differ in their number of aircraft")
    return exps, built, [e.scenario.sim.duration_s for e in exps]


def reference_worlds(cfg: AirspaceRunConfig, seeds: Sequence[int]) -> list[WorldReference]:
    """The reference of (cfg, seed) for every seed (what :func:`simulate_airspace_runs`
    computes first; the seeds' reference runs as worlds of one call, from this process's
    memo where it has them)."""
    _, built, durations = _worlds(cfg, seeds)
    keys = [reference_key(cfg, s) for s in seeds]
    return world_references(
        built.state, built.plan, built.params, cfg.levels.horizon_nm, durations, keys
    )


def simulate_airspace_runs(runs: Sequence[tuple[AirspaceRunConfig, int]]) -> list[dict[str, Any]]:
    """The summary of every run (cfg, seed), each distinct seed simulated once.

    The configs must share one :func:`simulation_config`; the worlds are the distinct
    seeds, in order of first appearance, flown from the first run's config, and each
    run's summary is :func:`run_summary` of its own config on its seed's world:
    equal to :func:`simulate_airspace`'s (``timings`` aside), as
    :func:`simulate_airspace_batch`'s.

    Raises:
        ValueError: the configs differ in their simulation config, or as
            :func:`simulate_airspace_batch`.
    """
    from hasim.sim.engine import simulate_worlds

    if len({canonical_json(simulation_config(c)) for c, _ in runs}) > 1:
        raise ValueError("airspace batch: the runs differ in more than the seed and aliases")
    cfg = runs[0][0]
    seeds = list(dict.fromkeys(s for _, s in runs))
    t0 = time.perf_counter()
    exps, built, durations = _worlds(cfg, seeds)
    t1 = time.perf_counter()
    keys = [reference_key(cfg, s) for s in seeds]
    tracker = encounter_tracker(
        built.state, built.plan, built.params, cfg.levels.horizon_nm, durations, keys
    )
    t_ref = time.perf_counter()
    rng = np.random.default_rng(0)  # not drawn from (simulate_worlds checks)
    results = simulate_worlds(
        built.state, built.plan, built.params, built.pilots, rng, durations, tracker
    )
    t2 = time.perf_counter()
    timings = {
        "batch_worlds": len(seeds),
        "expand_build_s": round(t1 - t0, 6),
        "reference_s": round(t_ref - t1, 6),
        "simulate_s": round(t2 - t_ref, 6),
        "sim_s_per_wall_s": round(sum(durations) / (t2 - t_ref), 3) if t2 > t_ref else None,
        **{f"{k}_s": round(v, 6) for k, v in results[0].timings_s.items()},
    }
    world = {s: w for w, s in enumerate(seeds)}
    out = []
    for c, s in runs:  # what run_summary reads of exp the simulation config fixes
        w = world[s]
        ids = built.world_ids[w]
        out.append(run_summary(c, s, exps[w], ids, results[w], tracker.world(w, ids), timings))
    return out


class _AirspaceRun:
    """The ``"airspace"`` run kind of the study runner (:class:`hasim.runner.runs.RunKind`)."""

    def validate(self, data: Mapping[str, Any], source: str) -> dict[str, Any]:
        cfg = parse_airspace_run(data, source)
        resolved: dict[str, Any] = cfg.model_dump(mode="json", exclude_none=True)
        return resolved

    def execute(
        self, data: Mapping[str, Any], seed: int, trajectory_path: Path | None
    ) -> dict[str, Any]:
        cfg = parse_airspace_run(data, f"airspace run seed {seed}")
        return simulate_airspace(cfg, seed, trajectory_path=trajectory_path).summary

    def execute_batch(self, data: Mapping[str, Any], seeds: Sequence[int]) -> list[dict[str, Any]]:
        cfg = parse_airspace_run(data, f"airspace batch seeds {list(seeds)}")
        return simulate_airspace_batch(cfg, seeds)

    def simulation_config(self, data: Mapping[str, Any]) -> dict[str, Any]:
        return simulation_config(parse_airspace_run(data, "airspace run"))

    def execute_shared(
        self, datas: Sequence[Mapping[str, Any]], seeds: Sequence[int]
    ) -> list[dict[str, Any]]:
        runs = [
            (parse_airspace_run(d, f"airspace run seed {s}"), s)
            for d, s in zip(datas, seeds, strict=True)
        ]
        return simulate_airspace_runs(runs)

    def preparation(self, data: Mapping[str, Any], seed: int) -> tuple[str, str] | None:
        cfg = parse_airspace_run(data, "airspace run")
        return canonical_json(reference_config(cfg)), reference_key(cfg, seed)

    def prepare(self, data: Mapping[str, Any], seeds: Sequence[int]) -> list[Any]:
        return reference_worlds(parse_airspace_run(data, "airspace references"), seeds)

    def execute_prepared(
        self,
        datas: Sequence[Mapping[str, Any]],
        seeds: Sequence[int],
        prepared: Mapping[str, Any],
    ) -> list[dict[str, Any]]:
        for key, ref in prepared.items():  # this process's memo holds them from now on
            REFERENCES.put(key, ref)
        return self.execute_shared(datas, seeds)

    def world_bytes(self, data: Mapping[str, Any]) -> int:
        t = parse_airspace_run(data, "airspace run").traffic
        return world_bytes_estimate(t.n_manned + t.uas.count)


AIRSPACE_RUN = _AirspaceRun()
"""Run kind ``"airspace"``: ``(AirspaceRunConfig dict, seed) -> summary``."""
