"""The paper's claims on the responsibility study, and how a claim is judged (paper IV-B).

Paper IV-B states four qualitative results (Figs. 18-21, :data:`FIGURES`), for both
SAA1 and SAA2 (:data:`CLAIMS`):

1. manned aircraft deviate more from their trajectories when only they are responsible
   than when responsibility is shared;
2. UAS deviate more when only they are responsible than when it is shared;
3. UAS flight time is shortest when only manned aircraft are responsible;
4. separation violations are fewest when responsibility is shared (Fig. 21: between
   manned aircraft and UAS).

Each is a set of pairwise comparisons "mode A has a smaller figure than mode B". A
comparison *holds* when A's 95% interval of the mean lies entirely below B's, *does not
hold* when it lies entirely above, and is *inconclusive* when the intervals overlap
(or a group has fewer than 2 runs). A claim holds when all its comparisons hold and
does not hold when any does not. Nothing is hard-coded: :func:`evaluate_claims`
computes every verdict from the statistics.

The modes of one seed fly the same traffic, so the study also gives the *paired*
verdict (:func:`paired_verdict`): the 95% interval of the per-seed difference B - A
(:func:`paired_differences`) lies above 0 (holds), below 0 (does not hold) or contains
0 (inconclusive). It removes the seed-to-seed variance of the traffic, which dominates
the marginal intervals, and is the sharper test of the two; both are reported.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from hasim.stats import FigureStats, mean_interval, paired_sd, seeds_for_difference
from hasim.studies.airspace.levels import Mode
from hasim.studies.airspace.summary import DAA_FIGURES

__all__ = [
    "ALL_CLAIMS",
    "CLAIMS",
    "DAA_FIGURES",
    "EMPTY",
    "ENCOUNTER_CLAIMS",
    "FIGURES",
    "RESOLVER_LABELS",
    "SUMMARY_FIGURES",
    "Claim",
    "ClaimResult",
    "Stats",
    "Verdict",
    "combine",
    "compare_less",
    "evaluate_claims",
    "paired_differences",
    "paired_verdict",
    "resolver_label",
]

RESOLVER_LABELS: dict[str, str] = {
    "fasano": "SAA1",
    "saa1": "SAA1",
    "mujumdar": "SAA2",
    "saa2": "SAA2",
    "mvp": "MVP",
}
"""Names of the resolvers in the paper's figures."""


def resolver_label(name: str) -> str:
    """``fasano`` -> ``SAA1``, ``mujumdar`` -> ``SAA2``, ``mvp`` -> ``MVP`` (else the name)."""
    return RESOLVER_LABELS.get(name, name)


FIGURES: dict[str, tuple[str, str, str]] = {
    "mean_deviation_nm_manned": (
        "Average trajectory deviation of manned aircraft",
        "nm",
        "fig18_manned_deviation.png",
    ),
    "mean_deviation_nm_uas": (
        "Average trajectory deviation of UAS",
        "nm",
        "fig19_uas_deviation.png",
    ),
    "mean_uas_flight_time_s": ("UAS flight time", "s", "fig20_uas_flight_time.png"),
    "los_events_manned_uas": (
        "Separation violations between manned aircraft and UAS",
        "LoS events per run",
        "fig21_los_manned_uas.png",
    ),
}
"""The four figures of paper Figs. 18-21: row figure -> (title, unit, PNG file name)."""
SUMMARY_FIGURES: tuple[str, ...] = (
    *FIGURES,
    "mean_vertical_deviation_ft_manned",
    "mean_vertical_deviation_ft_uas",
    "los_events_manned_manned",
    "nmac_events_manned_uas",
    "uas_completed",
    "n_encounters",
    "enc_mean_manned_deviation_norm",
    "enc_mean_uas_deviation_norm",
    "enc_mean_min_separation_norm",
    "enc_time_in_zone_s",
    "enc_los",
)
"""Figures reported per (mode, resolver) in the study's ``summary.json``."""
# DAA_FIGURES (re-exported from hasim.studies.airspace.summary, where the runs write them):
# the DO-365 figures, reported beside SUMMARY_FIGURES when the study runs with
# ``daa.alerting`` set (docs/daa.md)
Verdict = Literal["holds", "does not hold", "inconclusive"]


@dataclass(frozen=True)
class Claim:
    """A qualitative claim of paper IV-B: ``lower`` has a smaller figure than every ``higher``
    (with ``sense`` -1: a larger one; ``lower`` is the mode the claim favours)."""

    key: str
    text: str
    figure: str
    lower: Mode
    higher: tuple[Mode, ...]
    paper_figure: str
    sense: int = 1
    """1: ``lower`` has the smaller figure; -1: the larger (a separation: more is safer)."""


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "manned_deviation",
        "Manned aircraft deviate more when only they are responsible than when it is shared",
        "mean_deviation_nm_manned",
        "shared",
        ("manned",),
        "Fig. 18",
    ),
    Claim(
        "uas_deviation",
        "UAS deviate more when only they are responsible than when it is shared",
        "mean_deviation_nm_uas",
        "shared",
        ("uas",),
        "Fig. 19",
    ),
    Claim(
        "uas_flight_time",
        "UAS flight time is shortest when only manned aircraft are responsible",
        "mean_uas_flight_time_s",
        "manned",
        ("shared", "uas"),
        "Fig. 20",
    ),
    Claim(
        "los",
        "Separation violations (manned-UAS) are fewest when responsibility is shared",
        "los_events_manned_uas",
        "shared",
        ("manned", "uas"),
        "Fig. 21",
    ),
)
"""The paper's four claims (IV-B), each checked per resolver."""
ENCOUNTER_CLAIMS: tuple[Claim, ...] = (
    Claim(
        "enc_manned_deviation",
        "Per encounter: manned aircraft deviate more when only they are responsible than "
        "when it is shared",
        "enc_mean_manned_deviation_norm",
        "shared",
        ("manned",),
        "Fig. 18",
    ),
    Claim(
        "enc_uas_deviation",
        "Per encounter: UAS deviate more when only they are responsible than when it is shared",
        "enc_mean_uas_deviation_norm",
        "shared",
        ("uas",),
        "Fig. 19",
    ),
    Claim(
        "enc_separation",
        "Per encounter: the closest manned-UAS approach is widest when responsibility is shared",
        "enc_mean_min_separation_norm",
        "shared",
        ("manned", "uas"),
        "Fig. 21",
        sense=-1,
    ),
    Claim(
        "enc_time_in_zone",
        "Per encounter: the time inside the UAS's protected zone is shortest when "
        "responsibility is shared",
        "enc_time_in_zone_s",
        "shared",
        ("manned", "uas"),
        "Fig. 21",
    ),
)
"""Claims 1, 2 and 4 judged on the manned-UAS encounters (issue 14; figures of
:mod:`hasim.studies.airspace.interaction`): the per-run means over the same encounters in
every mode, so the paired difference per seed is the mean of the encounters' differences."""
ALL_CLAIMS: tuple[Claim, ...] = (*CLAIMS, *ENCOUNTER_CLAIMS)
"""Every claim the study judges, the paper's four first."""


def compare_less(a: FigureStats, b: FigureStats) -> Verdict:
    """Judge the claim "a < b" on 95% intervals.

    ``"holds"`` when a's interval lies entirely below b's, ``"does not hold"`` when it
    lies entirely above, ``"inconclusive"`` when they overlap or touch, or when either
    has fewer than 2 values (no interval).
    """
    if a.ci_low is None or a.ci_high is None or b.ci_low is None or b.ci_high is None:
        return "inconclusive"
    if a.ci_high < b.ci_low:
        return "holds"
    if b.ci_high < a.ci_low:
        return "does not hold"
    return "inconclusive"


def paired_verdict(diff: FigureStats) -> Verdict:
    """Judge "a < b" on the 95% interval of the paired differences ``b - a``.

    ``"holds"`` when the interval lies entirely above 0, ``"does not hold"`` when
    entirely below, ``"inconclusive"`` when it contains or touches 0 or when there are
    fewer than 2 pairs.
    """
    if diff.ci_low is None or diff.ci_high is None:
        return "inconclusive"
    if diff.ci_low > 0.0:
        return "holds"
    if diff.ci_high < 0.0:
        return "does not hold"
    return "inconclusive"


def combine(verdicts: Sequence[Verdict]) -> Verdict:
    """All pairwise comparisons hold: holds; any does not hold: does not hold; else inconclusive."""
    if verdicts and all(v == "holds" for v in verdicts):
        return "holds"
    if any(v == "does not hold" for v in verdicts):
        return "does not hold"
    return "inconclusive"


@dataclass(frozen=True)
class ClaimResult:
    """A claim checked for one resolver.

    Attributes:
        claim: the claim.
        resolver: the resolver name.
        verdict: the combined verdict on the marginal intervals (:func:`compare_less`).
        comparisons: per higher mode: ``higher``, ``verdict``, ``paired_verdict``, the
            paired difference ``paired`` = higher - lower over common seeds (``n``,
            ``mean``, ``ci95_low``, ``ci95_high``), its standard deviation ``paired_sd``
            and ``seeds_for_80pct_power``: the seeds a paired test needs to resolve a
            difference of the observed size (:func:`hasim.stats.seeds_for_difference`).
        paired_verdict: the combined verdict on the paired differences
            (:func:`paired_verdict`).
    """

    claim: Claim
    resolver: str
    verdict: Verdict
    comparisons: tuple[dict[str, Any], ...]
    paired_verdict: Verdict = "inconclusive"


EMPTY = FigureStats(0, None, None, None)
"""Statistics of a figure without values."""
Stats = Mapping[tuple[str, str], Mapping[str, FigureStats]]
"""(mode, resolver) -> figure -> statistics."""


def evaluate_claims(
    stats: Stats,
    resolvers: Sequence[str],
    paired: Mapping[tuple[str, str, str, str], FigureStats] | None = None,
) -> list[ClaimResult]:
    """Check :data:`ALL_CLAIMS` for every resolver (a mode missing from ``stats`` has no data).

    Args:
        stats: (mode, resolver) -> figure -> statistics of the runs.
        resolvers: resolvers to check, in order.
        paired: (figure, higher mode, lower mode, resolver) -> statistics of the per-seed
            difference ``sense x (higher - lower)`` (:func:`paired_differences`; for the
            paired verdicts; absent: inconclusive).
    """
    out = []
    for claim in ALL_CLAIMS:
        for res in resolvers:
            low = stats.get((claim.lower, res), {}).get(claim.figure, EMPTY)
            comps: list[dict[str, Any]] = []
            verdicts: list[Verdict] = []
            pverdicts: list[Verdict] = []
            for hi in claim.higher:
                high = stats.get((hi, res), {}).get(claim.figure, EMPTY)
                diff = (paired or {}).get((claim.figure, hi, claim.lower, res), EMPTY)
                less = compare_less(low, high) if claim.sense > 0 else compare_less(high, low)
                verdicts.append(less)
                pverdicts.append(paired_verdict(diff))
                sd = paired_sd(diff)
                need = (
                    seeds_for_difference(sd, diff.mean)
                    if sd is not None and diff.mean is not None
                    else None
                )
                comps.append(
                    {
                        "higher": hi,
                        "verdict": verdicts[-1],
                        "paired_verdict": pverdicts[-1],
                        "paired": diff.as_doc(),
                        "paired_sd": None if sd is None else round(sd, 6),
                        "seeds_for_80pct_power": need,
                    }
                )
            out.append(ClaimResult(claim, res, combine(verdicts), tuple(comps), combine(pverdicts)))
    return out


def paired_differences(
    rows: Sequence[Mapping[str, Any]], resolvers: Sequence[str]
) -> dict[tuple[str, str, str, str], FigureStats]:
    """Per-seed differences ``sense x (higher - lower mode)`` of every claim's figure
    (positive: in the claim's favour).

    Args:
        rows: the study's result rows (``mode``, ``resolver``, ``seed`` and the figures).
        resolvers: the resolvers to pair.

    Returns:
        (figure, higher mode, lower mode, resolver) -> statistics of the differences.
    """
    value = {(r["mode"], r["resolver"], r["seed"]): r for r in rows}
    out: dict[tuple[str, str, str, str], FigureStats] = {}
    for claim in ALL_CLAIMS:
        for res in resolvers:
            for hi in claim.higher:
                diffs = []
                for (m, rr, seed), row in value.items():
                    low = value.get((claim.lower, res, seed))
                    if m != hi or rr != res or low is None:
                        continue
                    a, b = row.get(claim.figure), low.get(claim.figure)
                    if a is not None and b is not None:
                        diffs.append(claim.sense * (float(a) - float(b)))
                out[(claim.figure, hi, claim.lower, res)] = mean_interval(diffs)
    return out
