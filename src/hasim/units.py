"""Unit conversions: the only home of aviation conversion factors.

Everything inside hasim is SI (metres, seconds, radians, metres per second).
Aviation units (knots, feet, feet per minute, nautical miles, flight levels)
exist only here and at the edges (config fields and file columns whose names
carry the unit, e.g. ``alt_ft``, ``speed_kt``).

Factors are exact by definition (international nautical mile, international
foot); ``KT`` is 1852/3600 m/s, printed elsewhere as 0.514444.

>>> round(nm_to_m(5.0), 1)
9260.0
>>> round(kt_to_mps(340.0), 3)
174.911
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FPM",
    "FT",
    "G0",
    "KM",
    "KT",
    "NM",
    "deg_to_rad",
    "fpm_to_mps",
    "ft_to_m",
    "kt_to_mps",
    "m_to_ft",
    "m_to_nm",
    "mps_to_fpm",
    "mps_to_kt",
    "nm_to_m",
    "rad_to_deg",
]

NM: float = 1852.0
"""One international nautical mile in metres."""
FT: float = 0.3048
"""One international foot in metres."""
KT: float = 1852.0 / 3600.0
"""One knot in metres per second (0.514444...)."""
FPM: float = 0.3048 / 60.0
"""One foot per minute in metres per second."""
KM: float = 1000.0
"""One kilometre in metres."""
G0: float = 9.80665
"""Standard gravity, m/s^2 (load factors given in g: DAIDALUS's ``0.25 [G]``)."""

T = TypeVar("T", float, NDArray[np.float64])


def nm_to_m(x: T) -> T:
    """Nautical miles to metres."""
    return x * NM


def m_to_nm(x: T) -> T:
    """Metres to nautical miles."""
    return x / NM


def ft_to_m(x: T) -> T:
    """Feet to metres."""
    return x * FT


def m_to_ft(x: T) -> T:
    """Metres to feet."""
    return x / FT


def kt_to_mps(x: T) -> T:
    """Knots to metres per second."""
    return x * KT


def mps_to_kt(x: T) -> T:
    """Metres per second to knots."""
    return x / KT


def fpm_to_mps(x: T) -> T:
    """Feet per minute to metres per second."""
    return x * FPM


def mps_to_fpm(x: T) -> T:
    """Metres per second to feet per minute."""
    return x / FPM


def deg_to_rad(x: T) -> T:
    """Degrees to radians."""
    return x * (math.pi / 180.0)


def rad_to_deg(x: T) -> T:
    """Radians to degrees."""
    return x * (180.0 / math.pi)
