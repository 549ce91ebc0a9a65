"""Does the continuous encoding lower L1 vs L0's regular violations? Train and compare.

Trains level 1 at 10 nm twice with the shipped configuration, once with the sign
encoding (the paper's; the shipped policy) and once with the continuous one (the
paper's "to improve the precision" remark), whose inputs do not repeat, so that Rprop
fits a seeded random subset of ``--max-patterns`` distinct patterns per iteration.
Then flies both against level-0 (and against themselves) on the evaluation encounters
(seed ``EVAL_SEED``) and prints the LoS rate over all encounters and over the regular
ones (not difficult for L1 vs L0: docs/difficult.md). docs/pilots.md, "Tried and not
kept".

::

    python benchmarks/encoding_trial.py [--max-patterns 20000] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import encounter_rows
from hasim.pilots.levelk import Level0Policy, obs_params_for
from hasim.pilots.policy_store import load_policy_file, policy_filename
from hasim.pilots.training.blas import limit_blas_threads
from hasim.pilots.training.evaluate import EVAL_SEED
from hasim.pilots.training.jobs import shipped_config, train_and_save


def evaluate(path: Path, n: int) -> dict[str, Any]:
    """L1 vs L0 and L1 vs L1 of the level-1 policy at ``path`` (10 nm, EVAL_SEED)."""
    policy = load_policy_file(path, 1, 10.0)

    def factory(spec: Any) -> Any:
        return Level0Policy(obs_params_for(10.0)) if spec.name == "level0" else policy

    return encounter_rows(n, EVAL_SEED, 10.0, ("L1vL0", "L1vL1"), factory)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max-patterns", type=int, default=20000)
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--out", type=Path, default=None, help="keep the policies here")
    args = ap.parse_args(argv)
    limit_blas_threads(1)
    root = args.out or Path(tempfile.mkdtemp(prefix="hasim_encoding_"))
    trials = {
        "sign": {},
        "continuous": {"encoding": "continuous", "max_patterns": args.max_patterns},
    }
    print(f"# level 1, 10 nm; {args.n} evaluation encounters (seed {EVAL_SEED})")
    print("| encoding | training (s) | L1 vs L0 | L1 vs L0, regular | L1 vs L1 |")
    print("|---|---|---|---|---|")
    for name, over in trials.items():
        t0 = time.perf_counter()
        train_and_save(shipped_config(1, 10.0, 0, **over), root / name)
        wall = time.perf_counter() - t0
        r = evaluate(root / name / policy_filename(1, 10.0), args.n)
        a, s = r["L1vL0"], r["L1vL1"]
        print(f"| {name} | {wall:.0f} | {100 * a['los_rate']:.2f}% | "
              f"{100 * a['los_rate_regular']:.2f}% | {100 * s['los_rate']:.2f}% |")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
