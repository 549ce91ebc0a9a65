"""The difficult-to-resolve labels of one encounter set: per responders and joint.

For each distance horizon: the joint label (both pilots act from either's first
detection, hasim 0.1) and the per-pairing labels (only the responding pilots act, each
from its own first detection): share, reason counts, search size and wall time
(docs/difficult.md, "Measured").

::

    python benchmarks/difficult_labels.py [--n 5000] [--seed 1] [--horizons 5,7.5,10]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from hasim.scenarios.encounters import generate_encounters
from hasim.studies.encounters.difficult import REASON_NAMES, SearchParams, label_difficult
from hasim.studies.encounters.study import RESPONDERS, study_duration_s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--horizons", default="5,7.5,10")
    args = ap.parse_args(argv)
    enc = generate_encounters(args.n, np.random.default_rng(args.seed))
    search = SearchParams(t_end_s=enc.state.t + study_duration_s(enc))
    print(f"# {args.n} encounters, generate_encounters(n, default_rng({args.seed}))")
    print("| horizon | label | difficult | " + " | ".join(REASON_NAMES) + " | nodes | time |")
    print("|---|---|---|" + "---|" * len(REASON_NAMES) + "---|---|")
    modes = [("joint", (True, True), False)]
    modes += [(k, v, True) for k, v in RESPONDERS.items() if k != "intruder"]
    for h in (float(x) for x in args.horizons.split(",")):
        for name, resp, own in modes:
            t0 = time.perf_counter()
            lab = label_difficult(
                enc.state, enc.plan, h, search=search, responders=resp, own_detection=own
            )
            wall = time.perf_counter() - t0
            counts = np.bincount(lab.reason.astype(np.int64), minlength=len(REASON_NAMES))
            cells = " | ".join(str(int(c)) for c in counts)
            print(
                f"| {h:g} nm | {name} | {100 * lab.difficult.mean():.2f}% | {cells} "
                f"| {lab.n_nodes} | {wall:.2f} s |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
