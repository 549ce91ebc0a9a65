"""Would a level 2 trained with a heavier separation weight help the dynamic pilots?

Issue 12: the pooled D1 vs L1 + D2 vs L2 rate is bounded by how well the level-1 and
level-2 policies answer each other (docs/pilots.md, "What bounds it"). This trains
level 2 at one horizon against the shipped level 1 with the shipped configuration but
the separation weight S of paper eq 11 set to each ``--separation`` value (the shipped
weight is 100), two trainings at a time, and flies the static and dynamic pairings with
the shipped level 0 and 1 and each level 2 (the shipped one first) on the same
encounters of a development seed (default 11, never the seed results are reported on).

::

    python benchmarks/level2_weights.py [--separation 300 1000] [--n 2000] [--seed 11]
        [--horizon-nm 10] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from common import DEV_SEED, encounter_rows
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.levelk import LevelKPolicy
from hasim.pilots.policy_store import load_policy, load_policy_file
from hasim.pilots.registry import PilotSpec, level_policy_for
from hasim.pilots.training.blas import limit_blas_threads
from hasim.pilots.training.jobs import shipped_config, train_and_save

PAIRINGS = ("L1vL1", "L2vL1", "L1vL2", "L2vL2", "D1vL1", "D2vL2", "D1vD1", "D2vD2")


def _train(job: tuple[float, float, str]) -> str:
    """Train level 2 at the horizon with separation weight ``s`` into ``out``."""
    h, s, out = job
    limit_blas_threads(1)
    w = shipped_config(2, h, 0).weights
    cfg = shipped_config(2, h, 0, weights=(w[0], float(s), w[2], w[3]))
    return str(train_and_save(cfg, out, load_policy(1, h)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--separation", type=float, nargs="+", default=[300.0, 1000.0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=DEV_SEED)
    ap.add_argument("--horizon-nm", type=float, default=10.0)
    ap.add_argument("--out", type=Path, default=None, help="keep the trained policies here")
    args = ap.parse_args(argv)
    limit_blas_threads(1)
    h = float(args.horizon_nm)
    root = args.out or Path(tempfile.mkdtemp(prefix="hasim_level2_weights_"))
    jobs = [(h, s, str(root / f"s{s:g}")) for s in args.separation]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as pool:
        paths = list(pool.map(_train, jobs))
    print(f"# trained {len(jobs)} level-2 policies at {h:g} nm in "
          f"{time.perf_counter() - t0:.0f} s (two at a time): {root}")  # fmt: skip
    policies: list[tuple[str, LevelKPolicy]] = [("100 (shipped)", load_policy(2, h))]
    policies += [
        (f"{s:g}", load_policy_file(Path(p), 2, h))
        for s, p in zip(args.separation, paths, strict=True)
    ]
    print(f"# {args.n} encounters, seed {args.seed}, {h:g} nm; LoS rates")
    print(
        "| S weight | validation L2 vs L1 | " + " | ".join(PAIRINGS) + " | pooled D1vL1 + D2vL2 |"
    )
    print("|---|---|" + "---|" * (len(PAIRINGS) + 1))
    for label, l2 in policies:

        def make(spec: PilotSpec, l2: LevelKPolicy = l2) -> Any:
            if spec.name == "level2":
                return l2
            if spec.name == "dynamic":
                pol = {0: level_policy_for(0, h), 1: level_policy_for(1, h), 2: l2}
                return DynamicLevelK(int(spec.base_level or 1), pol)
            return spec.build()

        res = encounter_rows(args.n, args.seed, h, PAIRINGS, make)
        val = l2.meta.get("validation", {}).get("los_vs_prev", {}).get("rate")
        pooled = (res["D1vL1"]["los_count"] + res["D2vL2"]["los_count"]) / (2 * args.n)
        cells = " | ".join(f"{100 * res[p]['los_rate']:.2f}%" for p in PAIRINGS)
        vtxt = f"{100 * val:.1f}%" if val is not None else "-"
        print(f"| {label} | {vtxt} | {cells} | {100 * pooled:.2f}% |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
