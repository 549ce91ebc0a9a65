"""``hasim airspace``: one run of the crowded airspace (DESIGN 7, 8.3, 11; paper II, IV-B).

::

    hasim airspace [--config RUN.toml] [--seed N] [--responsibility shared] \\
        [--resolver fasano] [--pilots trained|level0] [--duration-s X] [--out DIR] \\
        [--record-every-s 10] [--snapshot-s T] [--force] [--json]

``RUN.toml`` holds the fields of :class:`hasim.studies.airspace.run.AirspaceRunConfig`
(``mode``, ``resolver``, ``duration_s``, ``pilots``, ``[levels]``, ``[traffic]`` ...);
flags override it. Writes the run directory of
:func:`hasim.studies.airspace.rundir.run_airspace` (``config.toml``, ``airspace.toml``,
``summary.json``, ``airspace.png`` at ``--snapshot-s``, trajectories with
``--record-every-s``), atomically and only when the run finished.

Bad input prints one line and exits with code 2, writing nothing.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from hasim.cli.common import fail, step_progress
from hasim.io import UserError
from hasim.scenarios.loader import ScenarioError
from hasim.studies.airspace.run import AirspaceRunConfig, load_airspace_run
from hasim.studies.airspace.rundir import run_airspace

__all__ = ["airspace_command", "load_run_config", "register"]


def load_run_config(
    path: Path | None, overrides: dict[str, Any] | None = None
) -> AirspaceRunConfig:
    """:func:`~hasim.studies.airspace.run.load_airspace_run` with the flags that were
    given (None: not given); an invalid flag value is reported under the flag's name.

    Raises:
        ScenarioError: unreadable or invalid file, or an invalid override.
    """
    given = {k: v for k, v in (overrides or {}).items() if v is not None}
    try:
        return load_airspace_run(path, given)
    except ScenarioError as exc:
        key = exc.field.split(".")[0].split("[")[0]
        if key in given:
            flag = _FLAGS.get(key, key)
            raise ScenarioError(f"{flag} {given[key]}", exc.field, exc.problem) from None
        raise


_FLAGS = {
    "mode": "--responsibility",
    "resolver": "--resolver",
    "pilots": "--pilots",
    "duration_s": "--duration-s",
    "record_every_s": "--record-every-s",
}


def airspace_command(
    config: Annotated[
        Path | None, typer.Option("--config", help="Run config TOML (AirspaceRunConfig fields).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed: traffic, levels and engine.")] = 0,
    responsibility: Annotated[
        str | None, typer.Option(help="Mode: manned, shared or uas (default shared).")
    ] = None,
    resolver: Annotated[
        str | None, typer.Option(help="UAS resolver: fasano, mujumdar, mvp (default fasano).")
    ] = None,
    pilots: Annotated[
        str | None, typer.Option(help="trained (default) or level0 (stand-in for levels 1, 2).")
    ] = None,
    duration_s: Annotated[
        float | None,
        typer.Option("--duration-s", help="Simulated s (default: auto, UAS plans complete)."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Result directory.", show_default=False)
    ] = None,
    record_every_s: Annotated[
        float | None, typer.Option("--record-every-s", help="Write trajectories every X s.")
    ] = None,
    snapshot_s: Annotated[
        float, typer.Option("--snapshot-s", help="Time of the plan view airspace.png, s.")
    ] = 0.0,
    force: Annotated[bool, typer.Option("--force", help="Overwrite a non-empty DIR.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print summary.json.")] = False,
) -> None:
    """One crowded-airspace run: DIR/config.toml, summary.json, airspace.png [, trajectories]."""
    err = Console(stderr=True)
    overrides = {
        "mode": responsibility,
        "resolver": resolver,
        "pilots": pilots,
        "duration_s": duration_s,
        "record_every_s": record_every_s,
    }
    try:
        cfg = load_run_config(config, overrides)
        target = out or Path(f"airspace_{cfg.mode}_{cfg.resolver}_seed{seed}")
        with step_progress(err) as tick:
            summary = run_airspace(
                cfg, seed, target, snapshot_s=snapshot_s, force=force, progress=tick
            )
    except UserError as exc:
        raise fail(exc) from None
    if json_out:
        typer.echo(json.dumps(summary, indent=2, allow_nan=False))
        return
    t = summary["timings"]
    Console().print(
        f"[bold]{summary['mode']}[/] / {summary['resolver']} seed {seed}: "
        f"{summary['los_events_manned_uas']} manned-UAS and "
        f"{summary['los_events_manned_manned']} manned-manned LoS events, UAS completed "
        f"{summary['uas_completed']}/{summary['n_uas']}, {summary['duration_s']:g} s simulated "
        f"at {t['sim_s_per_wall_s']} sim-s/wall-s -> {target}",
        highlight=False,
    )


def register(app: typer.Typer) -> None:
    """Add the ``airspace`` command to ``app``."""
    app.command("airspace")(airspace_command)
