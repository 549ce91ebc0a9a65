"""The ``hasim`` command: a typer app and its entry point (DESIGN 11).

User mistakes (:class:`hasim.io.UserError`, e.g. a bad scenario file, and click's
usage errors: an unknown option, a flag value out of its range) print one line
``error: <message>`` on stderr and exit with code 2, without a traceback. Any other
exception is a bug and keeps its traceback.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

import typer

from hasim import __version__
from hasim.cli import airspace as airspace_cli
from hasim.cli import encounters as encounters_cli
from hasim.cli import importer as importer_cli
from hasim.cli import paper as paper_cli
from hasim.cli import replay as replay_cli
from hasim.cli import results as results_cli
from hasim.cli import scripted as scripted_cli
from hasim.cli import study as study_cli
from hasim.cli import sweep as sweep_cli
from hasim.cli import train as train_cli
from hasim.cli.common import EXIT_USER_ERROR, print_error
from hasim.cli.run import run_command
from hasim.io import UserError

__all__ = ["app", "main"]

app = typer.Typer(
    name="hasim",
    help="hasim: Hybrid Airspace SIMulator (level-k pilots, UAS sense and avoid).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
)


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"hasim {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_show_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """hasim: Hybrid Airspace SIMulator."""


app.command("run")(run_command)
sweep_cli.register(app)
results_cli.register(app)
importer_cli.register(app)
replay_cli.register(app)
train_cli.register(app)
encounters_cli.register(app)
scripted_cli.register(app)
airspace_cli.register(app)
study_cli.register(app)
paper_cli.register(app)


def main(argv: Sequence[str] | None = None) -> None:
    """Run the CLI (the ``hasim`` console script).

    Args:
        argv: arguments without the program name (default: ``sys.argv[1:]``).

    Raises:
        SystemExit: always; code 2 for a :class:`~hasim.io.UserError`.
    """
    try:
        rv = app(
            args=None if argv is None else list(argv), prog_name="hasim", standalone_mode=False
        )
    except UserError as exc:
        print_error(str(exc))
        raise SystemExit(EXIT_USER_ERROR) from None
    except Exception as exc:
        kinds = {c.__name__ for c in type(exc).__mro__}
        if "NoArgsIsHelpError" in kinds and getattr(exc, "ctx", None) is not None:
            typer.echo(exc.ctx.get_help())  # type: ignore[attr-defined]
            raise SystemExit(0) from None
        if "Abort" in kinds and "ClickException" not in kinds:  # Ctrl-C: click's Abort
            print_error("interrupted")
            raise SystemExit(130) from None
        if "ClickException" not in kinds:
            raise
        # click's usage errors (an unknown option, a value out of its range) and its
        # file errors: one line, as for a UserError
        ctx = getattr(exc, "ctx", None)
        where = f" (see {ctx.command_path} --help)" if "UsageError" in kinds and ctx else ""
        print_error(f"{exc.format_message()}{where}")  # type: ignore[attr-defined]
        raise SystemExit(EXIT_USER_ERROR) from None
    raise SystemExit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":
    main()
