"""numba scalar versions of numpy's ``maximum``, ``minimum`` and ``clip`` for the kernels.

numpy's float maximum and minimum return their *second* argument when the two compare
equal (the x86 MAXPD/MINPD rule; ``np.maximum(-0.0, 0.0)`` is ``0.0``) and propagate a
NaN in either, and its clip keeps ``x`` unless it compares outside the bounds; Python's
and numba's ``max``/``min`` return the first argument (``max(-0.0, 0.0)`` is
``-0.0``). The kernels that repeat a numpy reference use these so that even the
sign of a zero agrees (``tests/test_saa_compiled.py`` checks them against numpy).
Imported only by kernel modules (it imports numba).
"""

from __future__ import annotations

import numba

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)

__all__ = ["fclip", "fmax", "fmin"]


@numba.njit(cache=True, nogil=True)
def fmax(a: float, b: float) -> float:
    """``np.maximum(a, b)`` of two floats."""
    out: float = a if (a > b or a != a) else b
    return out


@numba.njit(cache=True, nogil=True)
def fmin(a: float, b: float) -> float:
    """``np.minimum(a, b)`` of two floats."""
    out: float = a if (a < b or a != a) else b
    return out


@numba.njit(cache=True, nogil=True)
def fclip(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` of floats (``lo <= hi``): ``x`` unless it compares below
    ``lo`` or above ``hi`` (so an equal zero keeps its own sign, as numpy's does)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x
