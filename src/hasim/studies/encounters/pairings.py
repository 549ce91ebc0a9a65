"""The pairings of the single-encounter study: who flies slot 0 and slot 1 (paper IV-A).

``"L1vL0"``: a level-1 ownship against a level-0 intruder; ``D`` a dynamic level-k
pilot of that base level. :data:`RESPONDERS` says who manoeuvres (the per-pairing
difficult label, docs/difficult.md). Re-exported by :mod:`hasim.studies.encounters.study`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hasim.pilots.registry import PilotSpec

__all__ = ["RESPONDERS", "Pairing", "parse_pairing", "responders_key"]

_PAIRING_RE = re.compile(r"^([LD])([0-2])v([LD])([0-2])$")


@dataclass(frozen=True)
class Pairing:
    """Two pilots: slot 0 (the ownship of the generator) and slot 1 (the intruder).

    Attributes:
        name: e.g. ``"L1vL0"`` (``L``: level-k, ``D``: dynamic level-k of that base level).
        own: pilot of slot 0 (horizon filled in by :meth:`specs`).
        intruder: pilot of slot 1.
    """

    name: str
    own: tuple[str, int]
    intruder: tuple[str, int]

    def specs(self, horizon_nm: float) -> tuple[PilotSpec, PilotSpec]:
        """The two pilot specs at distance horizon ``horizon_nm``."""
        return _spec(self.own, horizon_nm), _spec(self.intruder, horizon_nm)

    @property
    def responders(self) -> tuple[bool, bool]:
        """Which pilots manoeuvre at all: every one but a level-0 pilot."""
        return (
            self.own[1] > 0 or self.own[0] == "D",
            self.intruder[1] > 0 or self.intruder[0] == "D",
        )

    @property
    def responders_key(self) -> str:
        """``"both"``, ``"own"``, ``"intruder"`` or ``"none"`` (:data:`RESPONDERS`)."""
        return responders_key(self.responders)


RESPONDERS: dict[str, tuple[bool, bool]] = {
    "both": (True, True),
    "own": (True, False),
    "intruder": (False, True),
    "none": (False, False),
}
"""Who responds in a pairing -> (aircraft 0, aircraft 1): the per-pairing difficult label."""


def responders_key(responders: tuple[bool, bool]) -> str:
    """The :data:`RESPONDERS` key of ``responders``."""
    return next(k for k, v in RESPONDERS.items() if v == tuple(responders))


def _spec(side: tuple[str, int], horizon_nm: float) -> PilotSpec:
    kind, level = side
    if kind == "D":
        return PilotSpec("dynamic", float(horizon_nm), level, "belief")
    if level == 0:
        return PilotSpec("level0")
    return PilotSpec(f"level{level}", float(horizon_nm))


def parse_pairing(text: str) -> Pairing:
    """``"L1vL0"`` -> :class:`Pairing`; ``D`` takes base level 1 or 2 only.

    Raises:
        ValueError: not of the form ``[LD][0-2]v[LD][0-2]``, or a dynamic level 0.
    """
    m = _PAIRING_RE.match(text.strip())
    if m is None:
        raise ValueError(
            f"pairing {text!r}: expected e.g. L1vL0 (L = level-k, D = dynamic, levels 0-2)"
        )
    a, b = (m.group(1), int(m.group(2))), (m.group(3), int(m.group(4)))
    for kind, level in (a, b):
        if kind == "D" and level == 0:
            raise ValueError(f"pairing {text!r}: a dynamic pilot has base level 1 or 2")
    return Pairing(text.strip(), a, b)
