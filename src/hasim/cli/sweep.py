"""``hasim sweep SCENARIO.toml --set PATH=V1,V2 --seeds 0-99 --out DIR`` (DESIGN 9-11).

The cartesian product of every ``--set`` times the seeds, each run written
atomically into ``DIR`` by the worker that ran it (:mod:`hasim.runner.study`);
a rerun into the same ``DIR`` skips the runs already complete and retries the
failed ones. Exit code 0 when the sweep finished, even with failed runs (their
count is printed and each is recorded in ``DIR/failed/<id>.json``); 1 when the
backend stopped part-way (a worker process died, the scheduler was lost: rerun to
resume); 2 for a bad scenario, spec, backend or directory, with nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from hasim.cli.common import EXIT_ABORTED, SweepBar, fail, print_study_summary
from hasim.cli.options import BatchOption
from hasim.io import UserError
from hasim.runner.backends import BACKENDS
from hasim.runner.sweep import SweepAborted, parse_seeds, parse_sets, run_sweep

__all__ = ["register", "sweep_command"]


def sweep_command(
    scenario: Annotated[Path, typer.Argument(help="Base scenario TOML file.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Study directory.", show_default=False)],
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            "-s",
            help="PATH=V1,V2,... a config field and its values (repeat for a cartesian "
            "product); values are TOML literals, bare words are strings.",
            show_default=False,
        ),
    ] = None,
    seeds: Annotated[
        str | None,
        typer.Option(help="Seeds: 0-99, 0,3,7 or a mix (default: the scenario's sim.seed)."),
    ] = None,
    backend: Annotated[str, typer.Option(help=f"joblib backend: {', '.join(BACKENDS)}.")] = "loky",
    scheduler: Annotated[
        str | None,
        typer.Option(help="Dask scheduler (tcp://host:8786) or Ray address; default: local."),
    ] = None,
    n_jobs: Annotated[
        int | None, typer.Option("--n-jobs", "-j", help="Local workers (default: all cores).")
    ] = None,
    batch: BatchOption = None,
    duration_s: Annotated[
        float | None, typer.Option("--duration-s", help="Override [sim] duration_s.")
    ] = None,
    trajectories: Annotated[
        bool, typer.Option("--trajectories", help="Also write DIR/trajectories/<id>.parquet.")
    ] = False,
    details: Annotated[
        bool,
        typer.Option("--details/--no-details", help="Write DIR/details/<id>.json summaries."),
    ] = True,
    force: Annotated[
        bool, typer.Option("--force", help="Replace the spec of a DIR holding another study.")
    ] = False,
) -> None:
    """Run the cartesian product of --set values times --seeds into DIR (resumable)."""
    err = Console(stderr=True)
    try:
        parsed = parse_sets(sets or [])
        seed_list = parse_seeds(seeds) if seeds is not None else None
        if seed_list is None:
            from hasim.scenarios.loader import load_scenario

            seed_list = [load_scenario(scenario).sim.seed]
        bar = SweepBar(err)
        try:
            summary = run_sweep(
                scenario,
                parsed,
                seed_list,
                out,
                backend,
                scheduler=scheduler,
                n_jobs=n_jobs,
                batch=batch,
                duration_s=duration_s,
                trajectories=trajectories,
                details=details,
                force=force,
                observer=bar,
            )
        finally:
            bar.stop()
    except UserError as exc:
        raise fail(exc) from None
    except SweepAborted as exc:
        raise fail(str(exc), EXIT_ABORTED) from None
    print_study_summary(Console(), summary)


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""
    app.command("sweep")(sweep_command)
