"""The airspace kernels compiled ahead, in a background process, while ``hasim paper`` starts.

On a fresh install numba compiles each kernel at its first call and writes it to its
on-disk cache (``cache=True``). The airspace path's kernels take about 45 s to compile
on the 2-core machine (docs/paper.md), by default in the ``airspace`` stage, on one
core, while the other core waits. The stages before it leave a core idle for a while
(the encounter study's difficult labels, the scripted encounters). :func:`start_warmup`
flies a few 20 s airspace batches there, at low priority, with the configurations the
later stages use (each resolver, the DO-365 monitor and its resolver), so their kernels
are compiled and cached before the stages need them. It writes nothing but numba's
cache and throws its results away: the study's results do not depend on it, only
where the compilation happens. With the cache already warm it only loads it (a few
seconds on the idle core).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Mapping, Sequence
from multiprocessing.process import BaseProcess
from typing import Any

__all__ = ["WARMUP_DURATION_S", "start_warmup", "stop_warmup", "warm_kernels", "warmup_configs"]

WARMUP_DURATION_S: float = 20.0
"""Simulated time of each warm-up batch, s (long enough for every phase to run)."""


def warmup_configs(airspace: Mapping[str, Any], resolvers: Sequence[str]) -> list[dict[str, Any]]:
    """The airspace run configs whose batches compile the later stages' kernels: the
    ``airspace`` stage's config with each resolver, and with DO-365 alerting and the
    ``daa_bands`` resolver; compiled kernels, :data:`WARMUP_DURATION_S`, no recording."""
    base = {k: v for k, v in airspace.items() if k not in ("record_every_s", "duration_s")}
    base |= {"duration_s": WARMUP_DURATION_S, "kernels": "compiled"}
    out = [base | {"resolver": r} for r in dict.fromkeys(resolvers)]
    out.append(base | {"resolver": "daa_bands", "daa": {"alerting": "DO_365B_no_SUM"}})
    return out


def warm_kernels(configs: Sequence[Mapping[str, Any]]) -> int:
    """Fly a 2-world batch of each config (results thrown away); the number flown.

    Raises:
        hasim.io.UserError, ValueError: a bad config (the background process ignores it).
    """
    from hasim.studies.airspace.batch import simulate_airspace_batch
    from hasim.studies.airspace.run import parse_airspace_run

    for k, data in enumerate(configs):
        simulate_airspace_batch(parse_airspace_run(dict(data), f"warm-up {k}"), [0, 1])
    return len(configs)


def _child(configs: Sequence[Mapping[str, Any]]) -> None:
    """The background process: low priority, one BLAS thread, silent, never raises."""
    from hasim.runner.backends import pin_threads

    with contextlib.suppress(OSError):
        os.nice(10)
    pin_threads()
    with open(os.devnull, "w", encoding="utf-8") as sink:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            with contextlib.suppress(Exception):
                warm_kernels(configs)


def start_warmup(configs: Sequence[Mapping[str, Any]]) -> BaseProcess | None:
    """Start :func:`warm_kernels` of ``configs`` in a daemon process (None where it cannot
    start: the stages then compile as before)."""
    try:
        proc = multiprocessing.get_context("spawn").Process(
            target=_child, args=([dict(c) for c in configs],), daemon=True, name="hasim-warmup"
        )
        proc.start()
    except (OSError, RuntimeError):
        return None
    return proc


def stop_warmup(proc: BaseProcess | None) -> None:
    """End the background process if it still runs (numba writes each cache file to a
    temporary file and renames it, numba/numba#3470, so stopping it mid-compilation
    leaves no partial entry)."""
    if proc is None:
        return
    if proc.is_alive():
        proc.terminate()
    proc.join(timeout=5.0)
