"""Interval estimators and the paired comparison of hasim.stats (DESIGN 7).

``paired_difference`` is checked against scipy's exact binomial test and Clopper-Pearson
interval (``scipy.stats.binomtest``) on the discordant units, and on properties: the
difference and its interval are antisymmetric in the two treatments, the interval
contains the estimate, and identical outcomes give a zero difference.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hasim.pilots.training.trainer import stable_round
from hasim.stats import paired_difference


def outcomes(a_only: int, b_only: int, both: int, neither: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1] * a_only + [0] * b_only + [1] * both + [0] * neither, bool)
    b = np.array([0] * a_only + [1] * b_only + [1] * both + [0] * neither, bool)
    return a, b


@pytest.mark.parametrize(("a_only", "b_only"), [(25, 0), (7, 3), (0, 4), (349, 2), (10, 10)])
def test_paired_difference_matches_scipy(a_only: int, b_only: int) -> None:
    stats = pytest.importorskip("scipy.stats")
    a, b = outcomes(a_only, b_only, 12, 500)
    r = paired_difference(a, b)
    n, d = a.size, a_only + b_only
    assert (r.n, r.a_only, r.b_only, r.both) == (n, a_only, b_only, 12)
    assert r.difference == pytest.approx((b_only - a_only) / n, abs=1e-15)
    test = stats.binomtest(b_only, d, 0.5)
    assert r.p_value == pytest.approx(test.pvalue, rel=1e-9)
    ci = test.proportion_ci(confidence_level=0.95, method="exact")
    assert r.ci_low == pytest.approx(d * (2 * ci.low - 1) / n, abs=1e-12)
    assert r.ci_high == pytest.approx(d * (2 * ci.high - 1) / n, abs=1e-12)


@given(st.integers(0, 60), st.integers(0, 60), st.integers(0, 30), st.integers(1, 200))
def test_paired_difference_properties(a_only: int, b_only: int, both: int, neither: int) -> None:
    a, b = outcomes(a_only, b_only, both, neither)
    r, s = paired_difference(a, b), paired_difference(b, a)
    assert r.ci_low <= r.difference <= r.ci_high
    assert s.difference == pytest.approx(-r.difference, abs=1e-15)
    assert s.ci_low == pytest.approx(-r.ci_high, abs=1e-12)
    assert s.p_value == pytest.approx(r.p_value, abs=1e-12) and 0.0 <= r.p_value <= 1.0
    same = paired_difference(a, a)
    assert (same.difference, same.ci_low, same.ci_high, same.p_value) == (0.0, 0.0, 0.0, 1.0)


def test_paired_difference_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="same"):
        paired_difference([True, False], [True])
    with pytest.raises(ValueError, match="same"):
        paired_difference([], [])


def test_stable_round_worked_values() -> None:
    # n = 500. Rounds 1-4 average 20.5% (102 of 500): Wilson [17.1, 24.1]% holds all four.
    # Rounds 0-2 average 26.7%: [22.9, 30.7]% leaves out 36% and 21%; rounds 1-3 average
    # 20.7% (103): [17.2, 24.4]% holds 23, 21 and 18%.
    rates = [0.36, 0.23, 0.21, 0.18, 0.20, 0.19, 0.34, 0.18]
    assert stable_round(rates, 500, 4) == 4
    assert stable_round(rates, 500, 3) == 3
    assert stable_round([0.5, 0.1, 0.5, 0.1], 500, 2) is None
    assert stable_round([0.2, 0.2], 500, 2) == 1
    with pytest.raises(ValueError, match="window"):
        stable_round(rates, 500, 1)


def test_seeds_for_a_paired_difference() -> None:
    from hasim.stats import mean_interval, paired_sd, seeds_for_difference

    assert seeds_for_difference(1.0, 0.5) == 34  # normal approximation: 31.4
    assert seeds_for_difference(1.0, -0.5) == 34  # two-sided
    assert seeds_for_difference(2.0, 1.0) == 34  # only sd / delta matters
    n = seeds_for_difference(1.0, 0.2)
    assert n is not None and 190 < n < 200  # ((1.96 + 0.84) / 0.2)^2 = 196.2, + t
    assert seeds_for_difference(1.0, 0.0) is None and seeds_for_difference(0.0, 1.0) == 2
    assert seeds_for_difference(1.0, 1e-4, n_max=1000) is None
    x = np.random.default_rng(1).normal(0.4, 1.5, 25)
    assert paired_sd(mean_interval(x)) == pytest.approx(float(x.std(ddof=1)), rel=1e-12)
    assert paired_sd(mean_interval([1.0])) is None
    with pytest.raises(ValueError, match="finite sd"):
        seeds_for_difference(float("nan"), 1.0)
