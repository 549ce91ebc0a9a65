"""``hasim scripted [--out DIR] [--write-docs]``: the paper's two scripted encounters.

Paper IV-A, Figs. 6-17; DESIGN 8.2, 9.2. Ten runs (two scenarios x the paper's four
cases and the literal dynamic pilot), each
in ``DIR/<scenario>_<case>/`` in the layout of ``hasim run`` (so ``hasim replay`` works on
it), the figures ``DIR/*.png`` and ``DIR/summary.json``
(:func:`hasim.studies.scripted.study.run_scripted`). ``--write-docs`` copies the figures to
``DOCS/figures/`` and rewrites the ``scripted`` section of ``DOCS/results.md``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn

from hasim.cli.options import DOCS_DIR, DocsDirOption, WriteDocsOption
from hasim.io import UserError

__all__ = ["register", "scripted_command"]


def scripted_command(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path(
        "scripted_study"
    ),
    write_docs: WriteDocsOption = False,
    docs_dir: DocsDirOption = DOCS_DIR,
) -> None:
    """Scripted encounters 1 and 2 in five cases: trajectories, distances, summary."""
    from hasim.studies.scripted.study import run_scripted

    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    from hasim.io.atomic import check_can_create

    check_can_create(out)
    err = Console(stderr=True)
    with Progress(
        TextColumn("[bold]scripted runs"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        console=err,
        transient=True,
        disable=not err.is_terminal,
    ) as bar:
        task = bar.add_task("runs", total=None)

        def tick(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        doc = run_scripted(out, progress=tick)
    console = Console()
    for sk, sc in doc["scenarios"].items():
        for ck, c in sc["cases"].items():
            console.print(
                f"scenario {sk[1:]} {ck}: min {c['min_horizontal_nm']} nm / "
                f"{c['min_vertical_ft']} ft, LoS {'yes' if c['los'] else 'no'}"
            )
    console.print(f"-> {out}")
    if write_docs:
        from hasim.studies.scripted.docs import write_scripted_docs

        console.print(f"updated {write_scripted_docs(doc, out, docs_dir)}")


def register(app: typer.Typer) -> None:
    """Add ``scripted`` to ``app``."""
    app.command("scripted")(scripted_command)
