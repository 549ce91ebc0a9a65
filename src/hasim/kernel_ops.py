"""numba scalar versions of numpy's ``maximum``, ``minimum`` and ``clip``, and of
:func:`hasim.geometry.angles.wrap_pi`, for the kernels.

numpy's float maximum and minimum return their *second* argument when the two compare
equal (the x86 MAXPD/MINPD rule; ``np.maximum(-0.0, 0.0)`` is ``0.0``) and propagate a
NaN in either, and its clip keeps ``x`` unless it compares outside the bounds; Python's
and numba's ``max``/``min`` return the first argument (``max(-0.0, 0.0)`` is
``-0.0``). The kernels that repeat a numpy reference use these so that even the
sign of a zero agrees (``tests/test_saa_compiled.py`` checks them against numpy).
Imported only by kernel modules (it imports numba).
"""

from __future__ import annotations

import math

import numba
import numpy as np

import hasim.kernel_cache  # noqa: F401  (stamps the cache with the dependencies)

__all__ = ["fclip", "fmax", "fmin", "wrap_pi"]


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


_TWO_PI: float = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def wrap_pi(x: float) -> float:
    """:func:`hasim.geometry.angles.wrap_pi` of one angle (rad), with its arithmetic
    (``np.mod`` gives numpy's bits in numba)."""
    w: float = math.pi - np.mod(math.pi - x, _TWO_PI)
    if w <= -math.pi:
        w = w + _TWO_PI
    if x > -math.pi and x <= math.pi:
        w = x
    return w
