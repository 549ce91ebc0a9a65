"""Intervals for the study figures: Student-t and bootstrap for means, Wilson for rates (DESIGN 7).

Every figure a study reports gets a 95% interval (DESIGN 7). The three estimators:

* :func:`mean_interval`: the Student-t interval of a mean over independent runs
  (one seed each), ``mean +- t(0.975, n-1) s / sqrt(n)``, used by sweeps
  (:mod:`hasim.runner.results`); exact for normal figures, asymptotically right for
  any figure of finite variance, closed form and deterministic. For rare binary
  events (a few LoS in many runs) it can reach below 0; it needs n >= 2.
* :func:`wilson_interval`: the Wilson score interval of a binomial proportion k/n.
  Unlike the Wald interval ``p +- z sqrt(p (1 - p) / n)`` it stays inside [0, 1] and
  keeps close to its nominal coverage at p near 0 or 1 (L0 vs L0 LoS rates of 100%,
  difficult shares of 0% are exactly the cases a single-encounter study has):
  ``(p + z^2 / 2n +- z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)``
  (Wilson 1927; Brown, Cai & DasGupta 2001).
* :func:`bootstrap_mean_interval`: the percentile bootstrap interval of a mean from a
  seeded generator (deterministic for a given seed), for figures that are not
  proportions and whose distribution is far from normal (minimum separations).
* :func:`paired_difference`: two binary outcomes on the same units (a static and a
  dynamic pilot on the same encounters): who was saved, who was lost, the exact
  conditional interval of the rate difference and McNemar's exact test.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.types import FloatArray

__all__ = [
    "CONFIDENCE",
    "FigureStats",
    "PairedDifference",
    "bootstrap_mean_interval",
    "mean_interval",
    "paired_difference",
    "paired_sd",
    "seeds_for_difference",
    "wilson_interval",
    "z_value",
]

CONFIDENCE: float = 0.95
"""Level of the reported intervals."""
_CHUNK_ELEMENTS: int = 1 << 20
"""Resampled values drawn per block by the bootstrap (8 MB of indices)."""


@dataclass(frozen=True)
class FigureStats:
    """One figure over the runs of a combination (nulls left out).

    Attributes:
        n: runs with a value.
        mean: their mean (``None`` when n = 0).
        ci_low, ci_high: 95% Student-t interval of the mean (``None`` when n < 2).
    """

    n: int
    mean: float | None
    ci_low: float | None
    ci_high: float | None

    def as_doc(self) -> dict[str, Any]:
        """JSON-ready: ``{"n", "mean", "ci95_low", "ci95_high"}`` (what result files hold)."""
        return {"n": self.n, "mean": self.mean, "ci95_low": self.ci_low, "ci95_high": self.ci_high}

    @classmethod
    def from_doc(cls, doc: Mapping[str, Any]) -> FigureStats:
        """The statistics back from :meth:`as_doc`."""
        return cls(doc["n"], doc["mean"], doc["ci95_low"], doc["ci95_high"])


def mean_interval(values: Sequence[float] | np.ndarray) -> FigureStats:
    """Mean and 95% Student-t interval of finite values (NaN and None left out)."""
    x = np.asarray([np.nan if v is None else v for v in values], dtype=np.float64)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return FigureStats(0, None, None, None)
    mean = float(x.mean())
    if n == 1:
        return FigureStats(1, mean, None, None)
    from scipy.special import stdtrit  # Student-t quantile (lighter than scipy.stats)

    t_q = float(stdtrit(n - 1, 0.5 + CONFIDENCE / 2))
    half = t_q * float(x.std(ddof=1)) / math.sqrt(n)
    return FigureStats(n, mean, mean - half, mean + half)


def paired_sd(diff: FigureStats) -> float | None:
    """The standard deviation of the paired differences behind a :func:`mean_interval`
    (recovered from its half-width: ``half sqrt(n) / t(0.975, n - 1)``)."""
    if diff.n < 2 or diff.mean is None or diff.ci_high is None:
        return None
    from scipy.special import stdtrit

    t_q = float(stdtrit(diff.n - 1, 0.5 + CONFIDENCE / 2))
    return (diff.ci_high - diff.mean) * math.sqrt(diff.n) / t_q


def seeds_for_difference(
    sd: float, delta: float, power: float = 0.8, confidence: float = CONFIDENCE, n_max: int = 100000
) -> int | None:
    """Seeds a paired comparison needs to resolve a mean difference ``delta``.

    The smallest n with ``t(1 - a/2, n - 1) + t(power, n - 1) <= |delta| sqrt(n) / sd``:
    the paired t-test at level ``1 - confidence`` then rejects "no difference" with
    probability ``power`` when the true difference is ``delta`` (two-sided; the
    noncentral t approximated by a shifted central t, the usual sample-size formula).
    None when ``delta`` is 0 or more than ``n_max`` seeds would be needed.

    Worked case (tested): sd 1, delta 0.5, 80% power at 95%: 34 seeds (the normal
    approximation ``((1.96 + 0.84) sd / delta)^2`` gives 31.4).
    """
    if not (sd >= 0 and math.isfinite(sd) and math.isfinite(delta)):
        raise ValueError(f"stats: need a finite sd >= 0 and delta (got {sd}, {delta})")
    if delta == 0:
        return None
    if sd == 0:
        return 2
    from scipy.special import stdtrit

    def enough(n: int) -> bool:
        t_a = float(stdtrit(n - 1, 0.5 + confidence / 2))
        t_b = float(stdtrit(n - 1, power))
        return t_a + t_b <= abs(delta) * math.sqrt(n) / sd

    if not enough(n_max):
        return None
    lo, hi = 2, n_max  # enough(hi) holds; find the smallest
    while lo < hi:
        mid = (lo + hi) // 2
        if enough(mid):
            hi = mid
        else:
            lo = mid + 1
    return lo


def z_value(confidence: float = CONFIDENCE) -> float:
    """The two-sided standard normal quantile ``Phi^-1((1 + confidence) / 2)`` (1.95996...)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"stats: confidence must be in (0, 1), got {confidence}")
    from scipy.special import ndtri  # lighter than scipy.stats

    return float(ndtri(0.5 + confidence / 2.0))


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of the proportion ``k / n``.

    Args:
        k: successes (0 <= k <= n).
        n: trials (n >= 1).
        confidence: two-sided level (default 0.95).

    Returns:
        ``(low, high)``, both in [0, 1]; ``low = 0`` when k = 0 and ``high = 1`` when k = n.

    Raises:
        ValueError: n < 1 or k outside [0, n].
    """
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"stats: need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    z = z_value(confidence)
    p = k / n
    z2n = z * z / n
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z * math.sqrt(p * (1.0 - p) / n + z2n / (4.0 * n)) / (1.0 + z2n)
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def bootstrap_mean_interval(
    values: Sequence[float] | FloatArray,
    seed: int | Sequence[int] = 0,
    n_boot: int = 2000,
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float] | None:
    """Mean and percentile-bootstrap interval of the finite values (NaN left out).

    Resamples with replacement ``n_boot`` times from ``numpy.random.default_rng(seed)``
    (vectorised in blocks of resamples), so the interval is a pure function of the
    values and the seed.

    Args:
        values: the sample.
        seed: seed of the resampling generator (an int or a sequence of ints).
        n_boot: bootstrap resamples.
        confidence: two-sided level.

    Returns:
        ``(mean, low, high)``, or ``None`` when no value is finite; a single value gives
        a zero-width interval.
    """
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    mean = float(x.mean())
    if x.size == 1:
        return mean, mean, mean
    rng = np.random.default_rng(seed)
    rows = max(1, _CHUNK_ELEMENTS // x.size)  # resamples per block, bounded memory
    means = np.concatenate(
        [
            x[rng.integers(0, x.size, size=(min(rows, n_boot - start), x.size))].mean(axis=1)
            for start in range(0, n_boot, rows)
        ]
    )
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return mean, float(low), float(high)


@dataclass(frozen=True)
class PairedDifference:
    """Paired binary outcomes of two treatments on the same units (McNemar's design).

    Attributes:
        n: units (encounters) compared.
        a_only: units with the event under treatment A only (e.g. static LoS, dynamic not:
            "saved" by B).
        b_only: units with the event under B only ("lost" by B).
        both: units with the event under both.
        difference: rate under B minus rate under A, ``(b_only - a_only) / n``.
        ci_low, ci_high: exact conditional interval of the difference: the
            Clopper-Pearson interval of ``b_only / (a_only + b_only)`` given the
            discordant count, mapped to the difference.
        p_value: exact two-sided McNemar p-value (binomial, p = 1/2 over the
            discordant units); 1 when there are none.
    """

    n: int
    a_only: int
    b_only: int
    both: int
    difference: float
    ci_low: float
    ci_high: float
    p_value: float


def paired_difference(
    a: Sequence[bool] | np.ndarray, b: Sequence[bool] | np.ndarray, confidence: float = CONFIDENCE
) -> PairedDifference:
    """Compare two paired binary outcomes (A and B on the same units), exactly.

    Only the discordant units carry information on the difference; given their number
    ``d``, ``b_only`` is binomial(d, pi) and the rate difference is ``d (2 pi - 1) / n``.
    The Clopper-Pearson bounds of pi give the interval; the McNemar test is the exact
    binomial test of pi = 1/2.

    >>> r = paired_difference([True] * 30 + [False] * 70, [True] * 5 + [False] * 95)
    >>> r.a_only, r.b_only, r.difference, r.p_value < 1e-6
    (25, 0, -0.25, True)

    Raises:
        ValueError: different lengths, or no units.
    """
    x, y = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if x.shape != y.shape or x.size == 0:
        raise ValueError("stats: paired outcomes need two arrays of the same, non-zero length")
    from scipy.special import bdtr, betaincinv

    n = int(x.size)
    a_only, b_only = int(np.sum(x & ~y)), int(np.sum(~x & y))
    both = int(np.sum(x & y))
    d = a_only + b_only
    if d == 0:
        return PairedDifference(n, 0, 0, both, 0.0, 0.0, 0.0, 1.0)
    alpha = 1.0 - confidence
    lo = 0.0 if b_only == 0 else float(betaincinv(b_only, d - b_only + 1, alpha / 2))
    hi = 1.0 if b_only == d else float(betaincinv(b_only + 1, d - b_only, 1 - alpha / 2))
    p = min(1.0, 2.0 * float(bdtr(min(a_only, b_only), d, 0.5)))
    return PairedDifference(
        n,
        a_only,
        b_only,
        both,
        (b_only - a_only) / n,
        d * (2 * lo - 1) / n,
        d * (2 * hi - 1) / n,
        p,
    )
