"""``hasim train``: train level-k policies, or evaluate them (DESIGN 6, 11; docs/pilots.md).

* ``hasim train --level K --horizon-nm D [--seed S] [--episodes N] [--rounds R] --out DIR``
  trains one policy (level k > 1 plays against the level-(k-1) policy of ``DIR``, else
  the shipped one; level 3, the best response to level 2, is trainable but not
  shipped) and writes ``DIR/level{K}_h{D}nm.npz`` and its ``.json`` sidecar.
* ``hasim train --all`` trains the six (levels 1, 2 x 5, 7.5, 10 nm; level 2 against
  the freshly trained level 1 of its horizon).
* ``--out`` defaults to the package's ``hasim/pilots/policies`` directory, which
  regenerates the shipped policies, but only for the shipped configuration (no
  ``--episodes``/``--rounds``, a shipped horizon); anything else needs ``--out``.
* ``hasim train --evaluate [--out DIR] [--eval-n 2000]`` prints the LoS table of the
  issue's closing figures (rates with 95% Wilson intervals) for the policies of
  ``DIR`` (default: the shipped ones); ``--json FILE`` also writes it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table

from hasim.cli.common import check_range
from hasim.io import UserError
from hasim.io.atomic import atomic_write_text

__all__ = ["register", "train_command"]


def _package_dir() -> Path:
    from hasim.pilots.policy_store import policies_dir

    d = policies_dir()
    if not isinstance(d, Path):
        raise UserError("the installed package is not a directory; give --out")
    return d


class _Bars:
    """One rich progress bar per training job: round, running average return, val LoS."""

    def __init__(self, bar: Progress, rounds: int) -> None:
        self.bar, self.rounds = bar, rounds
        self.tasks: dict[str, TaskID] = {}
        self.returns: dict[str, list[float]] = {}

    def add(self, name: str) -> None:
        self.tasks[name] = self.bar.add_task(name, total=self.rounds, ret="", los="")
        self.returns[name] = []

    def __call__(self, name: str, stats: Any) -> None:
        if name not in self.tasks:
            self.add(name)
        rets = self.returns[name]
        rets.append(stats.mean_return)
        avg = sum(rets[-5:]) / len(rets[-5:])
        self.bar.update(
            self.tasks[name],
            completed=stats.round + 1,
            ret=f"avg return {avg:8.1f}",
            los=f"val LoS {100 * stats.checkpoint.los_vs_prev:5.1f}%",
        )


def _progress(console: Console) -> Progress:
    return Progress(
        TextColumn("[bold]{task.description:>10}"),
        BarColumn(),
        TextColumn("round {task.completed}/{task.total}"),
        TextColumn("{task.fields[ret]}"),
        TextColumn("{task.fields[los]}"),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    )


def _evaluate(out: Path | None, n: int, json_path: Path | None, console: Console) -> None:
    from hasim.pilots.policy_store import (
        SHIPPED_HORIZONS_NM,
        SHIPPED_LEVELS,
        load_policy_file,
        policy_filename,
    )
    from hasim.pilots.training.evaluate import evaluate_table

    loader = None
    if out is not None:
        if not out.is_dir():
            raise UserError(f"--out {out}: no such directory")

        def loader(level: int, h: float) -> Any:
            return load_policy_file(out / policy_filename(level, h), level, h)

        missing = [
            policy_filename(k, h)
            for k in SHIPPED_LEVELS
            for h in SHIPPED_HORIZONS_NM
            if not (out / policy_filename(k, h)).is_file()
        ]
        if missing:
            raise UserError(f"--out {out}: missing {', '.join(missing)}")
    t0 = time.perf_counter()
    try:
        rows = evaluate_table(n=n, loader=loader)
    except (ValueError, FileNotFoundError) as exc:
        raise UserError(str(exc)) from None
    table = Table(
        "horizon", "pairing", "LoS", "rate", "95% interval", "own deviation (nm)",
        "final altitude offset, median (ft)",
    )  # fmt: skip
    for r in rows:
        lo, hi = r.ci95
        table.add_row(
            f"{r.horizon_nm:g} nm",
            r.pairing,
            f"{r.los}/{r.n}",
            f"{100 * r.rate:.1f}%",
            f"[{100 * lo:.1f}, {100 * hi:.1f}]%",
            f"{r.deviation_nm:.2f}",
            f"{r.alt_offset_ft:.0f}",
        )
    console.print(table)
    console.print(f"evaluated in {time.perf_counter() - t0:.0f} s")
    if json_path is not None:
        doc = {"encounters": n, "rows": [r.to_json() for r in rows]}
        atomic_write_text(json_path, json.dumps(doc, indent=2) + "\n")


def _curves(out: Path | None, png: Path, console: Console) -> None:
    """The validation curves of the policies in ``out`` (default: shipped) as one PNG."""
    from hasim.pilots.training.jobs import validation_history
    from hasim.viz.encounter_plots import save_png
    from hasim.viz.training_plots import validation_figure

    if out is not None and not out.is_dir():
        raise UserError(f"--out {out}: no such directory")
    if png.suffix.lower() != ".png" or png.is_dir():
        raise UserError(f"--curves {png}: expected a .png file name")
    try:
        hist = validation_history(out)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    if not hist:
        raise UserError(f"--out {out}: no policy sidecars there")
    fig = validation_figure(hist)
    try:
        save_png(fig, png)
    except OSError as exc:
        raise UserError(f"--curves {png}: cannot write ({exc.strerror or exc})") from None
    for (level, h), c in sorted(hist.items()):
        console.print(
            f"L{level} {h:g} nm: kept round {c['best']} "
            f"({100 * c['rate'][c['best']]:.1f}%), stable from round {c['stable']}"
        )
    console.print(f"-> {png}")


def train_command(
    level: Annotated[
        int | None, typer.Option("--level", help="Level to train (1, 2 or 3).")
    ] = None,
    horizon_nm: Annotated[
        float | None, typer.Option("--horizon-nm", help="Distance horizon, nm.")
    ] = None,
    all_: Annotated[bool, typer.Option("--all", help="Train the six shipped policies.")] = False,
    evaluate: Annotated[
        bool, typer.Option("--evaluate", help="Print the LoS table of the policies instead.")
    ] = False,
    seed: Annotated[int, typer.Option(min=0, max=2**64 - 1, help="Training seed.")] = 0,
    episodes: Annotated[
        int | None,
        typer.Option(min=1, max=10_000_000, help="Encounters per round (default: shipped config)."),
    ] = None,
    rounds: Annotated[
        int | None,
        typer.Option(min=1, max=100_000, help="Growing-batch rounds (default: shipped config)."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Policy directory (default: the package's).")
    ] = None,
    jobs: Annotated[
        int, typer.Option(min=1, max=4096, help="Parallel training processes for --all.")
    ] = 3,
    eval_n: Annotated[
        int, typer.Option("--eval-n", min=1, max=10_000_000, help="Encounters of --evaluate.")
    ] = 2000,
    json_path: Annotated[
        Path | None, typer.Option("--json", help="--evaluate: also write the table here.")
    ] = None,
    curves: Annotated[
        Path | None,
        typer.Option("--curves", help="Plot the validation curves of the policies to this PNG."),
    ] = None,
) -> None:
    """Train level-k policies by NFQ (writes .npz + .json sidecars), or --evaluate them."""
    from hasim.pilots.policy_store import SHIPPED_HORIZONS_NM, SHIPPED_LEVELS, TRAINABLE_LEVELS
    from hasim.pilots.training.blas import limit_blas_threads
    from hasim.pilots.training.jobs import shipped_config, train_all, train_and_save

    limit_blas_threads(1)
    console = Console(stderr=True)
    if evaluate:
        _evaluate(out, eval_n, json_path, Console())
        return
    if curves is not None:
        _curves(out, curves, Console())
        return
    overrides: dict[str, Any] = {}
    if episodes is not None:
        overrides["episodes_per_round"] = episodes
    if rounds is not None:
        overrides["rounds"] = rounds
    if all_ == (level is not None or horizon_nm is not None):
        raise UserError("give either --all or both --level and --horizon-nm")
    if not all_ and (level is None or horizon_nm is None):
        raise UserError("--level and --horizon-nm go together")
    if level is not None and level not in TRAINABLE_LEVELS:
        raise UserError(f"--level {level}: must be 1, 2 or 3")
    check_range("--horizon-nm", horizon_nm, 0.0, 100.0, " nm", lo_open=True)
    shipped = (
        not overrides
        and (horizon_nm is None or horizon_nm in SHIPPED_HORIZONS_NM)
        and (level is None or level in SHIPPED_LEVELS)
    )
    if out is None:
        if not shipped:
            raise UserError("--out is required unless regenerating a shipped policy")
        out = _package_dir()
    try:
        configs = [shipped_config(level or 1, horizon_nm or 10.0, seed, **overrides)]
    except (ValueError, TypeError) as exc:
        raise UserError(str(exc)) from None
    t0 = time.perf_counter()
    with _progress(console) as bar:
        bars = _Bars(bar, configs[0].rounds)
        try:
            if all_:
                paths = train_all(out, seed, jobs=jobs, progress=bars, **overrides)
            else:
                paths = [train_and_save(configs[0], out, progress=bars)]
        except (ValueError, FileNotFoundError) as exc:
            raise UserError(str(exc)) from None
    for p in paths:
        console.print(f"wrote {p} (+ {p.with_suffix('.json').name})")
    console.print(f"trained {len(paths)} in {time.perf_counter() - t0:.0f} s")


def register(app: typer.Typer) -> None:
    """Add the ``train`` command to ``app``."""
    app.command("train")(train_command)
