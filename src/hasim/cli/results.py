"""``hasim results DIR [--format table|json|csv]``: a study's figures by swept parameters.

For every combination of the swept parameters: runs complete, failed and pending,
and for every scalar figure its mean and 95% Student-t interval
(:mod:`hasim.runner.results`). ``json`` and ``csv`` go to stdout.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from hasim.cli.common import fail
from hasim.io import UserError
from hasim.runner.results import aggregate, to_csv, to_json, to_rich_table

__all__ = ["Format", "register", "results_command"]


class Format(StrEnum):
    """Output formats of ``hasim results``."""

    table = "table"
    json = "json"
    csv = "csv"


def results_command(
    study: Annotated[Path, typer.Argument(help="Study directory (of hasim sweep).")],
    fmt: Annotated[Format, typer.Option("--format", "-f", help="Output format.")] = Format.table,
    figures: Annotated[
        str | None,
        typer.Option(help="Comma-separated figures to show (default: every figure)."),
    ] = None,
) -> None:
    """Mean and 95% interval of every figure per combination of swept parameters."""
    try:
        wanted = [f.strip() for f in figures.split(",") if f.strip()] if figures else None
        groups = aggregate(study, wanted)
    except UserError as exc:
        raise fail(exc) from None
    if fmt is Format.json:
        typer.echo(to_json(groups), nl=False)
    elif fmt is Format.csv:
        typer.echo(to_csv(groups), nl=False)
    else:
        console = Console()
        if not console.is_terminal:  # piped: no terminal width to fit, never fold names
            console = Console(width=200)
        console.print(to_rich_table(groups, title=f"study {study}"))


def register(app: typer.Typer) -> None:
    """Add the ``results`` command to ``app``."""
    app.command("results")(results_command)
