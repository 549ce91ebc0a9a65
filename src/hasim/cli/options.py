"""Command-line options shared by several ``hasim`` commands."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["DOCS_DIR", "BatchOption", "DocsDirOption", "WriteDocsOption"]

DOCS_DIR = Path("docs")
"""Default of ``--docs-dir``."""
WriteDocsOption = Annotated[
    bool, typer.Option("--write-docs", help="Also update DOCS/results.md and its figures.")
]
"""``--write-docs``: also write the study's section of ``DOCS/results.md``."""
DocsDirOption = Annotated[Path, typer.Option("--docs-dir", help="The docs directory.")]
"""``--docs-dir DOCS``."""
BatchOption = Annotated[
    int | None,
    typer.Option(
        "--batch",
        min=1,
        max=4096,
        help="Seeds simulated together as worlds of one engine call (default: from the "
        "memory and the workers; 1: one run per call). The results do not change.",
    ),
]
"""``--batch W``: worlds per engine call (:mod:`hasim.runner.batching`)."""
