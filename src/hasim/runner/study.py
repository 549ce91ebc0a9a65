"""The study directory: layout, resume, atomic result files, failure records (DESIGN 9).

Layout of a study directory ``DIR`` (reference: ``docs/studies.md``)::

    DIR/study.json              the sweep spec and its planned runs (written at start)
    DIR/scenario.toml           the resolved base scenario (before the swept overrides)
    DIR/runs/<id>.parquet       one row per completed run: run_id, seed, swept params, figures
    DIR/details/<id>.json       the run's whole summary (pairs, per aircraft), unless disabled
    DIR/trajectories/<id>.parquet   with --trajectories
    DIR/failed/<id>.json        a run that raised: error type, message, traceback, params
    DIR/results.parquet         every row of the study, sorted by run_id (written at the end
                                by :func:`hasim.runner.results.write_results`)
    DIR/.lock                   held (flock) by the sweep process while it runs
    DIR/.workers.lock           held (shared flock) by each worker while it runs a task

Every file is written under a temporary name (``.<name>.<random>.tmp``) and renamed
with :func:`os.replace`; a run's row is written last, so ``runs/<id>.parquet``
existing means the run is complete. Workers write their own files; the parent only
writes ``study.json``/``scenario.toml`` at the start and ``results.parquet`` at the end.
A killed sweep leaves at most stale temporary files, which the next sweep into the
same directory deletes before it starts.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import pyarrow as pa
import pyarrow.parquet as pq

from hasim.io import UserError
from hasim.io.atomic import atomic_write_text
from hasim.runner.ownership import WORKERS_LOCK, check_no_workers
from hasim.runner.runs import (
    DEFAULT_KIND,
    META_PARAMS,
    META_SCHEMA,
    RESULTS_SCHEMA_VERSION,
    RunSpec,
    canonical_json,
)

__all__ = [
    "STUDY_FORMAT",
    "RunOutcome",
    "StudyError",
    "StudyLayout",
    "StudyPlan",
    "check_study_dir",
    "complete_ids",
    "load_plan",
    "open_study",
    "parquet_bytes",
]

STUDY_FORMAT: int = 1
"""Version of the ``study.json`` layout."""


class StudyError(UserError):
    """A study directory that cannot be used (another spec, locked, unreadable)."""


@dataclass(frozen=True)
class StudyLayout:
    """Paths of a study directory (see the module docstring)."""

    root: Path

    @property
    def study_file(self) -> Path:
        """``study.json``."""
        return self.root / "study.json"

    @property
    def scenario_file(self) -> Path:
        """``scenario.toml``."""
        return self.root / "scenario.toml"

    @property
    def results_file(self) -> Path:
        """``results.parquet``."""
        return self.root / "results.parquet"

    @property
    def lock_file(self) -> Path:
        """``.lock``."""
        return self.root / ".lock"

    def subdirs(self) -> tuple[Path, ...]:
        """``runs``, ``failed``, ``details``, ``trajectories``."""
        return tuple(self.root / d for d in ("runs", "failed", "details", "trajectories"))

    def run_file(self, rid: str) -> Path:
        """``runs/<id>.parquet``."""
        return self.root / "runs" / f"{rid}.parquet"

    def failed_file(self, rid: str) -> Path:
        """``failed/<id>.json``."""
        return self.root / "failed" / f"{rid}.json"

    def details_file(self, rid: str) -> Path:
        """``details/<id>.json``."""
        return self.root / "details" / f"{rid}.json"

    def trajectory_file(self, rid: str) -> Path:
        """``trajectories/<id>.parquet``."""
        return self.root / "trajectories" / f"{rid}.parquet"


@dataclass(frozen=True)
class StudyPlan:
    """A sweep spec and its runs (what ``study.json`` holds).

    Attributes:
        base_config: the resolved base scenario (:func:`~hasim.runner.runs.config_dict`).
        sets: swept parameter -> its resolved values, in sweep order.
        seeds: the seeds of every combination.
        runs: every run, combinations in cartesian order, seeds innermost.
        trajectories: whether runs record trajectories.
        details: whether runs write ``details/<id>.json``.
        kind: the run kind of every run (``"scenario"`` for a sweep; see
            :class:`hasim.runner.runs.RunKind`); written to ``study.json`` when
            it is another kind.
    """

    base_config: dict[str, Any]
    sets: dict[str, list[Any]]
    seeds: tuple[int, ...]
    runs: tuple[RunSpec, ...]
    trajectories: bool = False
    details: bool = True
    kind: str = DEFAULT_KIND

    @property
    def param_names(self) -> tuple[str, ...]:
        """The swept parameters (the row columns after ``run_id`` and ``seed``)."""
        return tuple(self.sets)

    def identity(self) -> str:
        """What makes two specs the same study: the planned ids, columns and outputs."""
        ids = [r.run_id for r in self.runs]
        return _identity(ids, self.param_names, self.trajectories, self.details)

    def to_json(self) -> str:
        """``study.json`` text."""
        doc: dict[str, Any] = {
            "format": STUDY_FORMAT,
            "results_schema": RESULTS_SCHEMA_VERSION,
            **({} if self.kind == DEFAULT_KIND else {"kind": self.kind}),
            "base_config": self.base_config,
            "sets": self.sets,
            "seeds": list(self.seeds),
            "trajectories": self.trajectories,
            "details": self.details,
            "runs": [{"run_id": r.run_id, "seed": r.seed, "params": r.params} for r in self.runs],
        }
        return json.dumps(doc, indent=1, allow_nan=False) + "\n"


@dataclass(frozen=True)
class RunOutcome:
    """What a worker reports back for one run (the files are already on disk).

    Attributes:
        run_id: the run.
        ok: True when ``runs/<id>.parquet`` was written.
        error: ``"<type>: <message>"`` of a failed run.
        worker: ``host:pid`` of the process that executed it.
    """

    run_id: str
    ok: bool
    error: str | None = None
    worker: str = ""


def load_plan(root: Path) -> dict[str, Any]:
    """The parsed ``study.json`` of a study directory.

    Raises:
        StudyError: no study there, or an unreadable or foreign ``study.json``.
    """
    layout = StudyLayout(Path(root))
    try:
        doc = json.loads(layout.study_file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(f"{root}: not a study directory (no study.json)") from None
    except (OSError, ValueError) as exc:
        raise StudyError(f"{layout.study_file}: unreadable ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != STUDY_FORMAT or "runs" not in doc:
        raise StudyError(f"{layout.study_file}: not a hasim study.json (format {STUDY_FORMAT})")
    return doc


def _identity(ids: Sequence[str], params: Sequence[str], trajectories: bool, details: bool) -> str:
    return canonical_json(
        {
            "ids": sorted(ids),
            "params": list(params),
            "trajectories": trajectories,
            "details": details,
        }
    )


def _identity_of(doc: dict[str, Any]) -> str:
    ids = [r["run_id"] for r in doc["runs"]]
    return _identity(
        ids,
        list(doc.get("sets", {})),
        bool(doc.get("trajectories")),
        bool(doc.get("details", True)),
    )


def check_study_dir(root: Path, plan: StudyPlan, force: bool = False) -> None:
    """Refuse (read-only) a directory :func:`open_study` would refuse.

    Raises:
        StudyError: not a directory, foreign files, or another spec without ``force``.
    """
    _check_spec(StudyLayout(Path(root)), plan, force)


def _check_spec(layout: StudyLayout, plan: StudyPlan, force: bool) -> None:
    if layout.root.exists() and not layout.root.is_dir():
        raise StudyError(f"--out {layout.root}: exists and is not a directory")
    if not layout.study_file.exists():
        ours = {d.name for d in layout.subdirs()} | {layout.lock_file.name, WORKERS_LOCK}
        foreign = [
            p
            for p in (layout.root.iterdir() if layout.root.is_dir() else ())
            if p.name not in ours and not (p.name.startswith(".") and p.name.endswith(".tmp"))
        ]
        if foreign and not force:
            raise StudyError(
                f"--out {layout.root}: not empty and not a study directory (use --force)"
            )
        return
    if force:
        return
    if _identity_of(load_plan(layout.root)) != plan.identity():
        raise StudyError(
            f"--out {layout.root}: holds a study with another sweep spec (other runs, "
            "parameters or outputs); use another directory, or --force to replace study.json"
        )


def _lock(layout: StudyLayout) -> IO[bytes]:
    fh = open(layout.lock_file, "ab")  # held open (and locked) until the sweep ends
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return fh
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise StudyError(f"--out {layout.root}: another sweep is running into it") from None
    return fh


def _remove_stale_temps(layout: StudyLayout) -> int:
    """Delete the temporary files a killed sweep left behind; how many."""
    n = 0
    for d in (layout.root, *layout.subdirs()):
        for p in d.glob(".*.tmp"):
            if p.is_file():
                p.unlink(missing_ok=True)
                n += 1
    return n


@contextlib.contextmanager
def open_study(root: Path, plan: StudyPlan, base_toml: str, force: bool = False) -> Iterator[None]:
    """Check, lock and prepare a study directory for ``plan``; unlock at the end.

    Refuses a directory holding another spec unless ``force`` (then ``study.json``
    is replaced; rows on disk whose id and columns match the new spec are reused).
    Writes ``study.json`` and ``scenario.toml`` atomically and deletes stale
    temporary files.

    Raises:
        StudyError: another spec (without ``force``), locked, or not a directory.
        UserError: workers of an earlier sweep still run into it
            (:func:`hasim.runner.ownership.check_no_workers`).
    """
    layout = StudyLayout(Path(root))
    _check_spec(layout, plan, force)
    try:
        layout.root.mkdir(parents=True, exist_ok=True)
        for d in layout.subdirs():
            d.mkdir(exist_ok=True)
    except OSError as exc:
        raise StudyError(f"--out {layout.root}: cannot create it ({exc.strerror or exc})") from None
    fh = _lock(layout)
    try:
        check_no_workers(layout.root)  # an earlier sweep's orphans must be gone
        _check_spec(layout, plan, force)  # again, now that we hold the lock
        _remove_stale_temps(layout)
        atomic_write_text(layout.study_file, plan.to_json())
        atomic_write_text(layout.scenario_file, base_toml)
        yield
    finally:
        fh.close()


def _row_complete(path: Path, params: Sequence[str]) -> bool:
    """True when ``path`` is a readable one-row file of this results schema and params."""
    try:
        meta = pq.read_metadata(path)
    except (OSError, pa.ArrowException):
        return False
    kv = meta.metadata or {}
    return (
        meta.num_rows == 1
        and kv.get(META_SCHEMA) == str(RESULTS_SCHEMA_VERSION).encode()
        and kv.get(META_PARAMS) == canonical_json(list(params)).encode()
    )


def complete_ids(root: Path, ids: Sequence[str], params: Sequence[str]) -> set[str]:
    """The ids among ``ids`` whose ``runs/<id>.parquet`` is complete (they are skipped)."""
    layout = StudyLayout(Path(root))
    runs_dir = layout.root / "runs"
    if not runs_dir.is_dir():
        return set()
    present = {p.stem for p in runs_dir.glob("*.parquet")}
    return {rid for rid in ids if rid in present and _row_complete(layout.run_file(rid), params)}


def parquet_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    data: bytes = sink.getvalue().to_pybytes()
    return data
