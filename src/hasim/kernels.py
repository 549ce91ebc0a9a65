"""Loading the compiled kernels (``kernels = "compiled"``; docs/benchmarks.md, "Kernels").

The kernels are numba functions in modules of their layer
(:mod:`hasim.saa.scan_kernel`, :mod:`hasim.dynamics.dynamics_kernel`,
:mod:`hasim.sim.metrics_kernel`) that import numba at their top; numba is the
``kernels`` extra, so they are imported only through :func:`import_kernels`, when a
run asks for them. A missing numba is a user's environment problem: one line, exit 2.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from hasim.io import UserError

__all__ = ["NumbaMissingError", "as_contiguous", "import_kernels", "kernels_available"]


class NumbaMissingError(UserError, ImportError):
    """``kernels = "compiled"`` without numba installed (one-line message, CLI exit 2)."""


def kernels_available() -> bool:
    """Whether the compiled kernels can be used (numba is importable)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def import_kernels(module: str) -> Any:
    """Import a kernel module (e.g. ``"hasim.sim.metrics_kernel"``).

    Raises:
        NumbaMissingError: numba is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        if exc.name not in ("numba", "llvmlite"):
            raise
        raise NumbaMissingError(
            'kernels = "compiled" needs numba: pip install "hasim[kernels]" (or use "numpy")'
        ) from None


def as_contiguous(dtype: type, *arrays: Any) -> list[np.ndarray]:
    """The arrays as C-contiguous ``dtype`` arrays (the layout the kernels compile for;
    arrays that already are come back as they are, without a copy)."""
    return [np.ascontiguousarray(a, dtype=dtype) for a in arrays]
