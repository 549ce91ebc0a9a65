"""``hasim encounters`` (paper Fig. 5) and ``hasim results-doc`` (DESIGN 9.1, 11; issue 5).

::

    hasim encounters [--n 5000] [--horizons 5,7.5,10]
        [--pairings L1vL0,L2vL1,L1vL1,L2vL2,D1vL1,D2vL2,L0vL0] [--seed S] [--out DIR]
        [--t-cpa-s 90-150] [--min-range-nm 12] [--workers N] [--write-docs] [--docs-dir docs]
        [--well-clear]
    hasim results-doc [--paper DIR] [--encounters DIR] [--scripted DIR] [--docs-dir docs]

``encounters`` writes ``DIR/summary.json`` (deterministic: same seed, same bytes),
``DIR/encounters.parquet``, ``DIR/fig5.png`` and ``DIR/timings.json`` (wall time per
stage); :mod:`hasim.studies.encounters.study`. ``--write-docs`` also copies the
figure to ``DOCS/figures/`` and rewrites the ``encounters`` section of
``DOCS/results.md`` (:mod:`hasim.studies.results_doc`). ``results-doc`` rewrites the
sections from existing study directories without running anything (``--paper``: every
section from a ``hasim paper`` directory, :mod:`hasim.studies.paper.docs`). Bad input: one line
on stderr, exit code 2.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from hasim.cli.options import DOCS_DIR, DocsDirOption, WriteDocsOption
from hasim.io import UserError
from hasim.scenarios.encounters import EncounterParams
from hasim.scenarios.limits import MAX_SEED
from hasim.studies.encounters.docs import write_encounters_docs
from hasim.studies.encounters.study import (
    DEFAULT_PAIRINGS,
    EncounterStudyConfig,
    parse_pairing,
    run_encounter_study,
)
from hasim.studies.encounters.summary import write_encounter_study
from hasim.studies.results_doc import read_summary
from hasim.studies.scripted.docs import write_scripted_docs
from hasim.units import nm_to_m

__all__ = ["encounters_command", "register", "results_doc_command"]


def _items(flag: str, text: str) -> list[str]:
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise UserError(f"{flag} {text!r}: expected a comma-separated list")
    return items


def _generator(t_cpa_s: str, min_range_nm: float) -> EncounterParams:
    """The encounter distributions with the two flags applied (DESIGN 8.1 defaults)."""
    from hasim.scenarios.limits import ascii_float

    parts = t_cpa_s.split("-")
    try:
        lo, hi = (
            (ascii_float(parts[0]), ascii_float(parts[1]))
            if len(parts) == 2
            else (math.nan, math.nan)
        )
    except ValueError:
        lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise UserError(f"--t-cpa-s {t_cpa_s!r}: expected MIN-MAX in s, e.g. 90-150")
    if not (math.isfinite(min_range_nm) and min_range_nm >= 0):
        raise UserError(f"--min-range-nm {min_range_nm:g}: must be >= 0")
    base = EncounterParams()
    try:
        return dataclasses.replace(
            base, t_cpa_min_s=lo, t_cpa_max_s=hi, t_cpa_cap_s=max(base.t_cpa_cap_s, hi),
            min_range_m=nm_to_m(min_range_nm),
        )  # fmt: skip
    except ValueError as exc:
        raise UserError(f"--t-cpa-s {t_cpa_s!r}: {exc}") from None


def _config(
    n: int, horizons: str, pairings: str, seed: int, workers: int, params: EncounterParams,
    well_clear: bool = False,
) -> EncounterStudyConfig:  # fmt: skip
    from hasim.scenarios.fields import check_pilot_horizon_nm
    from hasim.scenarios.limits import ascii_float

    try:
        hs = tuple(ascii_float(h) for h in _items("--horizons", horizons))
    except ValueError:
        raise UserError(f"--horizons {horizons!r}: expected numbers of nm, e.g. 5,7.5,10") from None
    for h in hs:
        try:
            check_pilot_horizon_nm(h)
        except ValueError as exc:
            raise UserError(f"--horizons {horizons!r}: {exc}") from None
    try:
        ps = tuple(parse_pairing(p).name for p in _items("--pairings", pairings))
        return EncounterStudyConfig(
            n=n, horizons_nm=hs, pairings=ps, seed=seed, workers=workers, encounter_params=params,
            well_clear=well_clear,
        )  # fmt: skip
    except ValueError as exc:
        raise UserError(str(exc)) from None


def encounters_command(
    n: Annotated[
        int,
        typer.Option("--n", min=1, max=10_000_000, help="Encounters per horizon and pairing."),
    ] = 5000,
    horizons: Annotated[str, typer.Option(help="Distance horizons, nm.")] = "5,7.5,10",
    pairings: Annotated[
        str, typer.Option(help="Pairings: [LD]kv[LD]m (L level-k, D dynamic level-k).")
    ] = ",".join(DEFAULT_PAIRINGS),
    seed: Annotated[int, typer.Option(min=0, max=MAX_SEED, help="Seed of the encounters.")] = 0,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path(
        "encounters_study"
    ),
    workers: Annotated[
        int,
        typer.Option(min=1, max=4096, help="Processes over the difficult labels and the cases."),
    ] = 1,
    t_cpa_s: Annotated[
        str, typer.Option("--t-cpa-s", help="Time to the CPA at the start, MIN-MAX s.")
    ] = "90-150",
    min_range_nm: Annotated[
        float, typer.Option("--min-range-nm", help="Least initial range of the intruders, nm.")
    ] = 12.0,
    write_docs: WriteDocsOption = False,
    docs_dir: DocsDirOption = DOCS_DIR,
    well_clear: Annotated[
        bool,
        typer.Option(
            "--well-clear",
            help="Also measure loss of DO-365 DAA well clear (lowc_rate per case; docs/daa.md).",
        ),
    ] = False,
) -> None:
    """The single-encounter study (paper Fig. 5): LoS rates with the difficult share."""
    gen = _generator(t_cpa_s, min_range_nm)
    cfg = _config(n, horizons, pairings, seed, workers, gen, well_clear)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    from hasim.io.atomic import check_can_create

    check_can_create(out)
    err = Console(stderr=True)
    n_cases = len(cfg.horizons_nm) * len(cfg.pairings)
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=not err.is_terminal,
    ) as bar:
        tasks: dict[str, TaskID] = {
            "difficult": bar.add_task("difficult labels (horizons)", total=len(cfg.horizons_nm)),
            "cases": bar.add_task("simulations (horizon x pairing)", total=n_cases),
            "steps": bar.add_task("  steps of the current batch", total=None),
        }

        def tick(stage: str, done: int, total: int) -> None:
            bar.update(tasks[stage], completed=done, total=total)

        result = run_encounter_study(cfg, progress=tick)
    paths = write_encounter_study(result, out)
    console = Console()
    summary = read_summary(out)
    for h in cfg.horizons_nm:
        d = summary["difficult"][f"{h:g}"]
        by = summary["difficult_by_responders"][f"{h:g}"]
        labels = ", ".join(f"{k} {100 * (v['rate'] or 0):.1f}%" for k, v in by.items())
        rates = ", ".join(
            f"{p} {100 * (r['los_rate'] or 0):.1f}%"
            + (f" (LoWC {100 * (r['lowc_rate'] or 0):.1f}%)" if "lowc_rate" in r else "")
            for p, r in summary["results"][f"{h:g}"].items()
        )
        console.print(
            f"{h:g} nm: difficult (joint) {100 * (d['rate'] or 0):.1f}%, by responders "
            f"{labels}; LoS {rates}"
        )
    console.print(f"{result.timings_s['total']:.1f} s -> {paths['summary.json'].parent}")
    if write_docs:
        doc = write_encounters_docs(summary, docs_dir)
        console.print(f"updated {doc}")


def results_doc_command(
    paper: Annotated[
        Path | None,
        typer.Option(help="Directory of `hasim paper`: every section of its stages."),
    ] = None,
    encounters: Annotated[
        Path | None, typer.Option(help="Directory of `hasim encounters`.")
    ] = None,
    scripted: Annotated[Path | None, typer.Option(help="Directory of `hasim scripted`.")] = None,
    docs_dir: DocsDirOption = DOCS_DIR,
) -> None:
    """Rewrite sections of DOCS/results.md from study outputs (nothing is run)."""
    if paper is None and encounters is None and scripted is None:
        raise UserError("results-doc: give --paper DIR, --encounters DIR and/or --scripted DIR")
    if paper is not None:
        from hasim.studies.paper.docs import write_paper_docs

        done = write_paper_docs(paper, docs_dir)
        Console().print(
            f"{', '.join(done)} sections -> {Path(docs_dir) / 'results.md'}",
            highlight=False,
            soft_wrap=True,
        )
    if encounters is not None:
        path = write_encounters_docs(read_summary(encounters), docs_dir)
        Console().print(f"encounters section -> {path}")
    if scripted is not None:
        path = write_scripted_docs(read_summary(scripted), scripted, docs_dir)
        Console().print(f"scripted section -> {path}")


def register(app: typer.Typer) -> None:
    """Add ``encounters`` and ``results-doc`` to ``app``."""
    app.command("encounters")(encounters_command)
    app.command("results-doc")(results_doc_command)
