"""Sweeps own their workers (issue 15, item 5).

Two mechanisms, both needed:

* **Workers die with their sweep.** Every task of a local sweep carries the pid of the
  sweep's process (the *owner*). The first task a worker process runs starts one
  daemon thread that checks every :data:`WATCH_PERIOD_S` whether the owner still lives
  (for a loky worker, the owner is its parent: being re-parented means the owner
  died, even while it is an unreaped zombie); when it does not, the worker exits at
  once (``os._exit``), mid-run if need be. A run's files are written atomically, so
  an exit mid-run leaves nothing that a resume would mistake for a result.
* **A resume waits for the directory.** A worker holds a shared ``flock`` on
  ``DIR/.workers.lock`` while it runs a task; a sweep that starts into ``DIR`` takes
  the lock exclusively for a moment and refuses to run (one line, exit 2) when a
  worker of an earlier sweep still holds it.

Tasks of a remote cluster (a Dask scheduler address, a Ray cluster) carry no owner: a
pid means nothing on another machine, and such workers belong to the cluster.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from hasim.io import UserError
from hasim.io.atomic import pid_alive

__all__ = ["WATCH_PERIOD_S", "WORKERS_LOCK", "check_no_workers", "holding_study", "watch_owner"]

WORKERS_LOCK = ".workers.lock"
"""File in a study directory that running workers hold (shared ``flock``)."""
WATCH_PERIOD_S = 0.25
"""How often a worker checks that its sweep's process lives, s."""
EXIT_ORPHANED = 70
"""Exit status of a worker whose sweep died."""

# Per worker process: the owners already watched. A process-wide set is the right
# scope here: a watchdog thread belongs to the process, not to a call.
_watched: set[int] = set()
_watched_lock = threading.Lock()


def _watch(owner: int, parent: int) -> None:
    while True:
        time.sleep(WATCH_PERIOD_S)
        orphaned = parent == owner and os.getppid() != owner
        if orphaned or not pid_alive(owner):
            os._exit(EXIT_ORPHANED)


def watch_owner(owner_pid: int | None) -> None:
    """Make this worker process exit within :data:`WATCH_PERIOD_S` of ``owner_pid``'s
    death (module docstring). No-op for ``None`` or in the owner's own process."""
    if owner_pid is None or owner_pid == os.getpid():
        return
    with _watched_lock:
        if owner_pid in _watched:
            return
        _watched.add(owner_pid)
    thread = threading.Thread(
        target=_watch, args=(owner_pid, os.getppid()), name="hasim-owner-watch", daemon=True
    )
    thread.start()


@contextlib.contextmanager
def holding_study(root: str | Path) -> Iterator[None]:
    """Hold a shared lock on ``root/.workers.lock`` for the duration of a task."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    with open(Path(root) / WORKERS_LOCK, "ab") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_SH)
        yield


def check_no_workers(root: str | Path, wait_s: float = 8 * WATCH_PERIOD_S) -> None:
    """Refuse a study directory that a worker of an earlier sweep still writes into.

    The workers of a sweep that just died exit within :data:`WATCH_PERIOD_S`, so a
    rerun started right after a kill waits up to ``wait_s`` for them before it refuses.

    Raises:
        UserError: a worker still holds ``root/.workers.lock`` after ``wait_s``.
    """
    try:
        import fcntl
    except ImportError:
        return
    path = Path(root) / WORKERS_LOCK
    deadline = time.monotonic() + wait_s
    with open(path, "ab") as fh:
        while True:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                if time.monotonic() >= deadline:
                    raise UserError(
                        f"--out {root}: workers of an earlier sweep are still running into "
                        "it; wait until they exit (a local sweep's stop within a second of "
                        "it) or kill them"
                    ) from None
                time.sleep(0.05)
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
