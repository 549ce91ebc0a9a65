"""Pilot policies by name (``pilot = "level1"`` in scenario files; DESIGN 6, 11).

Names: ``"level0"`` (flies straight, never reacts), ``"level1"`` and ``"level2"``
(the shipped trained level-k policies), ``"dynamic"`` (:class:`DynamicLevelK` over
the level-0/1/2 policies, with a base level 1 or 2 and a variant). Every trained
policy exists per distance horizon (5, 7.5 or 10 nm). The trained policies are
loaded once per process and shared (cached by (level, horizon)); a dynamic pilot is
a new object per call because it keeps per-run memory.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import cast

from hasim.io import UserError
from hasim.pilots.base import PilotPolicy
from hasim.pilots.dynamic import VARIANTS, DynamicLevelK, LevelActor, Variant
from hasim.pilots.level0 import Level0

__all__ = [
    "DEFAULT_HORIZON_NM",
    "KNOWN_HORIZONS_NM",
    "KNOWN_VARIANTS",
    "PilotSpec",
    "PilotUnavailableError",
    "get_pilot",
    "known_pilots",
    "level_policy_for",
    "pilot_level",
]

KNOWN_HORIZONS_NM: tuple[float, ...] = (5.0, 7.5, 10.0)
"""Distance horizons with trained policies, nm (paper IV-A)."""
DEFAULT_HORIZON_NM: float = 10.0
"""Default distance horizon, nm (paper's scripted encounters)."""
KNOWN_VARIANTS: tuple[str, ...] = VARIANTS
"""Dynamic level-k variants (:mod:`hasim.pilots.dynamic`)."""
_LEVELS: dict[str, int] = {"level0": 0, "level1": 1, "level2": 2}
_NAMES: tuple[str, ...] = ("level0", "level1", "level2", "dynamic")
_NOT_SHIPPED = "trained policies are not shipped yet"

_lock = threading.Lock()
_cache: dict[tuple[int, float], LevelActor] = {}


class PilotUnavailableError(UserError, RuntimeError):
    """A named pilot whose trained policy cannot be loaded (one-line message)."""


def known_pilots() -> tuple[str, ...]:
    """Names accepted by :func:`get_pilot`."""
    return _NAMES


def _check_horizon(horizon_nm: float) -> float:
    h = float(horizon_nm)
    if h not in KNOWN_HORIZONS_NM:
        known = ", ".join(f"{k:g}" for k in KNOWN_HORIZONS_NM)
        raise ValueError(f"pilot: unknown horizon {horizon_nm!r} nm; trained horizons: {known} nm")
    return h


_SHIPPING_MODULES = ("hasim.pilots.levelk", "hasim.pilots.policy_store")


def _load(level: int, horizon_nm: float) -> LevelActor:
    """:func:`hasim.pilots.policy_store.level_policy`, with a one-line error when it cannot load.

    A policy that is not among the shipped files
    (:func:`hasim.pilots.policy_store.available_policies`) is reported as "trained
    policies are not shipped yet"; a shipped file that fails its checks as "cannot
    load ...".
    """
    try:
        from hasim.pilots.policy_store import level_policy

        if level > 0:
            from hasim.pilots.policy_store import available_policies

            if (level, horizon_nm) not in available_policies():
                raise PilotUnavailableError(
                    f"{_NOT_SHIPPED} (no level-{level} policy for {horizon_nm:g} nm; "
                    "`hasim train` makes them)"
                )
        return cast(LevelActor, level_policy(level, horizon_nm))
    except ModuleNotFoundError as exc:
        if exc.name in _SHIPPING_MODULES:
            raise PilotUnavailableError(_NOT_SHIPPED) from None
        raise
    except (OSError, ValueError) as exc:
        raise PilotUnavailableError(
            f"cannot load the trained level-{level} policy for {horizon_nm:g} nm: {exc}"
        ) from None


def level_policy_for(level: int, horizon_nm: float = DEFAULT_HORIZON_NM) -> LevelActor:
    """The shared level-``level`` policy (0, 1, 2) for a distance horizon (nm).

    Loaded on first use by :func:`hasim.pilots.policy_store.level_policy` and cached for
    the process (weights are read once).

    Raises:
        PilotUnavailableError: the trained policies are not shipped, or a shipped
            file is missing or unreadable.
        ValueError: a level outside 0..2 or an unknown horizon.
    """
    if level not in (0, 1, 2):
        raise ValueError(f"pilot: level must be 0, 1 or 2, got {level!r}")
    key = (int(level), _check_horizon(horizon_nm))
    with _lock:
        if key not in _cache:
            _cache[key] = _load(*key)
        return _cache[key]


def get_pilot(
    name: str | PilotPolicy,
    horizon_nm: float = DEFAULT_HORIZON_NM,
    base_level: int = 1,
    variant: str = "belief",
) -> PilotPolicy:
    """The policy called ``name`` (or the object itself when it is a policy).

    Args:
        name: ``"level0"``, ``"level1"``, ``"level2"`` or ``"dynamic"``.
        horizon_nm: distance horizon of the trained policies, nm (5, 7.5, 10).
        base_level: base level of a dynamic pilot (1 or 2; ignored otherwise).
        variant: dynamic variant, ``"belief"``, ``"capped"`` or ``"literal"`` (ignored
            otherwise).

    Raises:
        ValueError: an unknown name, horizon, base level or variant.
        PilotUnavailableError: the trained policies cannot be loaded.
    """
    if not isinstance(name, str):
        if isinstance(name, PilotPolicy):
            return name
        raise TypeError(f"pilot: expected a name or a PilotPolicy, got {type(name).__name__}")
    if name not in _NAMES:
        raise ValueError(f"pilot: unknown pilot {name!r}; known: {', '.join(known_pilots())}")
    h = _check_horizon(horizon_nm)
    if name == "level0":
        return Level0()
    if name in _LEVELS:
        return cast(PilotPolicy, level_policy_for(_LEVELS[name], h))
    if base_level not in (1, 2):
        raise ValueError(f"pilot: a dynamic pilot's base level must be 1 or 2, got {base_level!r}")
    if variant not in KNOWN_VARIANTS:
        raise ValueError(
            f"pilot: unknown dynamic variant {variant!r}; known: {', '.join(KNOWN_VARIANTS)}"
        )
    levels = [level_policy_for(k, h) for k in (0, 1, 2)]
    return DynamicLevelK(base_level, levels, variant=cast(Variant, variant))


def pilot_level(name: str, base_level: int = 1) -> int:
    """The (base) level-k level of a named pilot (``base_level`` for ``"dynamic"``)."""
    if name == "dynamic":
        return int(base_level)
    return _LEVELS[name]


@dataclass(frozen=True)
class PilotSpec:
    """A fully specified pilot (what one ``[[aircraft]]`` entry asks for).

    Equal specs share one policy object in a :class:`~hasim.pilots.base.PilotSet`.
    The horizon of a level-0 pilot is irrelevant (it never observes) and is
    normalised away, as are the base level and variant of a non-dynamic pilot.

    Attributes:
        name: a name of :func:`known_pilots`.
        horizon_nm: distance horizon, nm (None for level0).
        base_level: base level of a dynamic pilot (None otherwise).
        variant: variant of a dynamic pilot (None otherwise).
    """

    name: str
    horizon_nm: float | None = None
    base_level: int | None = None
    variant: str | None = None

    @classmethod
    def of(
        cls,
        name: str,
        horizon_nm: float | None = None,
        base_level: int | None = None,
        variant: str | None = None,
    ) -> PilotSpec:
        """The normalised spec (defaults: 10 nm, base level 1, ``"belief"``)."""
        if name not in _NAMES:
            raise ValueError(f"pilot: unknown pilot {name!r}; known: {', '.join(known_pilots())}")
        if name == "level0":
            return cls(name)
        h = _check_horizon(DEFAULT_HORIZON_NM if horizon_nm is None else horizon_nm)
        if name != "dynamic":
            return cls(name, h)
        return cls(name, h, 1 if base_level is None else base_level, variant or "belief")

    @property
    def level(self) -> int:
        """The (base) level of the pilot."""
        return pilot_level(self.name, self.base_level or 1)

    def build(self) -> PilotPolicy:
        """The policy (:func:`get_pilot`)."""
        return get_pilot(
            self.name,
            DEFAULT_HORIZON_NM if self.horizon_nm is None else self.horizon_nm,
            self.base_level or 1,
            self.variant or "belief",
        )
