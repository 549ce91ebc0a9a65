"""What a worker does with one run or one batch of runs: execute, write, record failures.

A run's files are written as :mod:`hasim.runner.study` lays them out: trajectories,
details, then the row (the completion marker), each atomically; a run that raises
leaves ``failed/<id>.json`` and no partial file. :func:`run_batch_task` executes a
batch of runs as worlds of one call (:mod:`hasim.runner.batching`).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hasim.io.atomic import atomic_write_bytes, atomic_write_text
from hasim.runner.backends import pin_threads
from hasim.runner.ownership import holding_study, watch_owner
from hasim.runner.runs import RunSpec, execute_run, result_row, row_table
from hasim.runner.study import RunOutcome, StudyLayout, parquet_bytes

__all__ = ["run_batch_task", "run_task"]


def _discard(*paths: Path) -> None:
    for p in paths:
        with contextlib.suppress(OSError):
            p.unlink(missing_ok=True)


def _write_run(layout: StudyLayout, spec: RunSpec, summary: dict[str, Any], details: bool) -> None:
    """The run's details (optional), then its row (the completion marker)."""
    rid = spec.run_id
    if details:
        doc = {"run_id": rid, "seed": spec.seed, "params": spec.params, "summary": summary}
        atomic_write_text(layout.details_file(rid), json.dumps(doc, allow_nan=False) + "\n")
    table = row_table(result_row(spec, summary), list(spec.params))
    atomic_write_bytes(layout.run_file(rid), parquet_bytes(table))


def _failed(layout: StudyLayout, spec: RunSpec, exc: Exception, worker: str) -> RunOutcome:
    """Remove the run's partial files, write ``failed/<id>.json``; the outcome."""
    rid = spec.run_id
    _discard(layout.details_file(rid), layout.trajectory_file(rid))
    for d in layout.subdirs():  # this run's own temporary files (ids are unique)
        _discard(*d.glob(f".{rid}.*.tmp"))
    message = " ".join(str(exc).split()) or repr(exc)
    error = f"{type(exc).__name__}: {message}"
    record = {
        "run_id": rid,
        "seed": spec.seed,
        "params": spec.params,
        "error_type": type(exc).__name__,
        "message": message,
        "traceback": traceback.format_exc(),
    }
    try:
        atomic_write_text(layout.failed_file(rid), json.dumps(record, indent=1) + "\n")
    except OSError as write_exc:
        error += f" (and failed/{rid}.json could not be written: {write_exc})"
    return RunOutcome(rid, False, error, worker)


def _worker() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_task(
    root: str, spec: RunSpec, trajectories: bool = False, details: bool = True
) -> RunOutcome:
    """Execute one run in a worker and write its files atomically; never raises an Exception.

    Order: trajectories, details, then the row (the completion marker); on success
    a stale ``failed/<id>.json`` is removed. On an exception the run's partial files
    are removed and ``failed/<id>.json`` records the error.
    """
    pin_threads()
    layout = StudyLayout(Path(root))
    traj = layout.trajectory_file(spec.run_id) if trajectories else None
    try:
        _write_run(layout, spec, execute_run(spec, traj), details)
    except Exception as exc:
        return _failed(layout, spec, exc, _worker())
    _discard(layout.failed_file(spec.run_id))
    return RunOutcome(spec.run_id, True, None, _worker())


def run_batch_task(
    root: str,
    specs: Sequence[RunSpec],
    trajectories: bool = False,
    details: bool = True,
    owner_pid: int | None = None,
    prepared: dict[str, Any] | None = None,
) -> list[RunOutcome]:
    """Execute a batch of runs (:func:`hasim.runner.batching.plan_batches`) in a worker.

    The batch is simulated as W worlds of one call and each run's files are written
    as by :func:`run_task`. A batch of one (without ``prepared`` values, those of
    :func:`hasim.runner.batching.plan_preparations`), a batch with trajectories, and a
    batch whose call raises (a policy that draws random numbers, a bad config) run one
    by one through :func:`run_task`, so that every failure is recorded per run. Never
    raises an Exception. With ``owner_pid`` (the sweep's process) the worker exits
    when that process dies, and holds ``root/.workers.lock`` while it works
    (:mod:`hasim.runner.ownership`).
    """
    watch_owner(owner_pid)
    with holding_study(root):
        return _run_batch(root, specs, trajectories, details, prepared)


def _run_batch(
    root: str,
    specs: Sequence[RunSpec],
    trajectories: bool,
    details: bool,
    prepared: dict[str, Any] | None = None,
) -> list[RunOutcome]:
    if (len(specs) == 1 and not prepared) or trajectories:
        return [run_task(root, s, trajectories, details) for s in specs]
    pin_threads()
    from hasim.runner.batching import execute_batch

    layout = StudyLayout(Path(root))
    try:
        summaries = execute_batch(specs, prepared)
    except Exception:
        return [run_task(root, s, trajectories, details) for s in specs]
    out = []
    for spec, summary in zip(specs, summaries, strict=True):
        try:
            _write_run(layout, spec, summary, details)
        except Exception as exc:
            out.append(_failed(layout, spec, exc, _worker()))
            continue
        _discard(layout.failed_file(spec.run_id))
        out.append(RunOutcome(spec.run_id, True, None, _worker()))
    return out
