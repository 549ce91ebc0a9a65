"""The small Markdown subset of ``docs/results.md`` rendered to HTML (for ``hasim paper``).

The study sections of ``docs/results.md`` and the report share one source of text
(:mod:`hasim.studies.results_doc`, :mod:`hasim.studies.responsibility.report`),
so the report renders that Markdown instead of re-wording it. Supported, and all the
sections use: ATX headings (``#`` .. ``####``), paragraphs, ``- `` lists, pipe tables
with a ``|---|`` separator row, images ``![alt](path)`` on a line of their own, and
inline ``code``, ``**bold**``, ``*italic*``. Everything else is text: every character is
HTML-escaped before the inline markup is applied, so a summary value can never inject
markup. Images are embedded as ``data:`` URIs by a caller-supplied resolver, which keeps
the page self-contained (no network, no sibling files).
"""

from __future__ import annotations

import html
import re
from collections.abc import Callable

__all__ = ["inline", "markdown_to_html"]

_IMAGE = re.compile(r"^!\[([^\]]*)\]\(([^)\s]+)\)$")
_HEADING = re.compile(r"^(#{1,4})\s+(.*)$")
_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")
_ITALIC = re.compile(r"(?<![*\w])\*([^*\s][^*]*)\*(?![*\w])")

ImageResolver = Callable[[str, str], str]
"""``(alt, path) -> HTML`` of one image (e.g. an ``<img>`` with a ``data:`` URI)."""


def inline(text: str) -> str:
    """Escape ``text`` and apply inline code, bold and italic."""
    parts = _CODE.split(text)
    out = []
    for k, part in enumerate(parts):
        if k % 2:
            out.append(f"<code>{html.escape(part)}</code>")
        else:
            s = html.escape(part, quote=False)
            s = _BOLD.sub(r"<strong>\1</strong>", s)
            out.append(_ITALIC.sub(r"<em>\1</em>", s))
    return "".join(out)


def _cells(line: str) -> list[str]:
    body = line.strip()
    if body.startswith("|"):
        body = body[1:]
    if body.endswith("|"):
        body = body[:-1]
    return [c.strip() for c in body.split("|")]


def _is_separator(line: str) -> bool:
    cells = _cells(line)
    return bool(cells) and all(re.fullmatch(r":?-{3,}:?", c) for c in cells)


def _table(rows: list[str]) -> str:
    head = "".join(f"<th>{inline(c)}</th>" for c in _cells(rows[0]))
    body = "".join(
        "<tr>" + "".join(f"<td>{inline(c)}</td>" for c in _cells(r)) + "</tr>" for r in rows[2:]
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def markdown_to_html(text: str, image: ImageResolver, heading_offset: int = 0) -> str:
    """Render the Markdown subset of the module docstring.

    Args:
        text: the Markdown.
        image: renders one image line (the caller embeds the file).
        heading_offset: added to every heading level (capped at ``h6``), so a section's
            ``##`` can sit under the report's own ``h2``.

    Returns:
        An HTML fragment.
    """
    lines = text.splitlines()
    out: list[str] = []
    para: list[str] = []

    def flush() -> None:
        if para:
            out.append(f"<p>{inline(' '.join(para))}</p>")
            para.clear()

    k = 0
    while k < len(lines):
        line = lines[k].rstrip()
        stripped = line.strip()
        if not stripped or stripped.startswith("<!--"):
            flush()
            k += 1
            continue
        if m := _HEADING.match(stripped):
            flush()
            level = min(6, len(m.group(1)) + heading_offset)
            out.append(f"<h{level}>{inline(m.group(2))}</h{level}>")
            k += 1
            continue
        if m := _IMAGE.match(stripped):
            flush()
            out.append(image(m.group(1), m.group(2)))
            k += 1
            continue
        if stripped.startswith("|") and k + 1 < len(lines) and _is_separator(lines[k + 1]):
            flush()
            rows = [stripped, lines[k + 1]]
            k += 2
            while k < len(lines) and lines[k].strip().startswith("|"):
                rows.append(lines[k].strip())
                k += 1
            out.append(_table(rows))
            continue
        if stripped.startswith("- "):
            flush()
            items: list[str] = []
            while k < len(lines) and lines[k].strip().startswith("- "):
                items.append(f"<li>{inline(lines[k].strip()[2:])}</li>")
                k += 1
            out.append(f"<ul>{''.join(items)}</ul>")
            continue
        para.append(stripped)
        k += 1
    flush()
    return "\n".join(out)
