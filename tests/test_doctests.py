"""The examples in the docstrings run and print what they say (``>>>`` lines).

Every module of ``src/hasim`` is imported and its doctests are run with
:mod:`doctest` (``ELLIPSIS`` and ``NORMALIZE_WHITESPACE``); a module with no example
passes trivially, so the test counts the examples it ran.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import hasim

MODULES = sorted(m.name for m in pkgutil.walk_packages(hasim.__path__, "hasim."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, optionflags=flags, report=False)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"


def test_the_examples_are_found() -> None:
    finder = doctest.DocTestFinder()
    n = sum(len(t.examples) for name in MODULES for t in finder.find(importlib.import_module(name)))
    assert n >= 20
