"""The direction of the house (docs/design.md, "Layers"): imports point down, never round.

The module import graph is read from the source with :mod:`ast` (every ``import``,
also inside functions; imports under ``if TYPE_CHECKING:`` aside, they never run),
then checked:

* no cycle between modules;
* every import goes to a lower layer or stays inside its own package
  (:data:`LAYERS`): nothing below the CLI imports ``hasim.cli``, ``viz`` imports no
  study and no runner, the run-time pilot code imports no training code;
* no module is longer than :data:`MAX_LINES`.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "hasim"

LAYERS: dict[str, int] = {
    "hasim": 0,
    "hasim.units": 0,
    "hasim.types": 0,
    "hasim.io": 0,
    "hasim.stats": 0,
    "hasim.provenance": 0,
    "hasim.geometry": 1,
    "hasim.dynamics": 2,
    "hasim.saa": 3,
    "hasim.pilots": 4,
    "hasim.sim": 5,
    "hasim.scenarios": 6,
    "hasim.pilots.training": 7,
    "hasim.viz": 7,
    "hasim.runner": 8,
    "hasim.studies": 9,
    "hasim.cli": 10,
    "hasim.env": 10,
}
"""Layer of each package (the longest matching prefix applies). A module may import
modules of a strictly lower layer, or of its own package (the same longest prefix);
the foundation (layer 0: version, units, array types, file helpers, interval
statistics, provenance) may import itself, acyclically."""

MAX_LINES = 500
"""No module is longer than this (issue 11)."""


def module_name(path: Path) -> str:
    """``src/hasim/a/b.py`` -> ``hasim.a.b``; a package's ``__init__.py`` -> the package."""
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST, name: str, is_package: bool) -> Iterator[tuple[str, list[str], int]]:
    """(imported module, imported names, line) of every import that runs."""
    stack: list[ast.AST] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            yield target, [a.name for a in node.names], node.lineno
        stack.extend(ast.iter_child_nodes(node))


def import_graph() -> dict[str, dict[str, int]]:
    """module -> {imported hasim module: line}, over every module of ``src/hasim``."""
    files = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
    graph: dict[str, dict[str, int]] = {}
    for name, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        edges: dict[str, int] = {}
        for target, names, line in _imports(tree, name, path.name == "__init__.py"):
            if target != "hasim" and not target.startswith("hasim."):
                continue
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in files]
            for mod in subs or [target]:
                if mod in files and mod != name:
                    edges.setdefault(mod, line)
        graph[name] = edges
    return graph


def layer_of(module: str) -> tuple[str, int]:
    """(the package that sets the layer, its layer) of ``module``."""
    best = max((p for p in LAYERS if module == p or module.startswith(p + ".")), key=len)
    return best, LAYERS[best]


def find_cycle(graph: dict[str, dict[str, int]]) -> list[str] | None:
    """One import cycle (a list of modules, first == last), or None."""
    colour: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        colour[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, {})):
            if colour.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in colour and (found := visit(nxt)) is not None:
                return found
        path.pop()
        colour[node] = 2
        return None

    for start in sorted(graph):
        if start not in colour and (found := visit(start)) is not None:
            return found
    return None


def layer_violations(graph: dict[str, dict[str, int]]) -> list[str]:
    """Every import that goes up or sideways, as ``a (package, layer) -> b (...) line``."""
    out = []
    for mod, edges in sorted(graph.items()):
        pkg, rank = layer_of(mod)
        for target, line in sorted(edges.items()):
            tpkg, trank = layer_of(target)
            if tpkg != pkg and trank >= rank and not rank == trank == 0:
                out.append(f"{mod} ({pkg}, {rank}) -> {target} ({tpkg}, {trank}) line {line}")
    return out


GRAPH = import_graph()


def test_graph_sees_the_package() -> None:
    # the guard must look at the real tree: the CLI, the engine and the studies are there
    assert {"hasim.cli.main", "hasim.sim.engine", "hasim.studies.paper.run"} <= set(GRAPH)
    assert "hasim.sim.engine" in GRAPH["hasim.cli.run"] or any(
        "hasim.runner" in t for t in GRAPH["hasim.cli.run"]
    )
    assert len(GRAPH) > 100


def test_no_import_cycle() -> None:
    cycle = find_cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_imports_point_down() -> None:
    bad = layer_violations(GRAPH)
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_nothing_below_the_cli_imports_it() -> None:
    bad = [
        f"{m} -> {t}"
        for m, edges in GRAPH.items()
        if not m.startswith("hasim.cli")
        for t in edges
        if t.startswith("hasim.cli")
    ]
    assert not bad


def test_viz_imports_no_study_and_no_runner() -> None:
    bad = [
        f"{m} -> {t}"
        for m, edges in GRAPH.items()
        if m.startswith("hasim.viz")
        for t in edges
        if t.startswith(("hasim.studies", "hasim.runner", "hasim.pilots.training"))
    ]
    assert not bad


def test_cli_commands_do_not_import_main() -> None:
    # shared CLI helpers live in hasim.cli.common, so that main is never imported back
    bad = [m for m, edges in GRAPH.items() if "hasim.cli.main" in edges]
    assert not bad


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: p.name)
def test_module_size(path: Path) -> None:
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(SRC)}: {n} lines (at most {MAX_LINES})"


# --- the guard itself, on worked graphs -------------------------------------------


def test_guard_finds_a_cycle_and_an_upward_import() -> None:
    g = {"hasim.sim.a": {"hasim.sim.b": 1}, "hasim.sim.b": {"hasim.sim.a": 2}}
    assert find_cycle(g) == ["hasim.sim.a", "hasim.sim.b", "hasim.sim.a"]
    assert find_cycle({"hasim.sim.a": {"hasim.sim.b": 1}, "hasim.sim.b": {}}) is None
    up = {"hasim.viz.plot": {"hasim.studies.paper.run": 3}, "hasim.studies.paper.run": {}}
    assert layer_violations(up) == [
        "hasim.viz.plot (hasim.viz, 7) -> hasim.studies.paper.run (hasim.studies, 9) line 3"
    ]
    # sideways between packages of one layer is refused; inside one package it is fine
    side = {"hasim.viz.a": {"hasim.pilots.training.env": 1}, "hasim.viz.b": {"hasim.viz.a": 1}}
    assert len(layer_violations(side)) == 1
    assert layer_of("hasim.pilots.training.env") == ("hasim.pilots.training", 7)
    assert layer_of("hasim.pilots.levelk") == ("hasim.pilots", 4)


def test_guard_reads_lazy_imports_and_skips_type_checking() -> None:
    src = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from hasim.cli import main\n"
        "def f():\n    from hasim.sim import engine\n    import hasim.units\n"
        "from . import sibling\n"
    )
    found = {t for t, _, _ in _imports(ast.parse(src), "hasim.viz.x", False)}
    assert found == {"typing", "hasim.sim", "hasim.units", "hasim.viz"}
