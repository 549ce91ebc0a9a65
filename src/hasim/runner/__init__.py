"""The study runner: reproducible runs, resumable sweeps, laptop to cluster (DESIGN 9-10).

The machinery every study runs on, and no science of its own:

* :mod:`~hasim.runner.runs`: a run is a pure function of (resolved config, seed) with a
  deterministic id; run kinds (``"scenario"``, or a study's, found by name);
* :mod:`~hasim.runner.rundir`: one scenario file simulated into a run directory
  (``hasim run``);
* :mod:`~hasim.runner.study`, :mod:`~hasim.runner.sweep`: the study directory, written
  atomically run by run, resumable; cartesian sweeps of config fields x seeds;
* :mod:`~hasim.runner.backends`: joblib on loky, Dask or Ray;
* :mod:`~hasim.runner.results`: figures per combination with 95% intervals.

Imports: scenarios, sim and the foundation; never a study (a study's run kind is
imported by name, lazily) and never the CLI.

>>> from hasim.runner import run_sweep
>>> sets = {"saa.resolver": ["fasano", "mujumdar"]}
>>> run_sweep("scenario.toml", sets, range(100), "out")  # doctest: +SKIP

See ``docs/studies.md`` for the study directory and the backends.
"""

from __future__ import annotations

from hasim.runner.backends import BACKENDS, BackendError, backend_context, parallel_map
from hasim.runner.results import FigureStats, GroupResult, aggregate, mean_interval
from hasim.runner.runs import RESULTS_SCHEMA_VERSION, RunSpec, make_run, run_id
from hasim.runner.study import RunOutcome, StudyError, StudyLayout, StudyPlan
from hasim.runner.sweep import (
    StudySummary,
    SweepError,
    parse_seeds,
    parse_set,
    plan_sweep,
    run_sweep,
)

__all__ = [
    "BACKENDS",
    "RESULTS_SCHEMA_VERSION",
    "BackendError",
    "FigureStats",
    "GroupResult",
    "RunOutcome",
    "RunSpec",
    "StudyError",
    "StudyLayout",
    "StudyPlan",
    "StudySummary",
    "SweepError",
    "aggregate",
    "backend_context",
    "make_run",
    "mean_interval",
    "parallel_map",
    "parse_seeds",
    "parse_set",
    "plan_sweep",
    "run_id",
    "run_sweep",
]
