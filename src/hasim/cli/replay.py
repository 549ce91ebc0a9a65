"""``hasim replay RUN_DIR --out replay.html``: a run's interactive replay page (DESIGN 11);
``hasim export RUN_DIR --out FILE.parquet|.csv [--start-utc T]``: its trajectories in the
``traffic`` library's layout (:mod:`hasim.runner.export`).

The page is one self-contained HTML file (plan view, 3D view, time slider, play
controls, colouring by kind or pilot level, LoS pairs highlighted); see
:mod:`hasim.viz.replay` and ``docs/replay.md``. Bad input is a
:class:`hasim.io.UserError` (one line on stderr, exit code 2, nothing written).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from hasim.viz.replay import DEFAULT_MAX_FRAMES, build_replay

__all__ = ["register", "replay_command"]


def replay_command(
    run_dir: Annotated[
        Path, typer.Argument(help="Run directory of `hasim run`.", show_default=False)
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="HTML file to write.")] = Path(
        "replay.html"
    ),
    max_frames: Annotated[
        int,
        typer.Option("--max-frames", min=2, help="Most frames embedded (spread evenly in time)."),
    ] = DEFAULT_MAX_FRAMES,
    world: Annotated[int, typer.Option("--world", min=0, help="World of the run to show.")] = 0,
) -> None:
    """Write a self-contained interactive replay page of RUN_DIR's trajectories."""
    path = build_replay(run_dir, out, max_frames=max_frames, world=world)
    size_mb = path.stat().st_size / 1e6
    Console().print(f"replay of {run_dir} -> {path} ({size_mb:.1f} MB)", highlight=False)


def export_command(
    run_dir: Annotated[
        Path, typer.Argument(help="Run directory of a run with a [frame].", show_default=False)
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="File to write: .parquet or .csv.")
    ] = Path("trajectories_traffic.parquet"),
    start_utc: Annotated[
        str,
        typer.Option("--start-utc", help="UTC time of the run's t = 0 (ISO 8601)."),
    ] = "1970-01-01T00:00:00+00:00",
    world: Annotated[int, typer.Option("--world", min=0, help="World of the run.")] = 0,
) -> None:
    """Write RUN_DIR's trajectories in the traffic library's layout (map positions, ft, kt)."""
    import datetime as dt

    from hasim.io import UserError
    from hasim.runner.export import export_traffic

    try:
        start = dt.datetime.fromisoformat(start_utc.replace("Z", "+00:00"))
    except ValueError:
        raise UserError(f"--start-utc {start_utc!r}: not an ISO 8601 time") from None
    n = export_traffic(run_dir, out, start_utc=start, world=world)
    Console().print(f"{n} rows of {run_dir} -> {out}", highlight=False)


def register(app: typer.Typer) -> None:
    """Add the ``replay`` and ``export`` commands to ``app``."""
    app.command("replay")(replay_command)
    app.command("export")(export_command)
