"""Sweeps: the cartesian product of config overrides times seeds, run resumably (DESIGN 9).

``hasim sweep SCENARIO.toml --set saa.resolver=fasano,mujumdar --set
separation.horizontal_nm=3,5 --seeds 0-99 --out DIR`` is :func:`run_sweep` with
``sets={"saa.resolver": ["fasano", "mujumdar"], "separation.horizontal_nm": [3, 5]}``
and ``seeds=range(100)``. Every combination is validated against the scenario
schema (:func:`hasim.scenarios.loader.apply_overrides`) before anything is written,
so a bad spec fails with one line and leaves no directory behind.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import time
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from hasim.io import UserError
from hasim.runner.backends import backend_context, check_backend, map_unordered, pin_threads
from hasim.runner.batching import (
    auto_batch_size,
    plan_batches,
    plan_preparations,
    preparation_keys,
    prepare,
)
from hasim.runner.results import write_results
from hasim.runner.runs import (
    RESERVED_COLUMNS,
    RunSpec,
    config_dict,
    get_path,
    make_run,
    normalize_path,
)
from hasim.runner.study import (
    RunOutcome,
    StudyPlan,
    check_study_dir,
    complete_ids,
    open_study,
)
from hasim.runner.tasks import run_batch_task
from hasim.scenarios.limits import MAX_SEED
from hasim.scenarios.loader import ScenarioError, apply_overrides, load_scenario
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.tomlw import resolved_config_toml

__all__ = [
    "StudySummary",
    "SweepAborted",
    "SweepError",
    "SweepObserver",
    "parse_seeds",
    "parse_set",
    "parse_sets",
    "parse_value",
    "plan_sweep",
    "run_plan",
    "run_sweep",
]

_SEED_ITEM = re.compile(r"([0-9]{1,20})(?:-([0-9]{1,20}))?")


class SweepError(UserError):
    """A bad sweep spec (``--set`` or ``--seeds``): one line naming the flag and the problem."""


class SweepAborted(RuntimeError):
    """The backend stopped before every run finished (a worker died, the scheduler went away).

    Every run completed so far is on disk; rerunning the same sweep resumes it.
    """


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets, braces and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for k, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    parts.append(text[start:])
    return parts


def parse_value(text: str) -> Any:
    """A command-line value: a TOML literal (``3``, ``5.5``, ``true``, ``"x"``) or else a string.

    ``fasano`` is the string ``"fasano"``; ``3`` the integer 3 (valid for a float field);
    ``"3"`` the string "3" (invalid for a number field).
    """
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):
        return text


def parse_set(text: str) -> tuple[str, list[Any]]:
    """``path=v1,v2,...`` -> (normalised path, values).

    Raises:
        SweepError: no ``=``, an empty path or value, or a malformed path.
    """
    if "=" not in text:
        raise SweepError(f"--set {text!r}: expected PATH=VALUE[,VALUE...]")
    path, _, rhs = text.partition("=")
    if not path.strip():
        raise SweepError(f"--set {text!r}: empty field path before '='")
    try:
        name = normalize_path(path)
    except ScenarioError:
        raise SweepError(f"--set {text!r}: {path.strip()!r} is not a dotted field path") from None
    raw = _split_top(rhs)
    if any(not r.strip() for r in raw):
        raise SweepError(f"--set {text!r}: empty value (expected PATH=VALUE[,VALUE...])")
    return name, [parse_value(r) for r in raw]


def parse_sets(texts: Sequence[str]) -> dict[str, list[Any]]:
    """Every ``--set`` of a command line (:func:`parse_set`), in order.

    Raises:
        SweepError: a malformed ``--set``, or one path given twice.
    """
    out: dict[str, list[Any]] = {}
    for text in texts:
        name, values = parse_set(text)
        if name in out:
            raise SweepError(f"--set {name}: given twice")
        out[name] = values
    return out


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``0-99`` (inclusive), ``0,3,7`` or a mix (``0-9,20``): sorted, unique.

    Raises:
        SweepError: malformed item, or an empty range such as ``5-3``.
    """
    seeds: set[int] = set()
    for item in text.split(","):
        m = _SEED_ITEM.fullmatch(item.strip())
        if m is None:
            raise SweepError(
                f"--seeds {text!r}: {item.strip()!r} is not a seed >= 0 or a range A-B"
            )
        lo = int(m.group(1))
        hi = lo if m.group(2) is None else int(m.group(2))
        if hi < lo:
            raise SweepError(f"--seeds {text!r}: empty range {lo}-{hi} (the first seed is larger)")
        if hi > MAX_SEED:
            raise SweepError(f"--seeds {text!r}: {hi} is above the largest seed 2**64 - 1")
        if hi - lo + 1 + len(seeds) > MAX_SEEDS:
            raise SweepError(
                f"--seeds {text!r}: more than {MAX_SEEDS} seeds in one study (split it)"
            )
        seeds.update(range(lo, hi + 1))
    return sorted(seeds)


MAX_SEEDS: int = 1_000_000
"""Most seeds of one sweep or study (its spec lists every run)."""


def _override(cfg: ScenarioConfig, combo: Mapping[str, Any], what: str) -> ScenarioConfig:
    try:
        return apply_overrides(cfg, combo)
    except ScenarioError as exc:
        where = f"{exc.field}: " if exc.field else ""
        raise SweepError(f"{what}: {where}{exc.problem}") from None


def _show(value: Any) -> str:
    return value if isinstance(value, str) else repr(value)


def plan_sweep(
    cfg: ScenarioConfig,
    sets: Mapping[str, Sequence[Any]],
    seeds: Sequence[int],
    *,
    trajectories: bool = False,
    details: bool = True,
) -> StudyPlan:
    """Validate a sweep spec and list its runs (cartesian order, seeds innermost).

    Args:
        cfg: the base scenario.
        sets: field path -> values (Python values, as a TOML file would hold them).
        seeds: the seeds run for every combination.
        trajectories, details: outputs of each run.

    Raises:
        SweepError: unknown field, a value of the wrong type or out of range for its
            field (alone or combined with the others), no values, no seeds, a path
            given twice, ``sim.seed`` (use the seeds), or two values that resolve to
            the same run.
    """
    names: list[str] = []
    values: list[list[Any]] = []
    resolved: dict[str, list[Any]] = {}
    for raw_name, vals in sets.items():
        try:
            name = normalize_path(raw_name)
        except ScenarioError:
            raise SweepError(f"--set {raw_name}: not a dotted field path") from None
        if name in names:
            raise SweepError(f"--set {name}: given twice")
        if name == "sim.seed":
            raise SweepError("--set sim.seed: sweep seeds with --seeds")
        if name in RESERVED_COLUMNS:
            raise SweepError(f"--set {name}: {name!r} is reserved for the result rows")
        vals = list(vals)
        if not vals:
            raise SweepError(f"--set {name}: no values")
        resolved[name] = []
        for v in vals:
            one = _override(cfg, {name: v}, f"--set {name}={_show(v)}")
            resolved[name].append(get_path(config_dict(one), name))
        names.append(name)
        values.append(vals)
    seeds = list(seeds)
    if not seeds:
        raise SweepError("--seeds: no seeds")
    runs: list[RunSpec] = []
    seen: dict[str, str] = {}
    for combo in itertools.product(*values):
        overrides = dict(zip(names, combo, strict=True))
        label = ", ".join(f"{k}={_show(v)}" for k, v in overrides.items()) or "base scenario"
        combo_cfg = _override(cfg, overrides, f"--set combination {label}")
        for seed in seeds:
            spec = make_run(combo_cfg, seed, names)
            if spec.run_id in seen:
                raise SweepError(
                    f"--set {label}: the same run as {seen[spec.run_id]} (duplicate values)"
                )
            seen[spec.run_id] = label
            runs.append(spec)
    return StudyPlan(
        base_config=config_dict(cfg),
        sets=resolved,
        seeds=tuple(seeds),
        runs=tuple(runs),
        trajectories=trajectories,
        details=details,
    )


class SweepObserver(Protocol):
    """Progress of a sweep (the CLI's progress bar implements it)."""

    def start(self, total: int, skipped: int) -> None:
        """``total`` runs to execute now; ``skipped`` already complete on disk."""
        ...

    def advance(self, outcome: RunOutcome) -> None:
        """One run finished (``outcome.ok`` false: it failed and was recorded)."""
        ...


@dataclass(frozen=True)
class StudySummary:
    """What a sweep did.

    Attributes:
        out_dir: the study directory.
        n_runs: runs in the spec.
        n_skipped: runs already complete on disk (not recomputed).
        n_done: runs completed by this call.
        n_failed: runs that raised in this call (recorded in ``failed/``).
        failed: their outcomes (id and error).
        results_path: ``results.parquet`` (``None`` when no run is complete).
        elapsed_s: wall time of the call, s.
        plan: the validated spec and its runs.
    """

    out_dir: Path
    n_runs: int
    n_skipped: int
    n_done: int
    n_failed: int
    failed: tuple[RunOutcome, ...]
    results_path: Path | None
    elapsed_s: float
    plan: StudyPlan = field(repr=False)


def _run_item(
    item: tuple[str, tuple[RunSpec, ...], bool, bool, int | None, dict[str, Any]],
) -> list[RunOutcome]:
    """joblib task: a batch of runs (module level, so every backend's workers import it)."""
    return run_batch_task(*item)


def _prepare_item(task: tuple[str, str, tuple[int, ...], tuple[str, ...]]) -> dict[str, Any]:
    """joblib task: one preparation (:func:`hasim.runner.batching.prepare`)."""
    pin_threads()
    return prepare(task)


def _base_config(scenario: ScenarioConfig | str | Path, duration_s: float | None) -> ScenarioConfig:
    cfg = scenario if isinstance(scenario, ScenarioConfig) else load_scenario(scenario)
    if duration_s is None:
        return cfg
    try:
        return apply_overrides(cfg, {"sim.duration_s": duration_s})
    except ScenarioError as exc:
        raise SweepError(f"--duration-s {duration_s}: {exc.field}: {exc.problem}") from None


def run_sweep(
    scenario: ScenarioConfig | str | Path,
    sets: Mapping[str, Sequence[Any]],
    seeds: Sequence[int],
    out_dir: str | Path,
    backend: str = "loky",
    *,
    scheduler: str | None = None,
    n_jobs: int | None = None,
    duration_s: float | None = None,
    trajectories: bool = False,
    details: bool = True,
    force: bool = False,
    observer: SweepObserver | None = None,
    batch: int | None = None,
) -> StudySummary:
    """Run every (combination, seed) of a sweep into ``out_dir``, skipping completed runs.

    Args:
        scenario: the base scenario (a config, or a TOML path).
        sets: field path -> values; the cartesian product is swept.
        seeds: seeds of every combination (each overrides ``sim.seed`` and seeds the
            run's ``np.random.default_rng``).
        out_dir: the study directory (layout: :mod:`hasim.runner.study`).
        backend: ``"loky"``, ``"dask"`` or ``"ray"`` (:mod:`hasim.runner.backends`).
        scheduler: Dask scheduler or Ray address (``None``: local).
        n_jobs: local workers (``None``: all cores; 1: in this process).
        duration_s: overrides ``sim.duration_s`` of the base scenario.
        trajectories: also write ``trajectories/<id>.parquet``.
        details: also write ``details/<id>.json`` (the whole summary).
        force: replace the ``study.json`` of a directory holding another spec.
        observer: progress callbacks.
        batch: worlds per batch (seeds of one combination simulated in one call,
            :mod:`hasim.runner.batching`); ``None`` or 0: chosen from the memory and
            the workers (:func:`~hasim.runner.batching.auto_batch_size`); 1: one run
            per call. The results are the same bits for every value.

    Returns:
        Counts of skipped, done and failed runs. A failed run does not raise: it is
        recorded in ``failed/<id>.json`` and retried by the next sweep into ``out_dir``.

    Raises:
        SweepAborted: the backend failed (a worker process died, the scheduler was
            lost); what completed is kept and a rerun resumes.
        UserError: a bad scenario or spec, an unusable backend, or a directory that
            holds another study; nothing is written then.
    """
    t0 = time.perf_counter()
    cfg = _base_config(scenario, duration_s)
    check_backend(backend, scheduler, n_jobs)
    plan = plan_sweep(cfg, sets, seeds, trajectories=trajectories, details=details)
    return run_plan(
        plan,
        out_dir,
        resolved_config_toml(cfg),
        backend,
        scheduler=scheduler,
        n_jobs=n_jobs,
        force=force,
        observer=observer,
        started=t0,
        batch=batch,
    )


def run_plan(
    plan: StudyPlan,
    out_dir: str | Path,
    base_toml: str,
    backend: str = "loky",
    *,
    scheduler: str | None = None,
    n_jobs: int | None = None,
    force: bool = False,
    observer: SweepObserver | None = None,
    started: float | None = None,
    batch: int | None = None,
) -> StudySummary:
    """Execute a validated :class:`StudyPlan` into ``out_dir``, skipping completed runs.

    The execution half of :func:`run_sweep`, shared by every study built on the
    runner (a plan of any run kind): checks the directory and connects to the
    backend before anything is written, writes ``study.json`` and ``base_toml`` (as
    ``scenario.toml``), runs what is not complete on ``backend`` and writes
    ``results.parquet``.

    Args:
        plan: the runs (see :func:`plan_sweep`, or a study's own planner).
        out_dir: the study directory.
        base_toml: text of ``scenario.toml`` (the resolved base config, as TOML).
        backend, scheduler, n_jobs, force, observer, batch: as for :func:`run_sweep`.
        started: ``time.perf_counter()`` when the caller started (for ``elapsed_s``).

    Raises:
        SweepAborted, UserError: as for :func:`run_sweep`.
    """
    t0 = time.perf_counter() if started is None else started
    check_backend(backend, scheduler, n_jobs)
    trajectories, details = plan.trajectories, plan.details
    root = Path(out_dir)
    ids = [r.run_id for r in plan.runs]
    failed: list[RunOutcome] = []
    n_done = 0
    # Check the directory, then connect to the backend, before anything is written.
    check_study_dir(root, plan, force)
    pending = len(complete_ids(root, ids, plan.param_names)) < len(ids)
    backend_ctx = (
        backend_context(backend, scheduler, n_jobs) if pending else contextlib.nullcontext()
    )
    with backend_ctx, open_study(root, plan, base_toml, force=force):
        done = complete_ids(root, ids, plan.param_names)
        todo = [r for r in plan.runs if r.run_id not in done]
        if observer is not None:
            observer.start(len(todo), len(done))
        size = batch if batch else auto_batch_size(todo, n_jobs)
        batches = plan_batches(todo, 1 if trajectories else size)
        # local workers die with this process; a remote cluster's belong to the cluster
        owner = os.getpid() if scheduler is None else None
        try:
            # values that batches of several cells share (the airspace runs' references),
            # each computed once in tasks of their own, then handed to the batches
            prepared: dict[str, Any] = {}
            preps = plan_preparations(todo, size) if size > 1 and not trajectories else []
            for values in map_unordered(_prepare_item, preps, backend=backend, n_jobs=n_jobs):
                prepared.update(values)
            items = [
                (str(root.absolute()), b, trajectories, details, owner,
                 {k: prepared[k] for _, k, _, _ in preparation_keys(b) if k in prepared})
                for b in batches
            ]  # fmt: skip
            for outcomes in map_unordered(_run_item, items, backend=backend, n_jobs=n_jobs):
                for outcome in outcomes:
                    if outcome.ok:
                        n_done += 1
                    else:
                        failed.append(outcome)
                    if observer is not None:
                        observer.advance(outcome)
        except UserError:
            raise
        except Exception as exc:
            why = " ".join(str(exc).split())[:300] or "no message"
            raise SweepAborted(
                f"sweep aborted by the {backend} backend after {n_done + len(failed)} of "
                f"{len(todo)} runs ({type(exc).__name__}: {why}); the completed runs are "
                f"in {root}: rerun the same command to resume"
            ) from exc
        results = write_results(root, plan)
    return StudySummary(
        out_dir=root,
        n_runs=len(plan.runs),
        n_skipped=len(done),
        n_done=n_done,
        n_failed=len(failed),
        failed=tuple(sorted(failed, key=lambda o: o.run_id)),
        results_path=results,
        elapsed_s=time.perf_counter() - t0,
        plan=plan,
    )
