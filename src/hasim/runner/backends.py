"""Where runs execute: joblib on loky (default), Dask ``distributed`` or Ray (DESIGN 10).

joblib is the one parallel API; the study code calls :func:`parallel_map` and does
not change between backends:

- ``"loky"``: joblib's process pool on this machine (``n_jobs`` workers, default all
  cores), started under ``parallel_config(inner_max_num_threads=1)`` so that
  OpenMP/BLAS see one thread in every worker from its start.
- ``"dask"``: ``distributed.Client(scheduler)`` on a running scheduler, or a
  ``LocalCluster`` of ``n_jobs`` one-thread worker processes (environment pinned to
  one BLAS/OpenMP thread) when no scheduler is given; joblib's ``"dask"`` backend.
- ``"ray"``: ``ray.util.joblib.register_ray()`` and ``ray.init(address=scheduler)``
  (a local Ray when no address is given).

Dask and Ray are optional extras (``pip install hasim[dask]`` / ``hasim[ray]``),
imported only when chosen. Every task also calls :func:`pin_threads` first.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import re
import socket
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from hasim.io import UserError

__all__ = [
    "BACKENDS",
    "THREAD_VARS",
    "BackendError",
    "backend_context",
    "check_backend",
    "map_unordered",
    "parallel_map",
    "pin_threads",
]

BACKENDS: tuple[str, ...] = ("loky", "dask", "ray")
"""Backend names accepted by ``--backend``."""
THREAD_VARS: tuple[str, ...] = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
"""Environment variables that cap the threads of OpenMP and the BLAS libraries."""

CHUNK: int = 64
"""Items per joblib call on a backend without result generators (progress granularity)."""

T = TypeVar("T")
R = TypeVar("R")


class BackendError(UserError):
    """A backend that cannot be used (unknown, not installed, scheduler unreachable)."""


def pin_threads() -> None:
    """Cap OpenMP/BLAS at one thread in this process (one run per worker, no oversubscription).

    Sets :data:`THREAD_VARS` to ``"1"`` (effective for libraries initialised later and
    for child processes) and, when ``threadpoolctl`` is installed, limits the thread
    pools already loaded. loky and the local Dask cluster also set the variables before
    their workers start, which is what makes them effective for numpy's BLAS.
    """
    for var in THREAD_VARS:
        os.environ[var] = "1"
    try:
        threadpoolctl = importlib.import_module("threadpoolctl")
    except ImportError:
        return
    threadpoolctl.threadpool_limits(limits=1)


MAX_JOBS: int = 4096
"""Most local workers ``--n-jobs`` may ask for."""


def check_backend(backend: str, scheduler: str | None = None, n_jobs: int | None = None) -> None:
    """Check a backend choice before anything is written.

    Raises:
        BackendError: unknown backend, a scheduler given to loky, the package of the
            backend not installed, or ``n_jobs`` not -1 (all cores) or 1 to
            :data:`MAX_JOBS`.
    """
    if n_jobs is not None and not (n_jobs == -1 or 1 <= n_jobs <= MAX_JOBS):
        raise BackendError(f"--n-jobs {n_jobs}: give 1 to {MAX_JOBS} workers, or -1 for all cores")
    if backend not in BACKENDS:
        raise BackendError(f"--backend {backend!r}: unknown; choose one of {', '.join(BACKENDS)}")
    if backend == "loky" and scheduler is not None:
        raise BackendError("--scheduler needs --backend dask or ray")
    if backend == "dask":
        _import_distributed()
    elif backend == "ray":
        _import_ray()


def _import_distributed() -> Any:
    try:
        distributed = importlib.import_module("distributed")
    except ImportError:
        raise BackendError(
            "--backend dask needs dask.distributed: pip install 'hasim[dask]' "
            "(or pip install 'dask[distributed]')"
        ) from None
    return distributed


def _import_ray() -> Any:
    try:
        ray = importlib.import_module("ray")
        importlib.import_module("ray.util.joblib")
    except ImportError:
        raise BackendError(
            "--backend ray needs ray: pip install 'hasim[ray]' (or pip install ray)"
        ) from None
    return ray


def _worker_count(n_jobs: int | None) -> int:
    cpus = os.cpu_count() or 1
    if n_jobs is None or n_jobs == 0:
        return cpus
    return n_jobs if n_jobs > 0 else max(1, cpus + 1 + n_jobs)


def _probe(address: str) -> None:
    """Fail fast when nothing listens at a ``tcp://host:port`` address (Client retries 30 s)."""
    m = re.fullmatch(r"(?:tcp://)?\[?([^\]/]+?)\]?:(\d+)/?", address.strip())
    if m is None:
        return  # another protocol (tls://, ucx://, ...): let distributed handle it
    try:
        socket.create_connection((m.group(1), int(m.group(2))), timeout=10).close()
    except OSError as exc:
        raise BackendError(f"--scheduler {address}: cannot connect ({exc})") from None


@contextlib.contextmanager
def _dask(scheduler: str | None, n_jobs: int | None) -> Iterator[None]:
    distributed = _import_distributed()
    from joblib import parallel_config

    cluster = None
    try:
        if scheduler is None:
            cluster = distributed.LocalCluster(
                n_workers=_worker_count(n_jobs),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: never clash with a running cluster
                env={var: "1" for var in THREAD_VARS},
            )
            client = distributed.Client(cluster)
        else:
            _probe(scheduler)
            client = distributed.Client(scheduler, timeout="30s")
    except OSError as exc:
        if cluster is not None:
            cluster.close()
        raise BackendError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        with parallel_config(backend="dask"):
            yield
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@contextlib.contextmanager
def _ray(scheduler: str | None) -> Iterator[None]:
    ray = _import_ray()
    from joblib import parallel_config

    ray.util.joblib.register_ray()
    started = False
    if not ray.is_initialized():
        env = {"env_vars": {var: "1" for var in THREAD_VARS}}
        try:
            ray.init(address=scheduler, runtime_env=env, include_dashboard=False)
        except (ConnectionError, RuntimeError) as exc:
            raise BackendError(
                f"--scheduler {scheduler}: cannot start or join ray ({exc})"
            ) from None
        started = True
    try:
        with parallel_config(backend="ray"):
            yield
    finally:
        if started:
            ray.shutdown()


@contextlib.contextmanager
def backend_context(
    backend: str = "loky", scheduler: str | None = None, n_jobs: int | None = None
) -> Iterator[None]:
    """Make ``backend`` joblib's active backend for the duration of the block.

    Args:
        backend: ``"loky"``, ``"dask"`` or ``"ray"``.
        scheduler: address of a running Dask scheduler (``tcp://host:8786``) or Ray
            cluster (``ray://host:10001``, ``auto``); ``None``: start one locally.
        n_jobs: local workers (loky, local Dask cluster); ``None`` or ``-1``: all cores.

    Raises:
        BackendError: see :func:`check_backend`; an unreachable scheduler.
    """
    check_backend(backend, scheduler, n_jobs)
    if backend == "loky":
        from joblib import parallel_config

        with parallel_config(backend="loky", inner_max_num_threads=1):
            yield
    elif backend == "dask":
        with _dask(scheduler, n_jobs):
            yield
    else:
        with _ray(scheduler):
            yield


def map_unordered(
    fn: Callable[[T], R], items: Iterable[T], *, backend: str = "loky", n_jobs: int | None = None
) -> Iterator[R]:
    """``fn(item)`` for every item on joblib's active backend, as each one finishes.

    Call it inside :func:`backend_context` (``backend`` and ``n_jobs`` must be the
    ones given there). ``fn`` must be an importable module-level function (workers
    import it by name). Results come in completion order
    (``return_as="generator_unordered"``), so a caller can show progress; a backend
    that cannot yield results one by one (Ray's) gets the items in chunks of
    :data:`CHUNK` and yields each chunk when it is done. An exception raised by
    ``fn`` or by the backend stops the map.
    """
    from joblib import Parallel, delayed
    from joblib.parallel import get_active_backend

    jobs = -1 if backend != "loky" or n_jobs is None else n_jobs
    active, _ = get_active_backend()
    if getattr(active, "supports_return_generator", False):
        parallel = Parallel(n_jobs=jobs, return_as="generator_unordered")
        yield from parallel(delayed(fn)(item) for item in items)
        return
    todo = list(items)
    for start in range(0, len(todo), CHUNK):
        yield from Parallel(n_jobs=jobs)(delayed(fn)(x) for x in todo[start : start + CHUNK])


def parallel_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    backend: str = "loky",
    scheduler: str | None = None,
    n_jobs: int | None = None,
) -> Iterator[R]:
    """:func:`map_unordered` inside :func:`backend_context` (nothing started for no items)."""
    items = list(items)
    if not items:
        return
    with backend_context(backend, scheduler, n_jobs):
        yield from map_unordered(fn, items, backend=backend, n_jobs=n_jobs)
