"""Resolver registry: ``saa = "fasano" | "mujumdar" | "mvp" | "daa_bands" | object`` (DESIGN 5)."""

from __future__ import annotations

import inspect
from typing import Any

from hasim.saa.base import Resolver, SaaParams
from hasim.saa.daa_resolver import DaaBands
from hasim.saa.fasano import Fasano
from hasim.saa.mujumdar import Mujumdar
from hasim.saa.mvp import MVP

__all__ = [
    "KNOWN_RESOLVERS",
    "SHARED_KEYS",
    "get_resolver",
    "known_resolvers",
    "resolver_from_params",
]

_FACTORIES: dict[str, type[Fasano] | type[Mujumdar] | type[MVP] | type[DaaBands]] = {
    "fasano": Fasano,
    "saa1": Fasano,
    "mujumdar": Mujumdar,
    "saa2": Mujumdar,
    "mvp": MVP,
    "daa_bands": DaaBands,
}

KNOWN_RESOLVERS: tuple[str, ...] = tuple(_FACTORIES)
"""Accepted names (aliases included)."""

SHARED_KEYS: frozenset[str] = frozenset({"mode", "z_scale", "lookahead_s"})
"""Configuration-wide keywords that :func:`get_resolver` passes only to the resolvers
whose constructor takes them (``mode``/``z_scale``: Mujumdar, ``lookahead_s``: MVP), so a
caller may pass e.g. ``mode=params.mujumdar_mode`` whatever the resolver (``z_scale``
also reaches DaaBands)."""


def known_resolvers() -> tuple[str, ...]:
    """Names accepted by :func:`get_resolver` (aliases included)."""
    return KNOWN_RESOLVERS


def get_resolver(name_or_obj: str | Resolver, **kw: Any) -> Resolver:
    """A resolver from its name (case-insensitive) or a resolver object itself.

    Args:
        name_or_obj: ``"fasano"`` (alias ``"saa1"``), ``"mujumdar"`` (``"saa2"``),
            ``"mvp"``, ``"daa_bands"`` (:mod:`hasim.saa.daa_resolver`), or any object
            implementing :class:`Resolver` (returned as is).
        **kw: constructor arguments (e.g. ``mode="absolute"`` for Mujumdar). Keys in
            :data:`SHARED_KEYS` are dropped for resolvers that do not take them; any
            other keyword a constructor does not take raises ``TypeError``.

    Raises:
        ValueError: unknown name (the message lists the known ones).
        TypeError: neither a name nor a Resolver, or a bad keyword.
    """
    if isinstance(name_or_obj, str):
        key = name_or_obj.strip().lower()
        if key not in _FACTORIES:
            raise ValueError(
                f"unknown SAA resolver {name_or_obj!r}; "
                "known: fasano (saa1), mujumdar (saa2), mvp, daa_bands"
            )
        cls = _FACTORIES[key]
        accepted = set(inspect.signature(cls).parameters)
        args = {k: v for k, v in kw.items() if k in accepted or k not in SHARED_KEYS}
        resolver: Resolver = cls(**args)
        return resolver
    if isinstance(name_or_obj, Resolver):
        if kw:
            raise TypeError("keyword arguments apply to resolver names only, not objects")
        return name_or_obj
    raise TypeError(
        f"resolver must be a name or implement hasim.saa.Resolver, got {type(name_or_obj)!r}"
    )


def resolver_from_params(params: SaaParams) -> Resolver:
    """The resolver named in ``params``, configured consistently with it.

    Mujumdar gets ``mode=params.mujumdar_mode`` and ``z_scale=R_h/R_v`` (speeds in
    real space); MVP gets ``lookahead_s=params.lookahead_s``.
    """
    return get_resolver(
        params.resolver,
        mode=params.mujumdar_mode,
        z_scale=params.z_scale,
        lookahead_s=params.lookahead_s,
    )
