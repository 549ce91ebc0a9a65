"""``hasim study ...``: the paper's studies (DESIGN 9, 11). Here: ``hasim study responsibility``.

::

    hasim study responsibility [--seeds 0-29] [--resolvers fasano,mujumdar,mvp] \\
        [--modes manned,shared,uas] [--duration-s X] [--out DIR] [--config RUN.toml] \\
        [--preset paper|interaction] [--set PATH=V1,V2 ... [--one-at-a-time]] \\
        [--pilots trained|level0] [--backend loky|dask|ray] [--scheduler ADDR] \\
        [--n-jobs N] [--quick] [--trajectories] [--force] [--write-docs [--docs-dir docs]]

{manned, shared, uas} x resolvers x seeds through the study runner (resumable: a rerun
into DIR skips complete runs), then ``DIR/fig18..fig21*.png`` (paper Figs. 18-21),
``DIR/summary.json`` and ``DIR/responsibility_table.md``
(:func:`hasim.studies.responsibility.study.run_responsibility_study`). ``--quick`` is
the small version for tests and CI (2 seeds, 300 s, 40 manned aircraft, short UAS
plans). ``--write-docs`` also writes the ``responsibility`` section of
``DOCS/results.md`` and copies the figures to ``DOCS/figures/``. Exit codes as
``hasim sweep``: 0 finished (also with failed runs, counted), 1 the backend stopped
part-way (rerun to resume), 2 bad input (nothing written).

Other studies (encounters, scripted) add their commands to :data:`study_app`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from hasim.cli.common import EXIT_ABORTED, SweepBar, fail, print_study_summary
from hasim.cli.options import DOCS_DIR, BatchOption, DocsDirOption, WriteDocsOption
from hasim.io import UserError
from hasim.runner.backends import BACKENDS
from hasim.runner.sweep import SweepAborted, SweepError, parse_seeds, parse_sets

__all__ = ["register", "responsibility_command", "study_app"]

study_app = typer.Typer(
    name="study",
    help="The paper's studies (resumable, through the study runner).",
    no_args_is_help=True,
)
"""The ``hasim study`` command group."""


def _split(flag: str, text: str) -> list[str]:
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise SweepError(f"{flag} {text!r}: expected NAME[,NAME...]")
    return items


def _base(config: Path | None) -> dict[str, Any] | None:
    if config is None:
        return None
    from hasim.scenarios.loader import read_toml

    return read_toml(config, "a run config")


@study_app.command("responsibility")
def responsibility_command(
    out: Annotated[Path, typer.Option("--out", "-o", help="Study directory.")] = Path(
        "responsibility_study"
    ),
    seeds: Annotated[
        str | None, typer.Option(help="Seeds: 0-29 (default; --quick: 0-1), 0,3,7 or a mix.")
    ] = None,
    resolvers: Annotated[
        str, typer.Option(help="UAS resolvers (SAA1 = fasano, SAA2 = mujumdar, MVP = mvp).")
    ] = "fasano,mujumdar,mvp",
    modes: Annotated[str, typer.Option(help="Responsibility modes.")] = "manned,shared,uas",
    duration_s: Annotated[
        float | None,
        typer.Option("--duration-s", help="Simulated s per run (default: auto; --quick: 300)."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", help="Base run config TOML (AirspaceRunConfig).")
    ] = None,
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            "-s",
            help="PATH=V1,V2,... a run-config field to sweep (saa.lookahead_s, "
            "traffic.uas.count; repeat for a cartesian product): the claims are judged per "
            "configuration in DIR/sensitivity_table.md.",
            show_default=False,
        ),
    ] = None,
    one_at_a_time: Annotated[
        bool,
        typer.Option(
            "--one-at-a-time",
            help="Vary each --set path alone around the base config (the base first) "
            "instead of the cartesian product.",
        ),
    ] = False,
    preset: Annotated[
        str | None,
        typer.Option(
            help="A shipped base config: paper (the default) or interaction (30 UAS looking "
            "7 s ahead); --config fields override it."
        ),
    ] = None,
    pilots: Annotated[
        str | None, typer.Option(help="trained (default) or level0 (stand-in for levels 1, 2).")
    ] = None,
    backend: Annotated[str, typer.Option(help=f"joblib backend: {', '.join(BACKENDS)}.")] = "loky",
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler or Ray address; default: local.")
    ] = None,
    n_jobs: Annotated[
        int | None, typer.Option("--n-jobs", "-j", help="Local workers (default: all cores).")
    ] = None,
    batch: BatchOption = None,
    quick: Annotated[bool, typer.Option("--quick", help="Small version for tests and CI.")] = False,
    trajectories: Annotated[
        bool, typer.Option("--trajectories", help="Also write each run's trajectories.")
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="Replace the spec of a DIR holding another study.")
    ] = False,
    write_docs: WriteDocsOption = False,
    docs_dir: DocsDirOption = DOCS_DIR,
) -> None:
    """{manned, shared, uas} x resolvers x seeds, then paper Figs. 18-21, summary.json, table."""
    from hasim.studies.responsibility.claims import resolver_label
    from hasim.studies.responsibility.study import run_responsibility_study

    err = Console(stderr=True)
    try:
        seed_list = parse_seeds(seeds) if seeds is not None else None
        swept = parse_sets(sets or [])
        bar = SweepBar(err)
        try:
            res = run_responsibility_study(
                out,
                seeds=seed_list,
                modes=_split("--modes", modes),
                resolvers=_split("--resolvers", resolvers),
                base=_base(config),
                preset=preset,
                sets=swept or None,
                one_at_a_time=one_at_a_time,
                quick=quick,
                duration_s=duration_s,
                pilots=pilots,
                backend=backend,
                scheduler=scheduler,
                n_jobs=n_jobs,
                batch=batch,
                trajectories=trajectories,
                force=force,
                observer=bar,
            )
        finally:
            bar.stop()
    except UserError as exc:
        raise fail(exc) from None
    except SweepAborted as exc:
        raise fail(str(exc), EXIT_ABORTED) from None
    console = Console()
    print_study_summary(console, res.run)
    for c in res.claims:
        label = resolver_label(c.resolver)
        console.print(
            f"{c.claim.paper_figure} {label:5s} intervals: {c.verdict:14s} "
            f"paired: {c.paired_verdict:14s} {c.claim.text}",
            highlight=False,
            soft_wrap=True,
        )
    console.print(f"figures, summary.json, {res.table_path.name} -> {out}", highlight=False)
    if swept:
        console.print(f"per configuration: {out / 'sensitivity_table.md'}", highlight=False)
    if write_docs:
        from hasim.studies.responsibility.report import write_responsibility_docs

        doc = write_responsibility_docs(out, docs_dir)
        console.print(f"updated {doc}", highlight=False)


def register(app: typer.Typer) -> None:
    """Add the ``study`` command group (with ``study responsibility``) to ``app``."""
    app.add_typer(study_app, name="study")
