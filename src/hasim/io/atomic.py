"""Atomic writes: a result file or directory appears whole or not at all (DESIGN 9).

A file is written under a temporary name in its own directory, flushed to disk and
renamed over the final name with :func:`os.replace` (atomic on POSIX and Windows
within one file system). A result directory is filled as a temporary sibling and
renamed into place at the end, so an interrupted run or sweep never leaves a
half-written result behind and "skip ids already on disk" stays correct.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path

from hasim.io import UserError

__all__ = [
    "atomic_dir",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_can_create",
    "pid_alive",
]


def _fsync_dir(path: Path) -> None:
    """Best-effort fsync of a directory so a rename survives a crash (POSIX only)."""
    if os.name != "posix":
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (the parent directory must exist).

    Readers see either the old file or the complete new one, never a prefix.
    """
    final = Path(path)
    tmp = final.with_name(f".{final.name}.{secrets.token_hex(6)}.tmp")
    # os.open with 0o666 (not mkstemp's 0o600) so the file gets the usual umask mode.
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(tmp, flags, 0o666)
    except OSError as exc:
        raise UserError(f"{final}: cannot write here ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(final.parent)


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically, encoded as ``encoding`` (newlines kept as given)."""
    atomic_write_bytes(path, text.encode(encoding))


def _missing_ancestors(path: Path) -> list[Path]:
    """Ancestors of ``path`` that do not exist yet, outermost first."""
    missing: list[Path] = []
    for parent in path.parents:
        if parent.exists():
            break
        missing.append(parent)
    return missing[::-1]


def _merge_into(src: Path, dst: Path) -> None:
    """Move every entry of ``src`` into the existing directory ``dst`` with os.replace.

    An entry of ``dst`` with the same name is replaced; other entries of ``dst`` are
    left alone. A same-named subdirectory is first moved aside into ``src`` (so the
    caller's cleanup of ``src`` deletes it), since os.replace cannot replace a
    non-empty directory.
    """
    trash = src / ".replaced"
    for entry in sorted(src.iterdir()):
        if entry == trash:
            continue
        target = dst / entry.name
        if target.is_dir() and not target.is_symlink():
            trash.mkdir(exist_ok=True)
            os.replace(target, trash / entry.name)
        os.replace(entry, target)


@contextlib.contextmanager
def atomic_dir(final_dir: str | os.PathLike[str], *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary sibling directory of ``final_dir``; move it into place on success.

    The temporary directory is named ``.<name>.<pid>-<random>.tmp``; one whose process
    is gone (killed with SIGKILL) is deleted by the next call for the same
    ``final_dir``. On normal exit: if ``final_dir`` does not exist or is empty, the temporary
    directory is renamed to it (one atomic rename); if it exists and is not empty,
    its same-named entries are replaced one by one with :func:`os.replace` when
    ``overwrite`` is true (other entries stay), else :class:`FileExistsError` is
    raised. On an exception the temporary directory is deleted, together with any
    parent directories this call created, and the exception propagates: nothing
    is left behind.

    Args:
        final_dir: the directory the results must end up in.
        overwrite: allow replacing files of an existing non-empty ``final_dir``.

    Raises:
        FileExistsError: ``final_dir`` exists, is not empty, and ``overwrite`` is false.
        NotADirectoryError: ``final_dir`` exists and is not a directory.
        hasim.io.UserError: the directory cannot be created there (a read-only or
            virtual file system, no permission); nothing is left behind.
    """
    final = Path(final_dir).absolute()
    if final.exists() and not final.is_dir():
        raise NotADirectoryError(f"{final} exists and is not a directory")
    created = _missing_ancestors(final)
    _remove_dead_temps(final)
    tmp = final.with_name(f".{final.name}.{os.getpid()}-{secrets.token_hex(6)}.tmp")
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()  # not mkdtemp: its 0o700 mode would stick to the renamed result
    except OSError as exc:
        _remove_created(created)
        raise UserError(
            f"{final_dir}: cannot create a directory here ({exc.strerror or exc})"
        ) from None
    try:
        yield tmp
        if final.is_dir() and any(final.iterdir()):
            if not overwrite:
                raise FileExistsError(f"{final} exists and is not empty")
            _merge_into(tmp, final)
            shutil.rmtree(tmp)
        else:
            if final.is_dir():
                final.rmdir()  # empty: a rename onto it is not portable
            os.replace(tmp, final)
        _fsync_dir(final.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise


def pid_alive(pid: int) -> bool:
    """True while a process ``pid`` exists on this machine (also when it is another
    user's, or an unreaped zombie)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _remove_dead_temps(final: Path) -> None:
    """Delete the temporary siblings of ``final`` whose writing process is gone (a run
    killed with SIGKILL cannot clean up after itself; its pid is in the name)."""
    if not final.parent.is_dir():
        return
    pattern = re.compile(re.escape(f".{final.name}.") + r"([0-9]+)-[0-9a-f]+\.tmp")
    for p in final.parent.iterdir():
        m = pattern.fullmatch(p.name)
        if m and p.is_dir() and not p.is_symlink() and not pid_alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)


def _remove_created(created: list[Path]) -> None:
    """Remove the (empty) ancestors a failed :func:`atomic_dir` created, innermost first."""
    for parent in reversed(created):
        with contextlib.suppress(OSError):
            parent.rmdir()


def check_can_create(path: str | os.PathLike[str], flag: str = "--out") -> None:
    """Refuse, before any work, an output directory that cannot be created where it is
    asked for (a read-only or virtual file system, no permission). It is created and
    removed again, with any parent this made; an existing directory passes.

    Raises:
        UserError: ``flag path: cannot create a directory here (reason)``.
    """
    final = Path(path).absolute()
    if final.is_dir():
        return
    created = [*_missing_ancestors(final), final]
    try:
        final.mkdir(parents=True)
    except OSError as exc:
        _remove_created(created)
        raise UserError(
            f"{flag} {path}: cannot create a directory here ({exc.strerror or exc})"
        ) from None
    _remove_created(created)
