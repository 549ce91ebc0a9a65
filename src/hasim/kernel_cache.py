"""numba's on-disk cache of hasim's kernels, invalidated when a kernel's dependencies change.

numba stamps a cached function with its own source file only. A kernel that calls a
kernel of another file (the SAA scan calls :func:`hasim.geometry.pruning_kernel.sweep_overlaps`)
or reads a constant of another module (numba freezes globals at compile time) keeps
its cached machine code when only that other file changes: the old code runs,
silently (numba's documentation, "Cache invalidation fails to recognize changes in
functions defined in a different file"; numba issue #1833). A ``git pull`` or
``git checkout`` in an editable install changes only the files that differ, so this
is a real way to get wrong results.

Importing this module (every kernel module does, before its first ``@numba.njit``)
wraps numba's cache locators so that the stamp of a function defined under the
``hasim`` package is numba's own stamp plus :func:`dependency_digest` of its file: a
hash of the file and of every hasim module it imports, followed through the kernel
modules (files that define cached kernels) and taken one level into the others (where
the constants live). A change to any of them changes the stamp, numba drops the stale
index and compiles again. The cache stays where numba puts it (``__pycache__`` beside
the source, or ``NUMBA_CACHE_DIR``); functions outside hasim keep numba's stamp.
Needs numba.
"""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path
from typing import Any

from numba.core import caching

__all__ = ["INSTALLED", "PACKAGE_ROOT", "dependency_digest", "hasim_imports", "install"]

PACKAGE_ROOT: Path = Path(__file__).resolve().parent
"""The ``hasim`` package directory: functions defined below it get the digest stamp."""

_KERNEL_MARK = "numba.njit(cache=True"
"""Text that makes a module a kernel module (its imports are followed)."""


def _module_file(root: Path, dotted: str) -> Path | None:
    """The source file of the hasim module ``dotted`` under ``root`` (None if none)."""
    parts = dotted.split(".")[1:]
    base = root.joinpath(*parts)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if parts and cand.is_file():
            return cand
    return None


def hasim_imports(path: Path, root: Path = PACKAGE_ROOT) -> list[Path]:
    """The files of the hasim modules that ``path`` imports (``from hasim.x import y``
    gives ``x``'s file, and ``y``'s if ``y`` is a submodule), sorted."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[Path] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] == "hasim":
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.split(".")[0] == "hasim"]
        for name in names:
            f = _module_file(root, name)
            if f is not None and f != path:
                found.add(f)
    return sorted(found)


def dependency_digest(path: Path, root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 of ``path`` and of the hasim modules it depends on (module docstring):
    the imports of kernel modules are followed, those of other modules are not."""
    start = path.resolve()
    seen: dict[Path, bytes] = {}
    todo = [start]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen[f] = f.read_bytes()
        if f == start or _KERNEL_MARK.encode() in seen[f]:
            todo.extend(hasim_imports(f, root))
    h = hashlib.sha256()
    for f in sorted(seen):
        h.update(str(f.relative_to(root)).encode())
        h.update(b"\0")
        h.update(seen[f])
        h.update(b"\0")
    return h.hexdigest()


@functools.cache
def _digest_of(py_file: str, st_mtime_ns: int) -> str | None:
    """:func:`dependency_digest` of a file under the package, else None (memoised per
    file and modification time)."""
    path = Path(py_file).resolve()
    if not path.is_relative_to(PACKAGE_ROOT):
        return None
    return dependency_digest(path)


class _DependencyStamp:
    """Mixin for numba's source-file locators: numba's stamp plus the dependency digest."""

    def get_source_stamp(self) -> Any:
        own = super().get_source_stamp()  # type: ignore[misc]
        py_file = getattr(self, "_py_file", None)  # numba's source-file locators set it
        if not isinstance(py_file, str) or not Path(py_file).is_file():
            return own
        path = Path(py_file)
        digest = _digest_of(str(path), path.stat().st_mtime_ns)
        return own if digest is None else (own, digest)


def install() -> bool:
    """Wrap numba's cache locators (idempotent); whether the wrapping is in place.

    False when this numba has no locator list where it is expected (the cache then
    behaves as numba's own, with the limitation of the module docstring).
    """
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None)
    if not isinstance(classes, list):
        return False
    for q, cls in enumerate(classes):
        if issubclass(cls, _DependencyStamp) or not hasattr(cls, "get_source_stamp"):
            continue
        classes[q] = type(f"Hasim{cls.__name__}", (_DependencyStamp, cls), {})
    return True


INSTALLED: bool = install()
"""Whether the kernels' stamps include their dependencies (:func:`install`)."""
