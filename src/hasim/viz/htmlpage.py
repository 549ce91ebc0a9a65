"""A self-contained HTML page of sections: inline CSS, figures as ``data:`` URIs.

The building blocks of ``hasim paper``'s ``report.html`` (what goes into the sections
is :mod:`hasim.studies.paper.report`): no script, no network, nothing outside the
file but links the caller puts there. Every text is escaped here; section bodies are
HTML the caller made (e.g. with :func:`hasim.viz.mdhtml.markdown_to_html`).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["CSS", "Embedder", "Section", "kv_table", "png_data_uri", "pre", "render_page"]

CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.4}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f3f3f3}img{max-width:100%;display:block;margin:.6em 0}
code,pre{background:#f6f6f6;font-size:.88em}pre{padding:.6em;overflow-x:auto}
.quick{background:#fff3cd;border:1px solid #e0c060;padding:.5em}
.missing{color:#a00;font-weight:bold}.paper{color:#555}
"""
"""The page's style sheet (inline)."""


def png_data_uri(path: Path) -> str:
    """The PNG file as a ``data:image/png;base64,...`` URI."""
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


class Embedder:
    """Image resolver: files relative to ``root``, embedded as data URIs.

    Call it with ``(alt, relative path)``; a file that is not there becomes a visible
    "missing figure" paragraph and is listed in :attr:`missing`.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self.missing: list[str] = []

    def __call__(self, alt: str, rel: str) -> str:
        path = self.root / rel
        if not path.is_file():
            self.missing.append(rel)
            return f'<p class="missing">missing figure: {html.escape(rel)}</p>'
        return f'<img alt="{html.escape(alt)}" src="{png_data_uri(path)}">'


def kv_table(rows: Sequence[tuple[str, Any]]) -> str:
    """A two-column table, a header cell and a value per row (both escaped)."""
    body = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>" for k, v in rows
    )
    return f"<table>{body}</table>"


def pre(text: str) -> str:
    """Preformatted, escaped text."""
    return f"<pre>{html.escape(text)}</pre>"


@dataclass(frozen=True)
class Section:
    """One section of the page.

    Attributes:
        id: its anchor (``<section id=...>``), linked from the contents.
        title: its title in the contents (and as its heading with ``heading``).
        body: its HTML.
        heading: add ``<h2>title</h2>`` (False when the body brings its own heading).
    """

    id: str
    title: str
    body: str
    heading: bool = True


def render_page(
    title: str, heading_html: str, sections: Sequence[Section], preamble_html: str = ""
) -> str:
    """The whole page: ``<h1>`` (``heading_html``), the preamble, contents, sections."""
    toc = "".join(f'<li><a href="#{s.id}">{html.escape(s.title)}</a></li>' for s in sections)
    body = "".join(
        f'<section id="{s.id}">'
        + (f"<h2>{html.escape(s.title)}</h2>" if s.heading else "")
        + s.body
        + "</section>"
        for s in sections
    )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title>"
        f"<style>{CSS}</style></head><body>"
        f"<h1>{heading_html}</h1>"
        f"{preamble_html}<h2>Contents</h2><ol>{toc}</ol>{body}</body></html>\n"
    )
