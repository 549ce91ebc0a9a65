"""File input/output helpers shared by the whole project (DESIGN 9, 11).

:class:`UserError` marks a failure caused by what the user gave us (a bad
scenario file, an output directory that already holds results, ...). The CLI
turns it into one line ``error: <message>`` on stderr and exit code 2, with no
traceback (DESIGN 11); every other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import json
from typing import Any

__all__ = ["UserError", "json_text"]


class UserError(Exception):
    """A mistake in the user's input; ``str(err)`` is a one-line, user-facing message."""


def json_text(doc: Any) -> str:
    """``doc`` as the JSON text of every result file: indent 2, no NaN, final newline."""
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"
