"""LoS-rate evaluation of level-k policies on single encounters (issue 3 closing figures).

:func:`evaluate_table` flies 2000 (default) random single encounters
(:func:`hasim.pilots.training.env.encounter_batch`, seed :data:`EVAL_SEED`, which no
training or validation run uses) for each pairing of DESIGN 9 study 1 and each
distance horizon: aircraft 0 is the first pilot, the intruder the second (for
"L1 vs L1" the same policy flies both). A world counts as a loss of separation when
the pair was ever closer than 5 nm horizontally and 1000 ft vertically at once
(:class:`hasim.sim.metrics.MetricsSummary`). Rates carry 95% Wilson intervals
(DESIGN 7). Reproduce with ``hasim train --evaluate``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from hasim.pilots.base import PilotPolicy
from hasim.pilots.dynamic import DynamicLevelK, LevelActor
from hasim.pilots.levelk import Level0Policy, obs_params_for
from hasim.pilots.training.env import Encounters, encounter_batch, run_pair
from hasim.stats import wilson_interval
from hasim.units import m_to_ft, m_to_nm

__all__ = [
    "EVAL_SEED",
    "PAIRINGS",
    "EvalRow",
    "evaluate_table",
    "los_rate",
]

EVAL_SEED: int = 2_000_003
"""Seed of the evaluation encounters (training uses ``--seed``, validation 1000003)."""
PAIRINGS: tuple[tuple[int, int, bool], ...] = (
    (0, 0, False),
    (1, 0, False),
    (2, 1, False),
    (1, 1, False),
    (2, 2, False),
    (1, 1, True),
)
"""(own level, intruder level, own pilot dynamic) of the closing figures; the last row is
a dynamic level-k pilot of base level 1 (belief variant) against a level-1 intruder."""
PolicyLoader = Callable[[int, float], PilotPolicy]
"""``loader(level, horizon_nm) -> policy`` (level 0 included)."""


def _interval(k: int, n: int) -> tuple[float, float]:
    """Wilson 95% interval of k / n (:func:`hasim.stats.wilson_interval`); (0, 1) when n = 0."""
    return wilson_interval(k, n) if n > 0 else (0.0, 1.0)


@dataclass(frozen=True)
class EvalRow:
    """One cell of the table: LoS count, encounters, Wilson interval, own mean horizontal
    deviation (nm), and the median of the own aircraft's final vertical offset from its
    planned line, |ft| (the "held pitch" limitation of docs/pilots.md)."""

    horizon_nm: float
    own_level: int
    other_level: int
    los: int
    n: int
    ci95: tuple[float, float]
    deviation_nm: float
    own_dynamic: bool = False
    alt_offset_ft: float = math.nan

    @property
    def pairing(self) -> str:
        """``"L1 vs L0"``; ``"D1 vs L1"`` for a dynamic pilot of base level 1."""
        return f"{'D' if self.own_dynamic else 'L'}{self.own_level} vs L{self.other_level}"

    @property
    def rate(self) -> float:
        """LoS rate in [0, 1]."""
        return self.los / self.n if self.n else math.nan

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "horizon_nm": self.horizon_nm,
            "pairing": self.pairing,
            "los": self.los,
            "n": self.n,
            "rate": self.rate,
            "ci95": list(self.ci95),
            "own_deviation_nm": self.deviation_nm,
            "own_final_alt_offset_ft_median": self.alt_offset_ft,
        }


def los_rate(
    own: PilotPolicy, other: PilotPolicy | None, enc: Encounters, seed: int = 0
) -> tuple[int, int, float, float]:
    """(LoS count, encounters, mean own deviation nm, median |final vertical offset| ft)
    of ``own`` against ``other``."""
    out = run_pair(own, other, enc, np.random.default_rng(seed))
    dz = float(m_to_ft(float(np.median(np.abs(out.alt_offset_m)))))
    return int(out.los.sum()), enc.n, float(m_to_nm(float(out.deviation_m.mean()))), dz


def _default_loader(level: int, horizon_nm: float) -> PilotPolicy:
    from hasim.pilots.policy_store import level_policy

    return level_policy(level, horizon_nm)


def evaluate_table(
    horizons_nm: Sequence[float] = (5.0, 7.5, 10.0),
    n: int = 2000,
    seed: int = EVAL_SEED,
    pairings: Sequence[tuple[int, int] | tuple[int, int, bool]] = PAIRINGS,
    loader: PolicyLoader | None = None,
    progress: Callable[[EvalRow], None] | None = None,
) -> list[EvalRow]:
    """LoS rates with 95% Wilson intervals for every pairing and horizon (module doc).

    Args:
        horizons_nm: distance horizons, nm.
        n: single encounters (the same set for every cell).
        seed: their seed.
        pairings: (own level, intruder level[, own pilot dynamic]) tuples; a dynamic
            own pilot is :class:`hasim.pilots.dynamic.DynamicLevelK` over the loader's
            level-0, 1 and 2 policies of the horizon (fresh for each row).
        loader: policies by (level, horizon); default the shipped ones (level 0 built in).
        progress: called with each finished row.
    """
    load = _default_loader if loader is None else loader
    enc = encounter_batch(n, np.random.default_rng(seed))
    rows: list[EvalRow] = []
    for h in horizons_nm:
        cache: dict[int, PilotPolicy] = {}

        def get(level: int, h: float = h, cache: dict[int, PilotPolicy] = cache) -> PilotPolicy:
            if level not in cache:
                cache[level] = Level0Policy(obs_params_for(h)) if level == 0 else load(level, h)
            return cache[level]

        for pairing in pairings:
            own_l, other_l = pairing[0], pairing[1]
            dyn = len(pairing) > 2 and bool(pairing[2])
            if dyn:
                levels = [cast(LevelActor, get(k)) for k in (0, 1, 2)]
                own: PilotPolicy = DynamicLevelK(own_l, levels)
                other: PilotPolicy | None = get(other_l)
            else:
                own = get(own_l)
                other = None if own_l == other_l else get(other_l)
            k, m, dev, dz = los_rate(own, other, enc)
            row = EvalRow(float(h), own_l, other_l, k, m, _interval(k, m), dev, dyn, dz)
            rows.append(row)
            if progress is not None:
                progress(row)
    return rows
