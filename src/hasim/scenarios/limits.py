"""The physically meaningful range of every numeric input, and the id grammar (issue 15).

One home for the bounds that the scenario schema (:mod:`hasim.scenarios.schema`), the
airspace and study configs and the CLI flags check before anything runs; the table
of docs/scenarios.md ("Limits") lists them. A value outside its range is refused
with the field and the range in a one-line message, so that nothing meaningless
(a 1e308 nm protected zone that turns sense and avoid off, a 5e-324 s step that
never ends) is ever simulated, and every output stays finite.

The bounds are generous on purpose: they exclude what no aircraft, sensor or study
can be, not what is unusual.
"""

from __future__ import annotations

import re

__all__ = [
    "ID_PATTERN",
    "ID_RULE",
    "MAX_AIRCRAFT",
    "MAX_ALT_FT",
    "MAX_BOX_KM",
    "MAX_CLIMB_FPM",
    "MAX_DECISION_PERIOD_S",
    "MAX_DT_S",
    "MAX_DURATION_S",
    "MAX_LOOKAHEAD_S",
    "MAX_POSITION_NM",
    "MAX_SEED",
    "MAX_SEPARATION_FT",
    "MAX_SEPARATION_NM",
    "MAX_SPEED_KT",
    "MAX_STEPS",
    "MAX_TAU_S",
    "MAX_ZONE_FT",
    "MAX_ZONE_NM",
    "MIN_CLIMB_FPM",
    "MIN_DT_S",
    "MIN_LOOKAHEAD_S",
    "MIN_SEPARATION_FT",
    "MIN_SEPARATION_NM",
    "MIN_SPEED_KT",
    "MIN_TAU_S",
    "MIN_ZONE_FT",
    "MIN_ZONE_NM",
    "ascii_float",
    "check_id",
]

MAX_DURATION_S: float = 30 * 86400.0
"""Longest simulated time of a run, s (30 days)."""
MIN_DT_S: float = 0.01
"""Shortest integration step, s."""
MAX_DT_S: float = 60.0
"""Longest integration step, s."""
MAX_STEPS: int = 10_000_000
"""Most steps of a run (``duration_s / dt_s``): 10 million (116 days at 1 s)."""
MAX_DECISION_PERIOD_S: float = 600.0
"""Longest pilot decision period, s."""
MAX_SEED: int = 2**64 - 1
"""Seeds are unsigned 64-bit integers (numpy's SeedSequence entropy)."""
MAX_AIRCRAFT: int = 100_000
"""Most aircraft of one scenario (the engine's memory is ~100 kB per aircraft)."""

MIN_SEPARATION_NM, MAX_SEPARATION_NM = 0.01, 50.0
"""Horizontal separation minimum (LoS), nm."""
MIN_SEPARATION_FT, MAX_SEPARATION_FT = 1.0, 10000.0
"""Vertical separation minimum and the NMAC sizes, ft."""
MIN_LOOKAHEAD_S, MAX_LOOKAHEAD_S = 1.0, 3600.0
"""Conflict-detection look-ahead, s."""
MIN_ZONE_NM, MAX_ZONE_NM = 0.1, 50.0
"""Protected-zone horizontal semi-axis, nm."""
MIN_ZONE_FT, MAX_ZONE_FT = 50.0, 20000.0
"""Protected-zone vertical semi-axis, ft."""
MIN_TAU_S, MAX_TAU_S = 0.1, 600.0
"""Dynamics time constants, s."""
MIN_SPEED_KT, MAX_SPEED_KT = 10.0, 2000.0
"""Airspeeds and speed envelopes, kt."""
MIN_CLIMB_FPM, MAX_CLIMB_FPM = 100.0, 50000.0
"""Climb and descent rate limits, ft/min."""
MAX_ALT_FT: float = 65000.0
"""Highest ceiling (and altitude), ft (FL650): below the 20 km top of the ISA model that
converts speeds (``hasim.scenarios.traffic.isa``) and BlueSky's .scn range."""
MAX_BOX_KM: float = 20000.0
"""Largest box side, km (half the Earth's circumference)."""
MAX_POSITION_NM: float = 10800.0
"""Largest |x| or |y| of a position in the local frame, nm (half the circumference)."""

ID_RULE = "1-32 characters of A-Z, a-z, 0-9, '_' and '-'"
"""The id grammar in words (for messages and docs)."""
ID_PATTERN = re.compile(r"[A-Za-z0-9_-]{1,32}")
"""Aircraft ids are data, never syntax: they appear verbatim in .scn, TOML, CSV and
HTML, so they may hold nothing any of those formats gives a meaning to."""


_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")


def ascii_float(text: str) -> float:
    """A decimal number written with ASCII digits (``-12.5``, ``3e4``, ``.5``).

    Python's ``float`` also reads ``1_000``, ``nan``, ``infinity`` and digits of any
    script (``"١٢"``); text files a user hands us (CSV, .scn) may hold only this form.

    Raises:
        ValueError: anything else.
    """
    t = text.strip()
    if len(t) > 64 or not _NUMBER.fullmatch(t):
        raise ValueError(f"{t[:40]!r} is not a number")
    return float(t)


def check_id(value: str) -> str:
    """``value`` if it is a valid aircraft id (:data:`ID_RULE`).

    Raises:
        ValueError: with the rule and the offending value (``repr``, so that a newline
            or a control character is visible and cannot break the one-line message).
    """
    if not ID_PATTERN.fullmatch(value):
        shown = repr(value if len(value) <= 40 else value[:40] + "...")
        raise ValueError(f"id {shown} is not {ID_RULE}")
    return value
