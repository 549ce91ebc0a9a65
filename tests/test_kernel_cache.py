"""The kernels' cache stamps include their dependencies (hasim.kernel_cache)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hasim.kernels import kernels_available

pytestmark = pytest.mark.skipif(not kernels_available(), reason="numba not installed")

SRC = Path(__file__).resolve().parents[1] / "src" / "hasim"


def _tree(root: Path) -> None:
    """A package: a_kernel -> b_kernel (kernel) -> d; a_kernel -> c (not a kernel) -> e."""
    mark = "@numba.njit(cache=True)\ndef f():\n    return 1\n"
    (root / "sub").mkdir()
    (root / "sub" / "__init__.py").write_text("")
    (root / "a_kernel.py").write_text(
        "from hasim.sub.b_kernel import g\nfrom hasim.c import K\n" + mark
    )
    (root / "sub" / "b_kernel.py").write_text("import hasim.d\n" + mark)
    (root / "c.py").write_text("from hasim.e import J\nK = 1\n")
    (root / "d.py").write_text("X = 1\n")
    (root / "e.py").write_text("J = 1\n")
    (root / "f.py").write_text("Y = 1\n")


def test_digest_follows_kernels_and_takes_one_step_into_other_modules(tmp_path: Path) -> None:
    from hasim.kernel_cache import dependency_digest, hasim_imports

    _tree(tmp_path)
    a = tmp_path / "a_kernel.py"
    assert hasim_imports(a, tmp_path) == sorted([tmp_path / "c.py", tmp_path / "sub/b_kernel.py"])
    base = dependency_digest(a, tmp_path)
    changed = {}
    for name in ("a_kernel.py", "sub/b_kernel.py", "c.py", "d.py", "e.py", "f.py"):
        f = tmp_path / name
        text = f.read_text()
        f.write_text(text + "# edited\n")
        changed[name] = dependency_digest(a, tmp_path) != base
        f.write_text(text)
    assert dependency_digest(a, tmp_path) == base
    # the kernel's own file, the kernel it calls and what that imports, the module
    # whose constant it reads: a change stales the cache; a module the constants'
    # module imports, or one not imported at all, does not
    assert changed == {
        "a_kernel.py": True, "sub/b_kernel.py": True, "c.py": True, "d.py": True,
        "e.py": False, "f.py": False,
    }  # fmt: skip


def test_every_kernel_module_installs_the_stamp() -> None:
    """A module that defines cached kernels imports hasim.kernel_cache (before its
    kernels are defined, since imports come first), so no kernel escapes the stamp."""
    from hasim.kernel_cache import hasim_imports

    mod = SRC / "kernel_cache.py"
    kernels = [
        f for f in sorted(SRC.rglob("*.py"))
        if "@numba.njit(cache=True" in f.read_text() and f != mod
    ]  # fmt: skip
    assert len(kernels) >= 15
    missing = [str(f.relative_to(SRC)) for f in kernels if mod not in hasim_imports(f, SRC)]
    assert missing == []


def test_a_loaded_kernel_is_stamped_with_its_dependencies() -> None:
    """The SAA scan's stamp carries the digest of scan_kernel.py and what it imports
    (pruning_kernel's sweep is compiled into it), numba's own stamp first."""
    from hasim import kernel_cache
    from hasim.saa import scan_kernel

    assert kernel_cache.INSTALLED and kernel_cache.install()  # idempotent
    locator = scan_kernel.scan._cache._impl.locator
    own, digest = locator.get_source_stamp()
    path = SRC / "saa" / "scan_kernel.py"
    assert digest == kernel_cache.dependency_digest(path)
    assert SRC / "geometry" / "pruning_kernel.py" in kernel_cache.hasim_imports(path)
    numba_locator = type(locator).__mro__[2]  # (the wrapper, the mixin, numba's class)
    assert own == numba_locator.get_source_stamp(locator)
