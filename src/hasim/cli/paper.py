"""``hasim paper [--out DIR] [--quick] [--n-jobs N] [--seeds N] [--write-docs [--docs-dir docs]]``.

Reproduces the paper into a report.

Runs every study of the paper from the shipped policies (encounters, scripted,
airspace, responsibility, replays; :mod:`hasim.studies.paper.run`) with a progress bar
per stage, then writes ``DIR/report.html`` (:mod:`hasim.studies.paper.report`);
``--write-docs`` also writes every study's section of ``DOCS/results.md``
(:mod:`hasim.studies.paper.docs`). Bad input: one line on stderr, exit code 2, nothing
written.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from hasim.cli.options import DOCS_DIR, DocsDirOption, WriteDocsOption

__all__ = ["paper_command", "register"]


class _Bars:
    """:class:`hasim.studies.paper.run.PaperProgress` on a rich console."""

    def __init__(self, err: Console, out: Console) -> None:
        self.err, self.out = err, out
        self.bar: Progress | None = None
        self.task: int | None = None

    def stage(self, name: str, index: int, total: int) -> None:
        self.bar = Progress(
            TextColumn(f"[bold][{index}/{total}] {name}"),
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=self.err,
            transient=True,
            disable=not self.err.is_terminal,
        )
        self.bar.start()
        self.task = self.bar.add_task("", total=None)

    def update(self, done: int, total: int | None, label: str = "") -> None:
        if self.bar is not None and self.task is not None:
            self.bar.update(self.task, completed=done, total=total, description=label)  # type: ignore[arg-type]

    def finished(self, name: str, seconds: float, message: str) -> None:
        self.stop()
        self.out.print(f"{name}: {message}, {seconds:.1f} s", highlight=False)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def paper_command(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("paper"),
    quick: Annotated[
        bool, typer.Option("--quick", help="Reduced studies (for CI, under a minute).")
    ] = False,
    n_jobs: Annotated[
        int | None,
        typer.Option("--n-jobs", "-j", min=1, help="Local workers (default: all cores)."),
    ] = None,
    seeds: Annotated[
        int | None,
        typer.Option(
            "--seeds",
            min=2,
            help="Seeds of the responsibility and interaction studies (default 30: 0-29 and "
            "3000-3029; e.g. 100 for the figures at 100 seeds).",
        ),
    ] = None,
    write_docs: WriteDocsOption = False,
    docs_dir: DocsDirOption = DOCS_DIR,
) -> None:
    """Run every study of the paper and write DIR/report.html (figures beside the paper's)."""
    from hasim.cli.common import EXIT_ABORTED, fail
    from hasim.runner.sweep import SweepAborted
    from hasim.studies.paper.run import MANIFEST_FILE, paper_plan, run_paper

    err, console = Console(stderr=True), Console()
    bars = _Bars(err, console)
    command = shlex.join(["hasim", *sys.argv[1:]]) if sys.argv else "hasim paper"
    try:
        plan = paper_plan(quick, n_jobs, seeds)
        report = run_paper(out, plan, progress=bars, command=command)
    except SweepAborted as exc:
        bars.stop()
        raise fail(f"{exc} (rerun the same command to resume)", EXIT_ABORTED) from None
    finally:
        bars.stop()
    console.print(f"report -> {report}", highlight=False)
    missing = json.loads((report.parent / MANIFEST_FILE).read_text("utf-8"))
    for rel in missing.get("report_missing_figures", []):
        err.print(f"warning: the report has no figure {rel} (a stage wrote none)", highlight=False)
    if write_docs:
        from hasim.studies.paper.docs import write_paper_docs

        done = write_paper_docs(out, docs_dir)
        console.print(
            f"{', '.join(done)} sections -> {docs_dir / 'results.md'}",
            highlight=False,
            soft_wrap=True,
        )


def register(app: typer.Typer) -> None:
    """Add ``paper`` to ``app``."""
    app.command("paper")(paper_command)
