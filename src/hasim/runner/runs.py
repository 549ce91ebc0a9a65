"""One run of a study: a pure function of (resolved config, seed) (DESIGN 9, last paragraph).

A run is identified by :func:`run_id`, the SHA-256 of the canonical JSON of the
resolved config (``sim.seed`` set to the run's seed), the seed and
:data:`RESULTS_SCHEMA_VERSION`. The same config and seed always give the same id;
any change of any field (or of the results schema) gives another one. Executing a
run (:func:`simulate_config`) builds the scenario, seeds ``np.random.default_rng``
with the seed and simulates; :func:`result_row` flattens the summary into the one
Parquet row of ``runs/<id>.parquet`` (:func:`row_table`). Nothing here writes files:
that is :mod:`hasim.runner.study`.

Run kinds. A run of the default kind ``"scenario"`` is one scenario file and a seed.
Studies whose runs are not one fixed scenario (the responsibility study draws its
traffic from the seed) register a :class:`RunKind`: a ``validate`` that resolves a
config dict (defaults filled) and an ``execute(config, seed, trajectory_path) ->
summary``. The id of such a run also hashes the kind name
(``{"kind": ..., "config": ..., "seed": ..., "results_schema": ...}``); ids of
``"scenario"`` runs are unchanged. Kinds are found by name through
:data:`RUN_KIND_TARGETS` (``"module:attribute"``, imported lazily, so a worker
process finds a built-in kind without any set-up) or :func:`register_run_kind`. A
kind that can also execute several seeds in one call is a
:class:`hasim.runner.batching.BatchRunKind`.
"""

from __future__ import annotations

import hashlib
import importlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pyarrow as pa

from hasim.scenarios.loader import ScenarioError, format_loc, parse_scenario, split_path
from hasim.scenarios.schema import ScenarioConfig

__all__ = [
    "DEFAULT_KIND",
    "META_PARAMS",
    "META_SCHEMA",
    "RESERVED_COLUMNS",
    "RESULTS_SCHEMA_VERSION",
    "RUN_KIND_TARGETS",
    "RunKind",
    "RunSpec",
    "canonical_json",
    "config_dict",
    "execute_run",
    "get_path",
    "get_run_kind",
    "make_kind_run",
    "make_run",
    "normalize_path",
    "register_run_kind",
    "result_row",
    "row_table",
    "run_id",
    "scalar_figures",
    "simulate_config",
    "with_seed",
]

RESULTS_SCHEMA_VERSION: int = 3
"""Version of the row layout; part of every run id, so a new layout never reuses old rows.
2: vertical deviation figures (``mean_vertical_deviation_ft_*``). 3: manned-UAS encounter
figures of airspace runs (``n_encounters``, ``enc_*``)."""

META_SCHEMA: bytes = b"hasim.results_schema"
"""Parquet key-value metadata key: :data:`RESULTS_SCHEMA_VERSION` of the row."""
META_PARAMS: bytes = b"hasim.params"
"""Parquet key-value metadata key: JSON list of the swept parameter columns of the row."""
RESERVED_COLUMNS: tuple[str, ...] = ("run_id", "seed")
"""Columns every row starts with."""

DEFAULT_KIND: str = "scenario"
"""Kind of a run that is one scenario config and a seed (:func:`simulate_config`)."""
RUN_KIND_TARGETS: dict[str, str] = {
    "airspace": "hasim.studies.airspace.batch:AIRSPACE_RUN",
}
"""Built-in run kinds: name -> ``"module:attribute"`` of a :class:`RunKind` (lazy import)."""

_ID_HEX = 20
"""Hex digits of the SHA-256 kept in a run id (80 bits: no collision in any real study)."""


def canonical_json(obj: Any) -> str:
    """Canonical JSON text: sorted keys, no spaces, ASCII, floats by ``repr`` (exact), no NaN.

    Raises:
        ValueError: NaN or infinity in ``obj`` (a validated config has none).
    """
    return json.dumps(
        obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    )


def config_dict(cfg: ScenarioConfig) -> dict[str, Any]:
    """The resolved config as JSON-ready data (every default filled, unset optionals left out).

    Leaving out unset optional fields (``None``) keeps ids stable when the schema
    gains an optional field.
    """
    data: dict[str, Any] = cfg.model_dump(mode="json", exclude_none=True)
    return data


def with_seed(cfg: ScenarioConfig, seed: int) -> ScenarioConfig:
    """``cfg`` with ``sim.seed = seed`` (the seed is the only field a run changes)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError("seeds", "sim.seed", f"seed must be an integer >= 0 (got {seed!r})")
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"seed": seed})})


def run_id(cfg: ScenarioConfig | Mapping[str, Any], seed: int, kind: str = DEFAULT_KIND) -> str:
    """Deterministic id of the run (config, seed): 20 hex digits of a SHA-256.

    Args:
        cfg: the config (or its :func:`config_dict`); for the ``"scenario"`` kind its
            ``sim.seed`` is replaced by ``seed``.
        seed: the run's seed.
        kind: the run kind; any other kind than ``"scenario"`` is hashed with the config.
    """
    data = config_dict(cfg) if isinstance(cfg, ScenarioConfig) else json.loads(canonical_json(cfg))
    doc: dict[str, Any] = {"config": data, "seed": seed, "results_schema": RESULTS_SCHEMA_VERSION}
    if kind == DEFAULT_KIND:
        data.setdefault("sim", {})["seed"] = seed
    else:
        doc["kind"] = kind
    text = canonical_json(doc)
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:_ID_HEX]


@runtime_checkable
class RunKind(Protocol):
    """A kind of run other than one scenario file: how to resolve and execute its config."""

    def validate(self, data: Mapping[str, Any], source: str) -> dict[str, Any]:
        """The resolved config (every default filled, JSON-ready).

        Raises:
            hasim.io.UserError: the config does not validate (one line naming the field).
        """
        ...

    def execute(
        self, data: Mapping[str, Any], seed: int, trajectory_path: Path | None
    ) -> dict[str, Any]:
        """Execute the run (a pure function of ``data`` and ``seed``); its summary dict."""
        ...


_KINDS: dict[str, RunKind] = {}


def register_run_kind(name: str, kind: RunKind | str) -> None:
    """Make a run kind known in this process (an object, or ``"module:attribute"``).

    A process backend's workers are fresh interpreters: give a ``"module:attribute"``
    target there (or add the kind to :data:`RUN_KIND_TARGETS`), so that every worker
    can import it.
    """
    if name == DEFAULT_KIND:
        raise ValueError(f"run kind {DEFAULT_KIND!r} is built in")
    if isinstance(kind, str):
        RUN_KIND_TARGETS[name] = kind
        _KINDS.pop(name, None)
    else:
        _KINDS[name] = kind


def get_run_kind(name: str) -> RunKind:
    """The :class:`RunKind` registered as ``name`` (imported on first use).

    Raises:
        KeyError: no such kind.
    """
    if name not in _KINDS:
        target = RUN_KIND_TARGETS.get(name)
        if target is None:
            known = ", ".join([DEFAULT_KIND, *RUN_KIND_TARGETS, *_KINDS])
            raise KeyError(f"unknown run kind {name!r}; known: {known}")
        module, _, attr = target.partition(":")
        kind = getattr(importlib.import_module(module), attr)
        if not isinstance(kind, RunKind):
            raise TypeError(f"run kind {name!r}: {target} is not a RunKind")
        _KINDS[name] = kind
    return _KINDS[name]


def normalize_path(path: str) -> str:
    """A field path in one spelling: ``aircraft.1.speed_kt`` -> ``aircraft[1].speed_kt``.

    Raises:
        ScenarioError: not a dotted field path.
    """
    return format_loc(tuple(split_path(path.strip())))


def get_path(data: Mapping[str, Any], path: str) -> Any:
    """The value at a dotted field path of a config dict (``None`` when absent)."""
    node: Any = data
    for part in split_path(path):
        if isinstance(part, int):
            if not isinstance(node, list) or not 0 <= part < len(node):
                return None
            node = node[part]
        else:
            if not isinstance(node, Mapping) or part not in node:
                return None
            node = node[part]
    return node


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to execute one run (plain data: cheap to ship anywhere).

    Attributes:
        run_id: the deterministic id (:func:`run_id`).
        seed: the seed (also ``sim.seed`` of the config).
        params: swept parameter -> its resolved value (JSON scalar), in sweep order.
        config_json: canonical JSON of the resolved config (:func:`config_dict`, or
            the kind's ``validate``).
        kind: the run kind (``"scenario"``: a scenario config; else a :class:`RunKind`).
    """

    run_id: str
    seed: int
    params: dict[str, Any]
    config_json: str
    kind: str = DEFAULT_KIND

    def _check_id(self, data: ScenarioConfig | Mapping[str, Any]) -> None:
        again = run_id(data, self.seed, self.kind)
        if again != self.run_id:
            raise ScenarioError(
                f"run {self.run_id}",
                "",
                f"config hashes to {again} on this worker (different hasim version?)",
            )

    def config(self) -> ScenarioConfig:
        """The validated config; checks that it still hashes to ``run_id``.

        Raises:
            ScenarioError: the config does not validate here, or hashes to another id
                (a worker running another hasim version than the sweep's parent).
            ValueError: a run of another kind than ``"scenario"`` (see :meth:`resolved`).
        """
        if self.kind != DEFAULT_KIND:
            raise ValueError(f"run {self.run_id} is of kind {self.kind!r}, not a scenario")
        cfg = parse_scenario(json.loads(self.config_json), f"run {self.run_id}")
        self._check_id(cfg)
        return cfg

    def resolved(self) -> dict[str, Any]:
        """The config of a run of a registered kind, re-validated; checks its id.

        Raises:
            hasim.io.UserError: it does not validate here, or hashes to another id.
        """
        kind = get_run_kind(self.kind)
        data = kind.validate(json.loads(self.config_json), f"run {self.run_id}")
        self._check_id(data)
        return data


def _param_value(value: Any) -> Any:
    """A parameter value as a Parquet scalar: lists and tables become canonical JSON text."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return canonical_json(value)


def make_run(cfg: ScenarioConfig, seed: int, param_names: Sequence[str]) -> RunSpec:
    """The :class:`RunSpec` of ``cfg`` run with ``seed``, labelled by ``param_names``."""
    cfg = with_seed(cfg, seed)
    data = config_dict(cfg)
    params = {name: _param_value(get_path(data, name)) for name in param_names}
    return RunSpec(run_id(data, seed), seed, params, canonical_json(data))


def make_kind_run(
    kind: str, config: Mapping[str, Any], seed: int, params: Mapping[str, Any]
) -> RunSpec:
    """The :class:`RunSpec` of a run of a registered kind.

    Args:
        kind: a name known to :func:`get_run_kind`.
        config: the run's config; it is resolved with the kind's ``validate``.
        seed: the run's seed.
        params: the row labels of the run (parameter -> JSON scalar), in study order.

    Raises:
        hasim.io.UserError: the config does not validate.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError("seeds", "seed", f"seed must be an integer >= 0 (got {seed!r})")
    data = get_run_kind(kind).validate(config, f"{kind} run")
    labels = {k: _param_value(v) for k, v in params.items()}
    return RunSpec(run_id(data, seed, kind), seed, labels, canonical_json(data), kind)


def simulate_config(
    cfg: ScenarioConfig, seed: int, trajectory_path: Path | None = None
) -> dict[str, Any]:
    """Build and simulate ``cfg`` with ``np.random.default_rng(seed)``; return its summary.

    Args:
        cfg: the resolved config (its ``sim.seed`` should equal ``seed``).
        seed: seeds the run's only random generator.
        trajectory_path: when given, trajectories are streamed there (every
            ``sim.record_every_s``, else every ``dt_s``), moved into place atomically.

    Returns:
        :meth:`hasim.sim.engine.SimResult.summary` of world 0.
    """
    from hasim.scenarios.build import build_scenario
    from hasim.sim.engine import simulate
    from hasim.sim.recorder import ParquetRecorder

    built = build_scenario(cfg)
    rng = np.random.default_rng(seed)
    if trajectory_path is None:
        result = simulate(built.state, built.plan, built.params, built.pilots, rng)
        return result.summary(built.ids)
    every_s = cfg.sim.record_every_s or cfg.sim.dt_s
    recorder = ParquetRecorder(trajectory_path, built.ids, every_s, frame_deg=built.frame_deg)
    try:
        result = simulate(built.state, built.plan, built.params, built.pilots, rng, recorder)
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    return result.summary(built.ids)


def execute_run(spec: RunSpec, trajectory_path: Path | None = None) -> dict[str, Any]:
    """Execute one run: validate its config, check its id, simulate; the summary dict.

    A run of a registered kind is executed by its :class:`RunKind`.
    """
    if spec.kind == DEFAULT_KIND:
        return simulate_config(spec.config(), spec.seed, trajectory_path)
    data = spec.resolved()
    return get_run_kind(spec.kind).execute(data, spec.seed, trajectory_path)


def scalar_figures(summary: Mapping[str, Any], exclude: Sequence[str] = ()) -> dict[str, Any]:
    """The scalar figures of a summary: its top-level bool, int, float and null values.

    Nested values (``pairs``, ``aircraft``) are left out; they go to the per-run JSON.
    """
    return {
        k: v
        for k, v in summary.items()
        if k not in exclude and (v is None or isinstance(v, bool | int | float))
    }


def result_row(spec: RunSpec, summary: Mapping[str, Any]) -> dict[str, Any]:
    """The flat row: ``run_id``, ``seed``, every swept parameter, every scalar figure."""
    reserved = (*RESERVED_COLUMNS, *spec.params)
    return {
        "run_id": spec.run_id,
        "seed": spec.seed,
        **spec.params,
        **scalar_figures(summary, exclude=reserved),
    }


def _arrow_type(value: Any) -> pa.DataType:
    if isinstance(value, bool):
        return pa.bool_()
    if isinstance(value, int):
        return pa.int64()
    if isinstance(value, str):
        return pa.string()
    return pa.float64()  # float, or null (a figure with no value in this run)


def row_table(row: Mapping[str, Any], param_names: Sequence[str]) -> pa.Table:
    """One row as a Parquet-ready table, with the results schema and params as metadata."""
    fields = [pa.field(k, _arrow_type(v)) for k, v in row.items()]
    meta = {
        META_SCHEMA: str(RESULTS_SCHEMA_VERSION).encode(),
        META_PARAMS: canonical_json(list(param_names)).encode(),
    }
    schema = pa.schema(fields, metadata=meta)
    arrays = [pa.array([v], type=f.type) for v, f in zip(row.values(), fields, strict=True)]
    return pa.Table.from_arrays(arrays, schema=schema)
