"""Back to the clearance in the crowded airspace: the same runs under each navigation rule.

Flies the responsibility study's airspace runs (188 manned aircraft + 3 UAS, shared
responsibility, SAA1, the seeds given) with the shipped networks under the clearance
rule (shipped) and under hasim 0.1's destination rule, and prints per rule the means
over the seeds of the manned aircraft's horizontal and vertical deviation and of the
LoS events per run, then the paired per-seed differences (clearance minus destination)
with their 95% Student-t intervals, and the pilots' decide time per simulated hour
and the simulated seconds per wall second of each rule, both rules measured in the
same process under the same load (docs/responsibility.md).

::

    python benchmarks/clearance_airspace.py [--seeds 0-9] [--mode shared] [--resolver fasano]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from typing import Any

from hasim.pilots.registry import level_policy_for
from hasim.runner.sweep import parse_seeds
from hasim.stats import mean_interval
from hasim.studies.airspace.run import parse_airspace_run, simulate_airspace

FIGURES: tuple[str, ...] = (
    "mean_deviation_nm_manned",
    "mean_vertical_deviation_ft_manned",
    "los_events_manned_manned",
    "los_events_manned_uas",
)


def run(rule: str, seeds: list[int], mode: str, resolver: str) -> list[dict[str, Any]]:
    """The summaries of the seeds' runs with every level-k policy flying ``rule``.

    The runs' pilots share the registry's 10 nm policies, so the rule is set on those
    for the runs and put back afterwards."""
    shared = [level_policy_for(level, 10.0) for level in (1, 2)]
    saved = [p.nav_rule for p in shared]  # type: ignore[union-attr]
    try:
        for p in shared:
            p.nav_rule = rule  # type: ignore[union-attr]
        cfg = parse_airspace_run({"mode": mode, "resolver": resolver}, "benchmark")
        return [simulate_airspace(cfg, s).summary for s in seeds]
    finally:
        for p, r in zip(shared, saved, strict=True):
            p.nav_rule = r  # type: ignore[union-attr]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--mode", default="shared")
    ap.add_argument("--resolver", default="fasano")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    out = {r: run(r, seeds, args.mode, args.resolver) for r in ("clearance", "destination")}
    print(f"# {len(seeds)} seeds, {args.mode} responsibility, {args.resolver}")
    print("| figure | clearance | destination | clearance - destination (95%) |")
    print("|---|---|---|---|")
    for f in FIGURES:
        a = [s[f] for s in out["clearance"]]
        b = [s[f] for s in out["destination"]]
        ma, mb = mean_interval(a), mean_interval(b)
        d = mean_interval([x - y for x, y in zip(a, b, strict=True)])
        print(f"| {f} | {ma.mean:.4g} | {mb.mean:.4g} | {d.mean:+.4g} [{d.ci_low:+.4g}, "
              f"{d.ci_high:+.4g}] |")  # fmt: skip
    print("\n| rule | decide s per simulated hour (median over seeds) | sim-s per wall-s |")
    print("|---|---|---|")
    for rule, runs in out.items():
        per_h = [3600.0 * s["timings"]["decide_s"] / s["duration_s"] for s in runs]
        speed = [s["timings"]["sim_s_per_wall_s"] for s in runs]
        print(f"| {rule} | {statistics.median(per_h):.2f} | {statistics.median(speed):.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
