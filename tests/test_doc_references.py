"""Every ``hasim.x.y`` name and ``src/hasim/...`` path the docs and docstrings cite exists.

Modules move (issue 11); a reference that no longer resolves sends a reader to the
wrong room. Checked: README.md and docs/*.md (dotted names in backticks, source paths),
and the Sphinx roles (``:mod:``, ``:func:``, ``:class:``, ``:data:``, ``:meth:``,
``:attr:``) of every docstring under ``src/hasim``.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SOURCES = sorted((ROOT / "src" / "hasim").rglob("*.py"))

_DOTTED = re.compile(r"(?<![\w/.-])(hasim(?:\.[A-Za-z_]\w*)+)")
_PATH = re.compile(r"\b(?:src/)?(hasim/[\w/]+\.py)\b")
_FROM = re.compile(r"^\s*from (hasim(?:\.\w+)*) import ([\w, ]+)$", re.MULTILINE)
_ROLE = re.compile(r":(?:mod|func|class|data|meth|attr|exc):`~?(hasim(?:\.[A-Za-z_]\w*)+)`")


def resolves(name: str) -> bool:
    """``name`` is a module, or an attribute (chain) of the longest importable prefix."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return attr == parts[-1] and _instance_attribute(obj, attr)
            obj = getattr(obj, attr)
        return True
    return False


def _instance_attribute(cls: object, attr: str) -> bool:
    """``attr`` is a field of a dataclass or pydantic model, or set as ``self.attr``."""
    if not inspect.isclass(cls):
        return False
    fields = getattr(cls, "__dataclass_fields__", None) or getattr(cls, "model_fields", None)
    if fields is not None and attr in fields:
        return True
    try:
        return f"self.{attr} =" in inspect.getsource(cls) or f"self.{attr}," in inspect.getsource(
            cls
        )
    except (OSError, TypeError):
        return False


def _doc_refs() -> list[tuple[str, str]]:
    out = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        out += [(path.name, m) for m in _DOTTED.findall(text)]
        out += [(path.name, m) for m in _PATH.findall(text)]
        for module, names in _FROM.findall(text):  # code examples
            out += [(path.name, f"{module}.{n.strip()}") for n in names.split(",") if n.strip()]
    return out


def _source_refs() -> list[tuple[str, str]]:
    out = []
    for path in SOURCES:
        text = path.read_text(encoding="utf-8")
        rel = str(path.relative_to(ROOT))
        out += [(rel, m) for m in _ROLE.findall(text)]
    return out


@pytest.mark.parametrize(("where", "ref"), sorted(set(_doc_refs())))
def test_doc_reference_exists(where: str, ref: str) -> None:
    if ref.endswith(".py"):
        assert (ROOT / "src" / ref).is_file(), f"{where}: {ref} does not exist"
    else:
        assert resolves(ref), f"{where}: {ref} does not resolve"


def test_docstring_references_exist() -> None:
    bad = sorted({f"{where}: {ref}" for where, ref in _source_refs() if not resolves(ref)})
    assert not bad, "unresolved references:\n" + "\n".join(bad)


def test_checker_on_worked_names() -> None:
    assert resolves("hasim.sim.engine.simulate")
    assert resolves("hasim.studies.encounters.difficult")
    assert resolves("hasim.studies.airspace.run.AirspaceRunConfig.mode")  # a pydantic field
    assert not resolves("hasim.experiments.difficult")
    assert not resolves("hasim.sim.engine.no_such_function")
    assert len(_doc_refs()) > 80 and len(_source_refs()) > 150  # it reads the real docs
