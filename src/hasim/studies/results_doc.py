"""``docs/results.md``: each study's figures beside the paper's numbers (issue 5, item 4).

Each study owns one marked section of the file, ``<!-- BEGIN encounters -->`` ...
``<!-- END encounters -->`` (``scripted``, ``responsibility``); :func:`update_section`
replaces only that section and keeps everything else (other studies write theirs).
Every number and every verdict in a section is computed from the study's
``summary.json`` (the sections: :mod:`hasim.studies.encounters.docs`,
:mod:`hasim.studies.scripted.docs`, :mod:`hasim.studies.responsibility.report`); a
paper rate *agrees* when it lies inside our 95% interval, otherwise the text says
"higher/lower by X points" (:func:`compare_rate`: our rate minus the paper's).
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hasim.io import UserError
from hasim.io.atomic import atomic_write_text

__all__ = [
    "RESULTS_FILE",
    "ci_text",
    "compare_rate",
    "copy_figures",
    "pct",
    "read_summary",
    "update_section",
]

RESULTS_FILE = "results.md"
_HEADER = (
    "# Results\n\nSections between BEGIN/END markers are written by commands; do not edit them.\n"
)


def update_section(path: Path, name: str, body: str) -> None:
    """Replace (or append) the ``name`` section of ``path``; everything else is kept."""
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    text = path.read_text(encoding="utf-8") if path.exists() else _HEADER
    block = f"{begin}\n{body.rstrip()}\n{end}"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    if pattern.search(text):
        text = pattern.sub(lambda _: block, text, count=1)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text if text.endswith("\n") else text + "\n")


def pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100.0 * x:.1f}%"


def ci_text(ci: Sequence[float | None] | None) -> str:
    if not ci or ci[0] is None or ci[1] is None:
        return "n/a"
    return f"[{100.0 * ci[0]:.1f}, {100.0 * ci[1]:.1f}]%"


def compare_rate(paper: float, ours: float | None, ci: Sequence[float | None] | None) -> str:
    """ "agrees within the interval" or "higher/lower by X points" (ours minus the paper's)."""
    if ours is None or not ci or ci[0] is None or ci[1] is None:
        return "not measured"
    if ci[0] <= paper <= ci[1]:
        return "agrees within the interval"
    word = "higher" if ours > paper else "lower"
    return f"{word} by {100.0 * abs(ours - paper):.1f} points"


def copy_figures(src: Path, names: Sequence[str], docs_dir: Path, prefix: str) -> dict[str, str]:
    fig_dir = docs_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}
    for name in names:
        target = fig_dir / f"{prefix}{name}"
        shutil.copyfile(src / name, target)
        out[name] = f"figures/{target.name}"
    return out


def read_summary(study_dir: str | Path, name: str = "summary.json") -> dict[str, Any]:
    """A study's ``summary.json`` (or ``name``) as a dict.

    Raises:
        UserError: the file is missing or not valid JSON.
    """
    path = Path(study_dir) / name
    try:
        doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{study_dir}: no {name} (run the study first)") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:  # JSONDecodeError
        raise UserError(f"{path}: not a readable summary ({str(exc)[:80]})") from None
    if not isinstance(doc, dict):
        raise UserError(f"{path}: not a summary (a JSON object expected)")
    return doc
