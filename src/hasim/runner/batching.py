"""World-batched execution of a study's runs (issue 13, "world-batched studies").

Runs that differ only in their seed share N, dt and the parameters, so they can be
simulated as W worlds of one :func:`hasim.sim.engine.simulate_worlds` call: the
interpreter's per-step overhead (~100 numpy calls on a few hundred elements at 191
aircraft) is paid once for W runs. Each world's summary is the one the run gives on
its own, bit for bit; the run ids, files and Parquet rows do not change
(``tests/test_batch.py``). Only the ``timings`` entry of a summary (the wall times,
not a result) is the batch's, with ``batch_worlds``.

* :func:`batch_key`: runs with equal keys may share a batch (scenario runs: the
  config without ``sim.seed``; runs of a :class:`BatchRunKind`: the config; of a
  :class:`SharingRunKind`: the config as its simulation sees it).
* :func:`plan_batches`: the pending runs grouped by key and cut into batches of at
  most ``batch`` worlds (:func:`auto_batch_size` from the memory and the workers).
  Runs of one key and one seed are one world: a :class:`SharingRunKind` simulates
  it once and gives each run its own summary (in a responsibility study, the
  ``manned`` mode's runs of one seed under every resolver, which nothing resolves).
* :func:`plan_preparations`: what the batches of a :class:`PreparingRunKind` need
  computed first (the airspace runs' reference runs, which every mode and resolver of
  a seed shares): one task per group of seeds, run before the batches, so that each
  value is computed once and not once per worker that meets it.
* :func:`execute_batch`: one batch, validated and id-checked like
  :func:`hasim.runner.runs.execute_run`.

Runs that record trajectories, and policies that draw random numbers
(:class:`hasim.sim.engine.RandomDrawError`), run one by one.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hasim.io import UserError
from hasim.runner.runs import DEFAULT_KIND, RunKind, RunSpec, canonical_json, get_run_kind
from hasim.scenarios.schema import ScenarioConfig

__all__ = [
    "AUTO_MAX_WORLDS",
    "BatchRunKind",
    "PreparingRunKind",
    "SharingRunKind",
    "auto_batch_size",
    "batch_key",
    "check_fits",
    "execute_batch",
    "plan_batches",
    "plan_preparations",
    "preparation_keys",
    "prepare",
    "simulate_configs",
    "world_bytes",
    "world_bytes_estimate",
    "world_count",
]

AUTO_MAX_WORLDS: int = 16
"""Most worlds per batch when the size is chosen automatically (the gain levels off:
docs/benchmarks.md, "World batching")."""


@runtime_checkable
class BatchRunKind(RunKind, Protocol):
    """A run kind that can execute several seeds of one config in one call (W worlds)."""

    def execute_batch(self, data: Mapping[str, Any], seeds: Sequence[int]) -> list[dict[str, Any]]:
        """The summary of (``data``, seed) for every seed: each equal to ``execute``'s
        without trajectories (``timings`` aside, which is the batch's)."""
        ...

    def world_bytes(self, data: Mapping[str, Any]) -> int:
        """Estimated memory of one world of this config in a batch, bytes."""
        ...


@runtime_checkable
class SharingRunKind(BatchRunKind, Protocol):
    """A batchable run kind whose configs can differ in fields its simulation ignores.

    Runs whose :meth:`simulation_config` and seed are equal are simulated once (one
    world of the batch); each still gets the summary its own config gives alone.
    """

    def simulation_config(self, data: Mapping[str, Any]) -> dict[str, Any]:
        """The validated config without what cannot change the simulation."""
        ...

    def execute_shared(
        self, datas: Sequence[Mapping[str, Any]], seeds: Sequence[int]
    ) -> list[dict[str, Any]]:
        """The summary of every run (``datas[i]``, ``seeds[i]``), all of one
        :meth:`simulation_config`: each equal to ``execute``'s (``timings`` aside), each
        distinct seed simulated once."""
        ...


@runtime_checkable
class PreparingRunKind(SharingRunKind, Protocol):
    """A sharing run kind whose runs need a value that runs of other configs share,
    computed before the batches (:func:`plan_preparations`)."""

    def preparation(self, data: Mapping[str, Any], seed: int) -> tuple[str, str] | None:
        """``(group, key)`` of the value the run needs (None: nothing): runs with equal
        keys need the same value, and the values of one group's seeds can be computed
        in one :meth:`prepare` call."""
        ...

    def prepare(self, data: Mapping[str, Any], seeds: Sequence[int]) -> list[Any]:
        """The value of each seed for the runs of ``data``'s group (any run of it)."""
        ...

    def execute_prepared(
        self,
        datas: Sequence[Mapping[str, Any]],
        seeds: Sequence[int],
        prepared: Mapping[str, Any],
    ) -> list[dict[str, Any]]:
        """:meth:`execute_shared` with the values already computed (by key; a missing
        one is computed as without them); the same summaries."""
        ...


def preparation_keys(specs: Sequence[RunSpec]) -> list[tuple[str, str, int, RunSpec]]:
    """``(group, key, seed, spec)`` of every run of a :class:`PreparingRunKind` that
    needs a value."""
    out = []
    for s in specs:
        kind = get_run_kind(s.kind) if s.kind != DEFAULT_KIND else None
        if isinstance(kind, PreparingRunKind):
            prep = kind.preparation(json.loads(s.config_json), s.seed)
            if prep is not None:
                out.append((prep[0], prep[1], s.seed, s))
    return out


def plan_preparations(
    specs: Sequence[RunSpec], batch: int
) -> list[tuple[str, str, tuple[int, ...], tuple[str, ...]]]:
    """The preparation tasks of ``specs``: ``(kind, config JSON, seeds, keys)``, each key
    once, a group's seeds cut into tasks of at most ``batch`` seeds (near-equal sizes)."""
    groups: dict[str, tuple[RunSpec, dict[int, str]]] = {}
    for group, key, seed, spec in preparation_keys(specs):
        groups.setdefault(group, (spec, {}))[1].setdefault(seed, key)
    out = []
    for spec, keyed in groups.values():
        seeds = list(keyed)
        n = math.ceil(len(seeds) / max(1, batch))
        size, extra = divmod(len(seeds), n)
        start = 0
        for k in range(n):
            stop = start + size + (1 if k < extra else 0)
            part = seeds[start:stop]
            out.append((spec.kind, spec.config_json, tuple(part), tuple(keyed[s] for s in part)))
            start = stop
    return out


def prepare(task: tuple[str, str, tuple[int, ...], tuple[str, ...]]) -> dict[str, Any]:
    """One task of :func:`plan_preparations`: its values by key ({} when it fails: the
    batches then compute them, and record any error per run)."""
    kind_name, config_json, seeds, keys = task
    try:
        kind = get_run_kind(kind_name)
        assert isinstance(kind, PreparingRunKind)
        data = kind.validate(json.loads(config_json), f"preparation of seeds {list(seeds)}")
        values = kind.prepare(data, seeds)
    except Exception:
        return {}
    return dict(zip(keys, values, strict=True))


def simulate_configs(cfg: ScenarioConfig, seeds: Sequence[int]) -> list[dict[str, Any]]:
    """:func:`hasim.runner.runs.simulate_config` of ``cfg`` for every seed, as one call.

    Raises:
        hasim.sim.engine.RandomDrawError: a pilot policy drew random numbers (the
            seeds must then run one by one).
    """
    from hasim.runner.runs import with_seed
    from hasim.scenarios.build import build_batch
    from hasim.sim.engine import simulate_worlds

    cfgs = [with_seed(cfg, s) for s in seeds]
    built = build_batch(cfgs)
    durations = [c.sim.duration_s for c in cfgs]
    rng = np.random.default_rng(0)  # must not be drawn from (simulate_worlds checks)
    results = simulate_worlds(built.state, built.plan, built.params, built.pilots, rng, durations)
    return [r.summary(ids) for r, ids in zip(results, built.world_ids, strict=True)]


def world_bytes_estimate(n_aircraft: int) -> int:
    """Estimated memory of one world of ``n_aircraft`` slots in a batch, bytes.

    An upper envelope of the measured growth of peak RSS with W (docs/benchmarks.md,
    "World batching"): 64 KiB per aircraft slot, plus the dense pair tables of worlds
    small enough to track every pair.
    """
    from hasim.sim.params import DENSE_PAIR_LIMIT

    n = max(1, int(n_aircraft))
    return 65_536 * n + (64 * n * n if n <= DENSE_PAIR_LIMIT else 0)


def batch_key(spec: RunSpec) -> str | None:
    """Runs with the same key can be worlds of one call; None: the run is never batched."""
    data = json.loads(spec.config_json)
    if spec.kind == DEFAULT_KIND:
        data.get("sim", {}).pop("seed", None)
    else:
        kind = get_run_kind(spec.kind)
        if isinstance(kind, SharingRunKind):
            data = kind.simulation_config(data)
        elif not isinstance(kind, BatchRunKind):
            return None
    return canonical_json({"kind": spec.kind, "config": data})


def world_count(specs: Sequence[RunSpec]) -> int:
    """The number of worlds the runs need: distinct (:func:`batch_key`, seed), and one
    per unbatchable run."""
    worlds = set()
    n_single = 0
    for s in specs:
        key = batch_key(s)
        if key is None:
            n_single += 1
        else:
            worlds.add((key, s.seed))
    return len(worlds) + n_single


def world_bytes(spec: RunSpec) -> int:
    """Estimated memory of the run as one world of a batch, bytes."""
    data = json.loads(spec.config_json)
    if spec.kind == DEFAULT_KIND:
        return world_bytes_estimate(len(data.get("aircraft", [])))
    kind = get_run_kind(spec.kind)
    if isinstance(kind, BatchRunKind):
        return int(kind.world_bytes(data))
    return world_bytes_estimate(1)


def check_fits(n_aircraft: int, n_worlds: int, what: str) -> None:
    """Refuse a request that cannot fit in this machine's memory, before it runs.

    The need is :func:`world_bytes_estimate` per world (an upper envelope of the
    measured peak RSS: 471 MiB at N = 20000, docs/benchmarks.md), against
    ``MemAvailable``.

    Raises:
        UserError: the estimate exceeds the available memory (one line with both).
    """
    need = n_worlds * world_bytes_estimate(n_aircraft)
    have = _available_bytes()
    if need > have:
        raise UserError(
            f"{what}: {n_aircraft} aircraft x {n_worlds} world(s) need about "
            f"{need / 2**30:.1f} GiB, more than the {have / 2**30:.1f} GiB available"
        )


def _available_bytes() -> int:
    """Memory available to new work (``MemAvailable``; 2 GiB where it cannot be read)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 2 << 30


def auto_batch_size(specs: Sequence[RunSpec], n_jobs: int | None) -> int:
    """Worlds per batch: what the memory allows, at most :data:`AUTO_MAX_WORLDS`, and
    small enough that every worker gets about two batches.

    The memory rule gives each worker a quarter of the available memory and divides
    it by the largest run's :func:`world_bytes`.
    """
    if not specs:
        return 1
    jobs = max(1, n_jobs if n_jobs is not None and n_jobs > 0 else os.cpu_count() or 1)
    per_world = max(world_bytes(s) for s in specs)
    by_memory = max(1, _available_bytes() // (4 * jobs * per_world))
    by_workers = max(1, math.ceil(world_count(specs) / (2 * jobs)))
    return int(min(AUTO_MAX_WORLDS, by_memory, by_workers))


def plan_batches(specs: Sequence[RunSpec], batch: int) -> list[tuple[RunSpec, ...]]:
    """The runs grouped by :func:`batch_key` and cut into batches of at most ``batch``
    worlds.

    A group of g seeds becomes ``ceil(g / batch)`` batches of near-equal numbers of
    seeds, in the order of ``specs``, each with every run of its seeds (runs of one
    key and seed share a world); unbatchable runs (and every run when ``batch`` is 1)
    are batches of one.
    """
    if batch < 1:
        raise ValueError(f"plan_batches: batch must be >= 1, got {batch}")
    groups: dict[str, list[RunSpec]] = {}
    out: list[tuple[RunSpec, ...]] = []
    for s in specs:
        key = batch_key(s) if batch > 1 else None
        if key is None:
            out.append((s,))
        else:
            groups.setdefault(key, []).append(s)
    for runs in groups.values():
        seeds = list(dict.fromkeys(s.seed for s in runs))
        n = math.ceil(len(seeds) / batch)
        size, extra = divmod(len(seeds), n)
        start = 0
        for k in range(n):
            stop = start + size + (1 if k < extra else 0)
            part = set(seeds[start:stop])
            out.append(tuple(s for s in runs if s.seed in part))
            start = stop
    return out


def execute_batch(
    specs: Sequence[RunSpec], prepared: Mapping[str, Any] | None = None
) -> list[dict[str, Any]]:
    """Execute the runs of one batch (one :func:`batch_key`) as one call; their summaries.

    Each config is validated and its id checked as by
    :func:`hasim.runner.runs.execute_run`. ``prepared``: values of
    :func:`plan_preparations` by key (for a :class:`PreparingRunKind`).

    Raises:
        ValueError: the runs do not share a batch key.
        hasim.sim.engine.RandomDrawError: a policy drew random numbers.
    """
    keys = {batch_key(s) for s in specs}
    if len(keys) != 1 or None in keys:
        raise ValueError("execute_batch: the runs do not share one batch key")
    seeds = [s.seed for s in specs]
    if specs[0].kind == DEFAULT_KIND:
        cfgs = [s.config() for s in specs]
        return simulate_configs(cfgs[0], seeds)
    datas = [s.resolved() for s in specs]
    kind = get_run_kind(specs[0].kind)
    if prepared and isinstance(kind, PreparingRunKind):
        return kind.execute_prepared(datas, seeds, prepared)
    if isinstance(kind, SharingRunKind):
        return kind.execute_shared(datas, seeds)
    assert isinstance(kind, BatchRunKind)  # batch_key is None otherwise
    return kind.execute_batch(datas[0], seeds)
