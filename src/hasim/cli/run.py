"""``hasim run SCENARIO.toml --out DIR``: simulate one scenario file (DESIGN 11).

The run directory (``config.toml``, ``summary.json``, ``trajectories.parquet``,
written atomically) is :func:`hasim.runner.rundir.run_scenario`; this module only
parses the flags, draws the progress bar and prints the summary.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from hasim.cli.common import step_progress
from hasim.runner.rundir import run_scenario, summary_json

__all__ = ["run_command"]


def _print_summary(console: Console, out: Path, summary: dict[str, Any]) -> None:
    console.print(
        f"[bold]{summary['scenario']}[/]: {summary['los_events']} LoS events, "
        f"{summary['nmac_events']} NMAC events -> {out}"
    )
    pairs = summary.get("pairs", [])
    if pairs:
        table = Table("pair", "min horizontal (nm)", "min vertical (ft)", "LoS", "NMAC")
        for p in pairs:
            table.add_row(
                f"{p['a']} / {p['b']}",
                f"{p['min_horizontal_nm']}",
                f"{p['min_vertical_ft']}",
                str(p["los_events"]),
                str(p["nmac_events"]),
            )
        console.print(table)


def run_command(
    scenario: Annotated[Path, typer.Argument(help="Scenario TOML file.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Result directory.", show_default=False)],
    json_out: Annotated[
        bool, typer.Option("--json", help="Also print summary.json to stdout.")
    ] = False,
    seed: Annotated[int | None, typer.Option(help="Override sim.seed.")] = None,
    record_every_s: Annotated[
        float | None, typer.Option("--record-every-s", help="Override sim.record_every_s.")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite results in an existing non-empty DIR.")
    ] = False,
) -> None:
    """Simulate SCENARIO and write DIR/config.toml, summary.json, trajectories.parquet."""
    with step_progress(Console(stderr=True)) as tick:
        summary = run_scenario(
            scenario, out, seed=seed, record_every_s=record_every_s, force=force, progress=tick
        )
    if json_out:
        typer.echo(summary_json(summary), nl=False)
    else:
        _print_summary(Console(), out, summary)
