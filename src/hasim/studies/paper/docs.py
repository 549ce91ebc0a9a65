"""``docs/results.md`` from a ``hasim paper`` directory: every study's section at once.

``hasim results-doc --paper DIR`` and ``hasim paper --write-docs`` call
:func:`write_paper_docs`; each section is the same Markdown the report renders
(:mod:`hasim.studies.paper.report`), so the docs and the report agree on every number.
"""

from __future__ import annotations

from pathlib import Path

from hasim.io import UserError
from hasim.studies.encounters.docs import write_encounters_docs
from hasim.studies.paper.report import SECTIONS
from hasim.studies.responsibility.daa_table import daa_markdown
from hasim.studies.responsibility.report import (
    INTERACTION_TITLE,
    write_responsibility_docs,
    write_sensitivity_docs,
)
from hasim.studies.results_doc import RESULTS_FILE, read_summary, update_section
from hasim.studies.scripted.docs import write_scripted_docs

__all__ = ["PAPER_SECTIONS", "write_paper_docs"]

PAPER_SECTIONS: tuple[str, ...] = (
    "encounters",
    "scripted",
    "responsibility",
    "interaction",
    "sensitivity",
    "daa",
)
"""The sections of ``results.md`` a paper directory writes (its stages of the same names)."""


def write_paper_docs(root: str | Path, docs_dir: str | Path) -> list[str]:
    """Write every section of ``DOCS/results.md`` whose stage ``root`` holds.

    Returns:
        The sections written, in :data:`PAPER_SECTIONS` order.

    Raises:
        UserError: ``root`` holds none of the stages (not a ``hasim paper`` directory).
    """
    root, docs = Path(root), Path(docs_dir)
    cmd = "`hasim paper --write-docs` / `hasim results-doc --paper DIR` (docs/paper.md)"
    done: list[str] = []
    if (root / "encounters" / "summary.json").is_file():
        write_encounters_docs(read_summary(root / "encounters"), docs)
        done.append("encounters")
    if (root / "scripted" / "summary.json").is_file():
        write_scripted_docs(read_summary(root / "scripted"), root / "scripted", docs)
        done.append("scripted")
    for stage, title in (("responsibility", None), ("interaction", INTERACTION_TITLE)):
        if (root / stage / "summary.json").is_file():
            write_responsibility_docs(root / stage, docs, section=stage, title=title, command=cmd)
            done.append(stage)
    if (root / "sensitivity" / "sensitivity_table.md").is_file():
        write_sensitivity_docs(root / "sensitivity", docs, section="sensitivity", command=cmd)
        done.append("sensitivity")
    if (root / "daa" / "summary.json").is_file():
        body = daa_markdown(read_summary(root / "daa"), SECTIONS["daa"])
        update_section(docs / RESULTS_FILE, "daa", body + f"\nWritten by {cmd}.\n")
        done.append("daa")
    if not done:
        raise UserError(f"--paper {root}: holds no study of hasim paper (run it first)")
    return done
