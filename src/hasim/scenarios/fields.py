"""What a config field may name, and the error that names a field (DESIGN 8, 11).

The resolver names, pilot names and trained distance horizons a scenario or study
config accepts, as pydantic field types (:data:`ResolverName`, :data:`PilotHorizonNm`)
that every config model shares, and :class:`FieldError` for cross-field checks. The
registries are imported lazily, so the config models stay free of the engine.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator

__all__ = [
    "FieldError",
    "PilotHorizonNm",
    "ResolverName",
    "check_pilot_horizon_nm",
    "check_resolver_name",
    "known_pilot_horizons_nm",
    "known_pilot_names",
    "known_resolver_names",
]


class FieldError(ValueError):
    """A validation error that knows which field it is about.

    Args:
        field: dotted path relative to the model that raises it, e.g. ``aircraft[1].alt_ft``.
        message: the problem, in physical terms.
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def known_resolver_names() -> tuple[str, ...]:
    """Resolver names accepted by ``[saa] resolver`` (:data:`hasim.saa.registry.KNOWN_RESOLVERS`).

    Imported lazily: the config models stay free of the engine.
    """
    from hasim.saa.registry import KNOWN_RESOLVERS

    return tuple(KNOWN_RESOLVERS)


def known_pilot_names() -> tuple[str, ...]:
    """Pilot names accepted by ``pilot`` (:func:`hasim.pilots.registry.known_pilots`)."""
    from hasim.pilots.registry import known_pilots

    return tuple(known_pilots())


def known_pilot_horizons_nm() -> tuple[float, ...]:
    """Distance horizons with trained policies, nm (``hasim.pilots.registry.KNOWN_HORIZONS_NM``)."""
    from hasim.pilots.registry import KNOWN_HORIZONS_NM

    return tuple(KNOWN_HORIZONS_NM)


def check_resolver_name(value: str) -> str:
    """``value`` if it names a resolver (:func:`known_resolver_names`), else ValueError."""
    known = known_resolver_names()
    if value not in known:
        raise ValueError(f"unknown resolver {value!r}; known: {', '.join(known)}")
    return value


def check_pilot_horizon_nm(value: float) -> float:
    """``value`` (nm) if trained policies exist for that horizon, else ValueError."""
    known = known_pilot_horizons_nm()
    if value not in known:
        raise ValueError(
            f"unknown horizon {value} nm; trained horizons: {', '.join(f'{h:g}' for h in known)} nm"
        )
    return value


ResolverName = Annotated[str, AfterValidator(check_resolver_name)]
"""A config field naming a UAS resolver."""
PilotHorizonNm = Annotated[float, AfterValidator(check_pilot_horizon_nm)]
"""A config field naming a distance horizon with trained policies, nm."""
