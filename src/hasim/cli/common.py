"""What every ``hasim`` command shares: exit codes, the one-line error, progress bars.

Commands import this module, never :mod:`hasim.cli.main` (which imports them).

Exit codes: 0 done (a sweep also with failed runs, counted); :data:`EXIT_ABORTED` (1)
the backend stopped part-way, a rerun resumes; :data:`EXIT_USER_ERROR` (2) a user
mistake (:class:`hasim.io.UserError`), printed as one line ``error: <message>`` on
stderr, with nothing written.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from hasim.io import UserError
from hasim.runner.study import RunOutcome
from hasim.runner.sweep import StudySummary

__all__ = [
    "EXIT_ABORTED",
    "EXIT_USER_ERROR",
    "SweepBar",
    "check_range",
    "fail",
    "print_error",
    "print_study_summary",
    "step_progress",
]

EXIT_USER_ERROR: int = 2
"""Exit code of a user mistake (as click uses for usage errors)."""
EXIT_ABORTED: int = 1
"""Exit code of a sweep the backend stopped (a worker died): rerunning it resumes."""


def print_error(message: str) -> None:
    """Print ``error: <message>`` as exactly one line on stderr."""
    console = Console(stderr=True, soft_wrap=True, highlight=False)
    one_line = " ".join(message.split())
    console.print(Text("error: ", style="bold red") + Text(one_line))


def check_range(
    flag: str, value: float | None, lo: float, hi: float, unit: str = "", *, lo_open: bool = False
) -> None:
    """Refuse a flag's number outside ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``), NaN and
    infinity included, with one line naming the flag and the range (``None``: not given).

    Raises:
        UserError: the value is outside the range.
    """
    if value is None:
        return
    ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        left = "(" if lo_open else "["
        raise UserError(f"{flag} {value:g}: must be a number in {left}{lo:.10g}, {hi:.10g}]{unit}")


def fail(exc: UserError | str, code: int = EXIT_USER_ERROR) -> typer.Exit:
    """Print the one-line error and return the exit to raise (``raise fail(exc) from None``)."""
    print_error(str(exc))
    return typer.Exit(code)


@contextlib.contextmanager
def step_progress(console: Console) -> Iterator[Callable[[int, int], None] | None]:
    """A "simulating" bar of engine steps on a terminal; yields its callback, else None."""
    if not console.is_terminal:
        yield None
        return
    with Progress(
        TextColumn("[bold]simulating"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} steps"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
    ) as bar:
        task = bar.add_task("sim", total=None)

        def tick(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield tick


class _RateColumn(ProgressColumn):
    """Runs per second since the sweep started."""

    def render(self, task: Task) -> Text:
        elapsed = task.elapsed or 0.0
        rate = task.completed / elapsed if elapsed > 0 else 0.0
        return Text(f"{rate:.2f} runs/s", style="progress.data.speed")


class SweepBar:
    """:class:`~hasim.runner.sweep.SweepObserver` drawing a rich progress bar."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.progress = Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("[red]{task.fields[failed]} failed"),
            _RateColumn(),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
        )
        self.task = self.progress.add_task("sweep", total=None, failed=0, start=False)
        self.failed = 0
        self.live = False

    def start(self, total: int, skipped: int) -> None:
        """The sweep starts ``total`` runs (``skipped`` were already complete)."""
        if skipped:
            self.console.print(f"{skipped} runs already complete: skipped")
        self.progress.update(self.task, total=total)
        self.progress.start_task(self.task)
        self.progress.start()
        self.live = True

    def stop(self) -> None:
        """End the live display (when it was started)."""
        if self.live:
            self.progress.stop()
            self.live = False

    def advance(self, outcome: RunOutcome) -> None:
        """One run finished (or failed)."""
        if not outcome.ok:
            self.failed += 1
        self.progress.update(self.task, advance=1, failed=self.failed)


def print_study_summary(console: Console, s: StudySummary) -> None:
    """The counts of a finished sweep, its first failures and where the results are."""
    line = (
        f"{s.n_runs} runs: {s.n_skipped} already complete, {s.n_done} done, "
        f"{s.n_failed} failed in {s.elapsed_s:.1f} s"
    )
    console.print(line, highlight=False)
    for o in s.failed[:5]:
        console.print(f"  failed {o.run_id}: {o.error}", highlight=False, soft_wrap=True)
    if s.n_failed:
        more = f" (and {s.n_failed - 5} more)" if s.n_failed > 5 else ""
        console.print(
            f"[yellow]{s.n_failed} failed runs{more}: see {s.out_dir / 'failed'}; "
            "a rerun retries them[/]"
        )
    if s.results_path is not None:
        console.print(f"results: {s.results_path}", highlight=False)
