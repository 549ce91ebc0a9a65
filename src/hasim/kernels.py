"""Choosing and loading the compiled kernels (docs/benchmarks.md, "Kernels").

The kernels are numba functions in modules of their layer, named ``*_kernel``
(:mod:`hasim.saa.scan_kernel`, :mod:`hasim.dynamics.dynamics_kernel`,
:mod:`hasim.sim.metrics_kernel`, :mod:`hasim.pilots.observation_kernel`, ...;
docs/design.md lists them), that import numba at their top. They give the numpy
reference path's bits (tested), so the path is a matter of speed only: a config that
does not name one gets :func:`auto_kernels`, the compiled path for runs long enough to
repay numba's import (about 0.7 s per process with its on-disk cache warm, about 25 s
once after an install), else numpy. They are imported only through
:func:`import_kernels`, when a run uses them. numba is a core dependency; where it
cannot be imported, the automatic choice is numpy, and asking for "compiled" is one
line, exit 2.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any, Literal

import numpy as np

from hasim.io import UserError

__all__ = [
    "AUTO_COMPILED_MIN_WORK",
    "NumbaMissingError",
    "as_contiguous",
    "auto_kernels",
    "import_kernels",
    "kernels_available",
]

AUTO_COMPILED_MIN_WORK: int = 200_000
"""Aircraft-steps (aircraft slots x worlds x steps) from which :func:`auto_kernels` picks
the compiled path. Set when numba's warm import took 0.57 s (what numpy spends on about
80000 aircraft-steps at 191 aircraft) and the compiled path saved about half of a step:
it paid from about 160000. With every kernel of the second round the warm load is
0.70 s (about 89000 aircraft-steps of numpy at N = 191) and the saving five sixths, so
it pays from about 107000; with the third round's decision kernels 0.69-0.76 s; the threshold
is kept (docs/benchmarks.md, "Kernels")."""


class NumbaMissingError(UserError, ImportError):
    """``kernels = "compiled"`` without numba installed (one-line message, CLI exit 2)."""


def kernels_available() -> bool:
    """Whether the compiled kernels can be used (numba is importable)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def auto_kernels(aircraft_steps: int) -> Literal["numpy", "compiled"]:
    """The kernel path of a run that does not name one (both give the same bits).

    Args:
        aircraft_steps: aircraft slots x worlds x steps of the run.
    """
    if aircraft_steps >= AUTO_COMPILED_MIN_WORK and kernels_available():
        return "compiled"
    return "numpy"


def import_kernels(module: str) -> Any:
    """Import a kernel module (e.g. ``"hasim.sim.metrics_kernel"``).

    Raises:
        NumbaMissingError: numba is not installed.
    """
    loaded = sys.modules.get(module)  # the per-step path: a dict lookup
    if loaded is not None:
        return loaded
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        if exc.name not in ("numba", "llvmlite"):
            raise
        raise NumbaMissingError(
            'kernels = "compiled" needs numba, which does not import here: reinstall hasim '
            '(numba is one of its dependencies) or use kernels = "numpy"'
        ) from None


def as_contiguous(dtype: type, *arrays: Any) -> list[np.ndarray]:
    """The arrays as C-contiguous ``dtype`` arrays (the layout the kernels compile for;
    arrays that already are come back as they are, without a copy)."""
    return [np.ascontiguousarray(a, dtype=dtype) for a in arrays]
