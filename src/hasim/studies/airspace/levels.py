"""Who resolves, and which pilot flies each manned aircraft (DESIGN 8.3; paper IV-B).

Paper IV-B compares who resolves conflicts among 188 manned aircraft and 3 UAS:

============  ==================================  =========================================
mode          UAS                                 manned aircraft
============  ==================================  =========================================
``manned``    fly their plan, SAA off             the level mix (levels 1 and 2 dynamic)
              (``saa.equipped = "none"``)
``shared``    waypoint guidance + SAA             the level mix
              (``saa.equipped = "uas"``)
``uas``       waypoint guidance + SAA             level-0: keep their path, never turn
============  ==================================  =========================================

The level mix (paper IV-B, from Costa-Gomes et al.) is 10/60/30 % of levels 0/1/2;
the counts are exact (largest remainder) and the aircraft that get each level are a
seeded random permutation (:func:`assign_levels`). Levels 1 and 2 are dynamic level-k
pilots with that base level (:mod:`hasim.pilots.dynamic`), distance horizon 10 nm;
both are configurable (:class:`LevelMix`). :func:`apply_mode` turns a scenario into
the scenario of one mode; one crowded-airspace run (traffic drawn from the seed) is
:mod:`hasim.studies.airspace.run`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from hasim.pilots.dynamic import Variant
from hasim.scenarios.fields import PilotHorizonNm
from hasim.scenarios.loader import parse_scenario
from hasim.scenarios.schema import ScenarioConfig
from hasim.types import Int8Array

__all__ = [
    "MODES",
    "PAPER_LEVEL_MIX",
    "LevelMix",
    "Mode",
    "apply_mode",
    "assign_levels",
    "level_counts",
]

Mode = Literal["manned", "shared", "uas"]
MODES: tuple[Mode, ...] = ("manned", "shared", "uas")
"""Responsibility modes, in the paper's bar order (dark blue, blue, cyan)."""
PAPER_LEVEL_MIX: tuple[float, float, float] = (0.1, 0.6, 0.3)
"""Shares of levels 0, 1, 2 among manned pilots (paper IV-B)."""


class LevelMix(BaseModel):
    """Pilot levels of the manned aircraft (paper IV-B).

    Attributes:
        shares: shares of levels 0, 1 and 2 (sum 1).
        dynamic: levels 1 and 2 are dynamic level-k pilots (paper), else static.
        variant: dynamic variant, ``"belief"``, ``"capped"`` or ``"literal"`` (DESIGN 6).
        horizon_nm: distance horizon of levels 1 and 2, nm (5, 7.5 or 10).
    """

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    shares: list[float] = Field(
        default_factory=lambda: list(PAPER_LEVEL_MIX),
        description="Shares of levels 0, 1, 2 (paper IV-B: 0.1, 0.6, 0.3).",
    )
    dynamic: bool = Field(True, description="Levels 1 and 2 are dynamic level-k (paper).")
    variant: Variant = Field("belief", description="Dynamic variant.")
    horizon_nm: PilotHorizonNm = Field(10.0, description="Distance horizon of levels 1, 2, nm.")

    @field_validator("shares")
    @classmethod
    def _shares(cls, value: list[float]) -> list[float]:
        if len(value) != 3 or any(s < 0 for s in value) or abs(sum(value) - 1.0) > 1e-9:
            raise ValueError(f"need 3 shares >= 0 of levels 0, 1, 2 summing to 1, got {value}")
        return [float(s) for s in value]


def level_counts(n: int, shares: Sequence[float]) -> tuple[int, ...]:
    """Exact numbers of pilots per level: largest-remainder rounding of ``n * shares``.

    188 aircraft at 10/60/30 % give (19, 113, 56). Ties in the remainders go to the
    lower level.
    """
    raw = np.asarray(shares, dtype=np.float64) * n
    counts = np.floor(raw).astype(np.int64)
    order = np.argsort(-(raw - counts), kind="stable")
    counts[order[: n - int(counts.sum())]] += 1
    return tuple(int(c) for c in counts)


def assign_levels(n: int, shares: Sequence[float], rng: np.random.Generator) -> Int8Array:
    """(n,) level of each manned aircraft: :func:`level_counts`, randomly permuted by ``rng``."""
    counts = level_counts(n, shares)
    levels = np.repeat(np.arange(len(counts), dtype=np.int8), counts)
    out: Int8Array = rng.permutation(levels).astype(np.int8)
    return out


def _pilot_fields(level: int, mode: Mode, mix: LevelMix, stand_in: bool) -> dict[str, Any]:
    if mode == "uas" or stand_in or level == 0:
        return {"pilot": "level0"}
    if mix.dynamic:
        return {
            "pilot": "dynamic",
            "pilot_base_level": int(level),
            "pilot_horizon_nm": mix.horizon_nm,
            "pilot_dynamic_variant": mix.variant,
        }
    return {"pilot": f"level{level}", "pilot_horizon_nm": mix.horizon_nm}


def apply_mode(
    scenario: ScenarioConfig,
    mode: Mode,
    resolver: str,
    levels: Sequence[int] | Int8Array,
    mix: LevelMix | None = None,
    *,
    level0_stand_in: bool = False,
) -> ScenarioConfig:
    """The scenario of one responsibility mode (see the module docstring).

    Args:
        scenario: any scenario (pilots and ``[saa]`` are replaced, the rest kept).
        mode: ``"manned"``, ``"shared"`` or ``"uas"``.
        resolver: the UAS resolver (``[saa] resolver``; irrelevant in ``manned`` mode).
        levels: the assigned level (0, 1, 2) of every manned aircraft, in file order.
        mix: dynamic or static levels 1/2, variant and horizon (default :class:`LevelMix`).
        level0_stand_in: fly level-0 in place of levels 1 and 2 (when the trained
            policies are not available); the assignment is kept for the record.

    Raises:
        ValueError: an unknown mode or a wrong number of levels.
        hasim.scenarios.loader.ScenarioError: the result does not validate (a bad resolver).
    """
    if mode not in MODES:
        raise ValueError(f"unknown responsibility mode {mode!r}; known: {', '.join(MODES)}")
    mix = mix or LevelMix()
    data = scenario.model_dump(mode="json", exclude_none=True)  # a new tree: ours to edit
    manned = [a for a in data["aircraft"] if a["kind"] == "manned"]
    if len(levels) != len(manned):
        raise ValueError(f"{len(levels)} levels for {len(manned)} manned aircraft")
    for ac, level in zip(manned, levels, strict=True):
        for key in ("pilot", "pilot_base_level", "pilot_horizon_nm", "pilot_dynamic_variant"):
            ac.pop(key, None)
        ac.update(_pilot_fields(int(level), mode, mix, level0_stand_in))
    saa = data.setdefault("saa", {})
    saa["resolver"] = resolver
    saa["equipped"] = "none" if mode == "manned" else "uas"
    return parse_scenario(data, scenario.name or "<scenario>")
