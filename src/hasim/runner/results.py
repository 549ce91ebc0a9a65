"""Aggregating a study: mean and 95% interval of every figure per combination (DESIGN 9-10).

Rows are read with pyarrow (``results.parquet`` when it is current, else the
``runs/<id>.parquet`` files of the plan, so an interrupted study can be inspected).
For each combination of the swept parameters: runs complete, failed and pending,
and for each scalar figure the number of values, the mean and a two-sided 95%
Student-t interval for the mean, ``mean +- t(0.975, n-1) s / sqrt(n)``.

Why Student-t: it is exact for normal figures, asymptotically right for any figure
of finite variance (runs are independent by construction: one seed each), closed
form and deterministic; a bootstrap would need its own seed and is no better for
the hundreds of runs a sweep has. For rare binary events (a few LoS in many runs)
the interval can reach below 0; such rates are better read with many runs. An
interval needs n >= 2 (``None`` otherwise); a constant figure has a zero-width one.
DuckDB users can query the same files directly (:func:`duckdb_connection`).
"""

from __future__ import annotations

import csv
import importlib
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from hasim.io import json_text
from hasim.io.atomic import atomic_write_bytes
from hasim.runner.runs import (
    META_PARAMS,
    META_SCHEMA,
    RESERVED_COLUMNS,
    RESULTS_SCHEMA_VERSION,
    canonical_json,
)
from hasim.runner.study import StudyError, StudyLayout, StudyPlan, load_plan, parquet_bytes
from hasim.stats import FigureStats, mean_interval

__all__ = [
    "FigureStats",
    "GroupResult",
    "aggregate",
    "duckdb_connection",
    "load_results",
    "mean_interval",
    "read_rows",
    "to_csv",
    "to_json",
    "to_rich_table",
    "write_results",
]


@dataclass(frozen=True)
class GroupResult:
    """One combination of swept parameters.

    Attributes:
        params: parameter -> value.
        n_runs: complete runs.
        n_failed: runs recorded as failed (and not complete).
        n_pending: planned runs neither complete nor failed (an interrupted sweep).
        figures: figure -> statistics.
    """

    params: dict[str, Any]
    n_runs: int
    n_failed: int
    n_pending: int
    figures: dict[str, FigureStats]


def load_results(root: str | Path) -> tuple[dict[str, Any], pa.Table | None]:
    """(``study.json``, the complete rows of the plan or ``None``).

    Uses ``results.parquet`` when it holds exactly the complete runs, else reads
    ``runs/<id>.parquet`` of every planned id: ``results.parquet`` is a cache of the
    runs' rows, so an unreadable, truncated or foreign one is rebuilt from them, not
    trusted.

    Raises:
        StudyError: not a study directory; an unreadable or foreign run file (named).
    """
    root = Path(root)
    doc = load_plan(root)
    layout = StudyLayout(root)
    ids = [r["run_id"] for r in doc["runs"]]
    complete = {rid for rid in ids if layout.run_file(rid).exists()}
    table = _read_table(layout.results_file) if layout.results_file.is_file() else None
    if table is not None and "run_id" in table.column_names:
        if set(table.column("run_id").to_pylist()) == complete:
            return doc, table.replace_schema_metadata(None)
    return doc, read_rows(root, ids)


def _read_table(path: Path) -> pa.Table | None:
    """The Parquet table at ``path``, or ``None`` when it cannot be read."""
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError):
        return None


def read_rows(root: Path, ids: Sequence[str]) -> pa.Table | None:
    """The rows of ``ids`` that are complete, concatenated and sorted by ``run_id``.

    Returns ``None`` when none is complete. Figures missing in a row (null) are
    unified with the other rows' type.
    """
    layout = StudyLayout(Path(root))
    tables = []
    for rid in sorted(ids):
        path = layout.run_file(rid)
        if path.exists():
            table = _read_table(path)
            if table is None or table.column_names[:1] != ["run_id"] or table.num_rows != 1:
                raise StudyError(
                    f"{path}: not a run row of this study (unreadable or foreign Parquet); "
                    "delete it to rerun that run"
                )
            if table.column("run_id")[0].as_py() != rid:
                raise StudyError(f"{path}: holds the row of another run")
            tables.append(table.replace_schema_metadata(None))
    if not tables:
        return None
    table = pa.concat_tables(tables, promote_options="permissive")
    return table.sort_by("run_id")


def write_results(root: Path, plan: StudyPlan) -> Path | None:
    """Write ``results.parquet``: every complete row of the plan, sorted by id (atomic).

    Returns its path, or ``None`` (and no file) when no run is complete.
    """
    layout = StudyLayout(Path(root))
    table = read_rows(layout.root, [r.run_id for r in plan.runs])
    if table is None:
        layout.results_file.unlink(missing_ok=True)
        return None
    meta = {
        META_SCHEMA: str(RESULTS_SCHEMA_VERSION).encode(),
        META_PARAMS: canonical_json(list(plan.param_names)).encode(),
    }
    table = table.replace_schema_metadata(meta)
    atomic_write_bytes(layout.results_file, parquet_bytes(table))
    return layout.results_file


def _key(params: dict[str, Any], names: Sequence[str]) -> str:
    return canonical_json([params.get(n) for n in names])


def aggregate(root: str | Path, figures: Sequence[str] | None = None) -> list[GroupResult]:
    """Statistics of every figure for every combination of the plan, in sweep order.

    Args:
        root: the study directory.
        figures: figures to keep (default: every scalar figure of the rows).

    Raises:
        StudyError: not a study directory, or an unknown figure name.
    """
    root = Path(root)
    doc, table = load_results(root)
    layout = StudyLayout(root)
    names = list(doc.get("sets", {}))
    order: list[str] = []
    groups: dict[str, dict[str, Any]] = {}
    for run in doc["runs"]:
        k = _key(run["params"], names)
        if k not in groups:
            order.append(k)
            groups[k] = {"params": dict(run["params"]), "ids": []}
        groups[k]["ids"].append(run["run_id"])
    all_figs = (
        []
        if table is None
        else [c for c in table.column_names if c not in (*RESERVED_COLUMNS, *names)]
    )
    if figures is not None:
        unknown = [f for f in figures if f not in all_figs]
        if unknown and table is not None:
            raise StudyError(
                f"--figures: unknown {', '.join(unknown)}; known: {', '.join(all_figs)}"
            )
        all_figs = [f for f in figures if f in all_figs]
    by_id: dict[str, int] = {}
    cols: dict[str, np.ndarray] = {}
    if table is not None:
        by_id = {rid: i for i, rid in enumerate(table.column("run_id").to_pylist())}
        for f in all_figs:
            col = table.column(f)
            col = col.cast(pa.float64()) if not pa.types.is_floating(col.type) else col
            cols[f] = col.to_numpy(zero_copy_only=False).astype(np.float64)
    out = []
    for k in order:
        ids = groups[k]["ids"]
        rows = np.asarray([by_id[r] for r in ids if r in by_id], dtype=np.int64)
        n_failed = sum(1 for r in ids if r not in by_id and layout.failed_file(r).exists())
        stats = {f: mean_interval(cols[f][rows]) for f in all_figs}
        out.append(
            GroupResult(
                groups[k]["params"],
                int(rows.size),
                n_failed,
                len(ids) - int(rows.size) - n_failed,
                stats,
            )
        )
    return out


def to_json(groups: Sequence[GroupResult]) -> str:
    """Groups as JSON text: ``[{params, n_runs, n_failed, n_pending, figures: {f: {...}}}]``."""
    doc = [
        {
            "params": g.params,
            "n_runs": g.n_runs,
            "n_failed": g.n_failed,
            "n_pending": g.n_pending,
            "figures": {f: s.as_doc() for f, s in g.figures.items()},
        }
        for g in groups
    ]
    return json_text(doc)


def _long_rows(groups: Sequence[GroupResult]) -> tuple[list[str], list[list[Any]]]:
    names = list(groups[0].params) if groups else []
    header = [
        *names,
        "n_runs",
        "n_failed",
        "n_pending",
        "figure",
        "n",
        "mean",
        "ci95_low",
        "ci95_high",
    ]
    rows = []
    for g in groups:
        head = [g.params.get(n) for n in names] + [g.n_runs, g.n_failed, g.n_pending]
        for f, s in g.figures.items():
            rows.append([*head, f, s.n, s.mean, s.ci_low, s.ci_high])
        if not g.figures:
            rows.append([*head, None, 0, None, None, None])
    return header, rows


def to_csv(groups: Sequence[GroupResult]) -> str:
    """Groups as CSV, one line per (combination, figure); floats exact (``repr``)."""
    header, rows = _long_rows(groups)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in row])
    return buf.getvalue()


def _fmt(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def to_rich_table(groups: Sequence[GroupResult], title: str = "") -> Any:
    """Groups as a :class:`rich.table.Table`, one section per combination."""
    from rich.table import Table

    header, rows = _long_rows(groups)
    n_params = len(header) - 8
    table = Table(title=title or None)
    short = {"n_runs": "runs", "n_failed": "failed", "n_pending": "pending"}
    for name in header[: n_params + 4]:
        right = name in short
        table.add_column(
            short.get(name, name), justify="right" if right else "left", overflow="fold"
        )
    table.add_column("n", justify="right")
    table.add_column("mean", justify="right", no_wrap=True)
    table.add_column("95% interval", justify="right", no_wrap=True)
    previous: list[Any] | None = None
    for row in rows:
        head = row[: n_params + 3]
        if previous is not None and head != previous:
            table.add_section()
        shown = [_fmt(v) for v in head] if head != previous else [""] * len(head)
        lo, hi = row[-2], row[-1]
        ci = "-" if lo is None else f"[{_fmt(lo)}, {_fmt(hi)}]"
        table.add_row(*shown, _fmt(row[n_params + 3]), _fmt(row[-4]), _fmt(row[-3]), ci)
        previous = head
    return table


def duckdb_connection(root: str | Path) -> Any:
    """A DuckDB connection with a view ``runs`` over the study's rows (DuckDB optional).

    Raises:
        StudyError: DuckDB is not installed, or no run is complete.
    """
    try:
        duckdb = importlib.import_module("duckdb")
    except ImportError:
        raise StudyError("DuckDB is not installed: pip install duckdb") from None
    _, table = load_results(root)
    if table is None:
        raise StudyError(f"{root}: no complete run yet")
    con = duckdb.connect()
    con.register("runs", table)
    return con
