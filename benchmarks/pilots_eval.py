"""LoS table of the level-k policies (issue 3 closing figures): `python benchmarks/pilots_eval.py`.

Flies 2000 single encounters (seed ``hasim.pilots.training.evaluate.EVAL_SEED``, never used
in training or validation) for L0 vs L0, L1 vs L0, L2 vs L1, L1 vs L1 and L2 vs L2 at
5, 7.5 and 10 nm, and prints the LoS rates with 95% Wilson intervals as a Markdown
table. ``--dir DIR`` evaluates the policies of DIR instead of the shipped ones;
``--json FILE`` also writes the rows. The same table: ``hasim train --evaluate``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

from hasim.pilots.policy_store import load_policy_file, policy_filename
from hasim.pilots.training.blas import limit_blas_threads
from hasim.pilots.training.evaluate import EVAL_SEED, EvalRow, evaluate_table


def main() -> None:
    """Parse the arguments, evaluate, print."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", type=Path, default=None, help="policy directory")
    ap.add_argument("--n", type=int, default=2000, help="encounters")
    ap.add_argument("--seed", type=int, default=EVAL_SEED, help="encounter seed")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = ap.parse_args()
    limit_blas_threads(1)
    loader = None
    if args.dir is not None:
        d: Path = args.dir

        def loader(level: int, h: float) -> Any:
            return load_policy_file(d / policy_filename(level, h), level, h)

    t0 = time.perf_counter()
    rows: list[EvalRow] = evaluate_table(n=args.n, seed=args.seed, loader=loader)
    print(
        "| horizon | pairing | LoS | rate | 95% Wilson | own deviation (nm) "
        "| final altitude offset, median (ft) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        lo, hi = r.ci95
        print(
            f"| {r.horizon_nm:g} nm | {r.pairing} | {r.los}/{r.n} "
            f"| {100 * r.rate:.1f}% | [{100 * lo:.1f}, {100 * hi:.1f}]% | {r.deviation_nm:.2f} "
            f"| {r.alt_offset_ft:.0f} |"
        )
    print(f"\n{time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.1f}")
    if args.json is not None:
        args.json.write_text(json.dumps([r.to_json() for r in rows], indent=2) + "\n")


if __name__ == "__main__":
    main()
