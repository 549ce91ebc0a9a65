"""Would a level-3 policy let the dynamic level-2 pilot answer a level-2 intruder better?

Issue 12's first option for the dynamic rule: train level 3 (NFQ, the shipped
configuration, against the frozen shipped level 2 of the horizon) and let a dynamic
pilot that believes its intruder is level 2 play level 3 (reply ``"best"``, m + 1
everywhere) instead of level 1 (reply ``"consistent"``, the default). Prints the
static replies to a level-2 intruder (L1 vs L2, L3 vs L2) and the dynamic pairings
under both replies, on the same encounters of a development seed (default 11, never
the seed results are reported on). docs/pilots.md, "Level 3: tried, not shipped".

::

    python benchmarks/level3_trial.py [--n 2000] [--seed 11] [--horizon-nm 10]
        [--policy level3_h10nm.npz | --out DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import DEV_SEED, encounter_rows
from hasim.pilots.dynamic import CAUTIOUS_PRIOR, DynamicLevelK, Reply
from hasim.pilots.levelk import LevelKPolicy
from hasim.pilots.policy_store import load_policy, load_policy_file, policy_filename
from hasim.pilots.registry import PilotSpec, level_policy_for
from hasim.pilots.training.blas import limit_blas_threads
from hasim.pilots.training.jobs import shipped_config, train_and_save

DYNAMIC = ("D1vL1", "D2vL2", "D1vD1", "D2vD2", "D2vL1", "D1vL2")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=DEV_SEED)
    ap.add_argument("--horizon-nm", type=float, default=10.0)
    ap.add_argument("--policy", type=Path, default=None, help="a trained level-3 file")
    ap.add_argument("--out", type=Path, default=None, help="keep the trained policy here")
    args = ap.parse_args(argv)
    limit_blas_threads(1)
    h = float(args.horizon_nm)
    path = args.policy
    if path is None:
        root = args.out or Path(tempfile.mkdtemp(prefix="hasim_level3_"))
        t0 = time.perf_counter()
        path = train_and_save(shipped_config(3, h, 0), root, load_policy(2, h))
        print(f"# trained level 3 at {h:g} nm against the shipped level 2 in "
              f"{time.perf_counter() - t0:.0f} s: {path}")  # fmt: skip
    l3: LevelKPolicy = load_policy_file(path, 3, h)
    val = l3.meta.get("validation", {}).get("los_vs_prev", {})
    if val.get("rate") is not None:
        print(f"# its validation LoS vs level 2: {100 * val['rate']:.1f}% (n {val['n']})")
    print(f"# {args.n} encounters, seed {args.seed}, {h:g} nm")

    def as_level3(spec: PilotSpec) -> Any:  # "L1vL2" flown with level 3 as pilot A
        return l3 if spec.name == "level1" else spec.build()

    l1 = encounter_rows(args.n, args.seed, h, ("L1vL2",), None)["L1vL2"]
    l3r = encounter_rows(args.n, args.seed, h, ("L1vL2",), as_level3)["L1vL2"]
    print(f"static replies to a level-2 intruder: L1 vs L2 {100 * l1['los_rate']:.2f}%, "
          f"L3 vs L2 {100 * l3r['los_rate']:.2f}%")  # fmt: skip
    print("| reply | " + " | ".join(DYNAMIC) + " | pooled D1vL1 + D2vL2 |")
    print("|---|" + "---|" * (len(DYNAMIC) + 1))
    replies: tuple[Reply, ...] = ("consistent", "best")
    for reply in replies:

        def make(spec: PilotSpec, reply: Reply = reply) -> Any:
            if spec.name != "dynamic":
                return spec.build()
            pol: dict[int, Any] = {k: level_policy_for(k, h) for k in (0, 1, 2)}
            pol[3] = l3
            # the cautious prior at both base levels, as when this trial was measured
            return DynamicLevelK(int(spec.base_level or 1), pol, reply=reply, prior=CAUTIOUS_PRIOR)

        res = encounter_rows(args.n, args.seed, h, DYNAMIC, make)
        pooled = (res["D1vL1"]["los_count"] + res["D2vL2"]["los_count"]) / (2 * args.n)
        cells = " | ".join(f"{100 * res[p]['los_rate']:.2f}%" for p in DYNAMIC)
        print(f"| {reply} | {cells} | {100 * pooled:.2f}% |")
    print(f"(policy file: {policy_filename(3, h)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
