"""Best-effort cap on the BLAS threads of this process (used by ``hasim train``).

The pilot networks are tiny (15-20-20-1): multithreaded BLAS only adds overhead, and
on a 2-core machine under load a single thread is 3-6 times faster for their
matrix products (measured). The environment variables (``OPENBLAS_NUM_THREADS``
...) act only before numpy is imported, so this calls OpenBLAS's
``set_num_threads`` on the libraries already loaded (found in ``/proc/self/maps``;
Linux only). Anything unexpected is ignored: the cap is an optimisation, never a
requirement.
"""

from __future__ import annotations

import ctypes
import os

__all__ = ["limit_blas_threads"]

_SYMBOLS: tuple[str, ...] = (
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)


def limit_blas_threads(n: int = 1) -> bool:
    """Set the thread count of every loaded OpenBLAS to ``n``; True if one was found."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(n))  # for child processes
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            libs = {line.split()[-1] for line in fh if "openblas" in line.lower()}
    except OSError:
        return False
    done = False
    for path in sorted(libs):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SYMBOLS:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(int(n))
                done = True
                break
    return done
