"""The navigation rule's effect, measured: `python benchmarks/nav_rule.py [--n 2000]`.

Flies the evaluation encounters of ``hasim train --evaluate`` (seed
``hasim.pilots.training.evaluate.EVAL_SEED``) with the shipped level-1 and level-2 policies
as shipped (navigation rule on) and with the same networks without it, for L1 vs L0,
L2 vs L1, L1 vs L1 and L2 vs L2 at 5, 7.5 and 10 nm, and prints per cell the LoS
counts, the number of encounters whose LoS outcome differs, and the median final
altitude offset and mean horizontal deviation of the own aircraft (docs/pilots.md,
"Known limitations").
"""

from __future__ import annotations

import argparse

import numpy as np

from hasim.pilots.base import PilotPolicy
from hasim.pilots.levelk import Level0Policy, LevelKPolicy, obs_params_for
from hasim.pilots.policy_store import load_policy
from hasim.pilots.training.blas import limit_blas_threads
from hasim.pilots.training.env import PairOutcome, encounter_batch, run_pair
from hasim.pilots.training.evaluate import EVAL_SEED
from hasim.units import m_to_ft, m_to_nm


def without_rule(p: LevelKPolicy) -> LevelKPolicy:
    """The same network and rules, navigation rule off."""
    return LevelKPolicy(
        p.q, p.level, p.obs_params, p.encoding, p.temperature,
        goal_rule=p.goal_rule, transform=p.transform, goal_angle_rad=p.goal_angle_rad,
        nav_rule=False,
    )  # fmt: skip


def _cell(out: PairOutcome) -> str:
    dz = float(m_to_ft(float(np.median(np.abs(out.alt_offset_m)))))
    dev = float(m_to_nm(float(out.deviation_m.mean())))
    return f"{int(out.los.sum()):>5} LoS, {dz:>6.0f} ft, {dev:.2f} nm"


def main() -> None:
    """Parse the arguments, fly both variants, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="encounters")
    args = ap.parse_args()
    limit_blas_threads(1)
    enc = encounter_batch(args.n, np.random.default_rng(EVAL_SEED))
    print(f"{args.n} encounters, seed {EVAL_SEED}; per cell: LoS count, median |final altitude "
          "offset|, mean horizontal deviation of the own aircraft")  # fmt: skip
    print(f"{'horizon':>7} {'pairing':>7} | {'with the rule':>30} | {'without':>30} | differ")
    for h in (5.0, 7.5, 10.0):
        zero = Level0Policy(obs_params_for(h))
        l1, l2 = load_policy(1, h), load_policy(2, h)
        pairs: list[tuple[str, LevelKPolicy, PilotPolicy | None]] = [
            ("L1vL0", l1, zero), ("L2vL1", l2, l1), ("L1vL1", l1, None), ("L2vL2", l2, None)
        ]  # fmt: skip
        for name, own, other in pairs:
            a = run_pair(own, other, enc, np.random.default_rng(0))
            bare_other = other if not isinstance(other, LevelKPolicy) else without_rule(other)
            b = run_pair(without_rule(own), bare_other, enc, np.random.default_rng(0))
            differ = int(np.sum(a.los != b.los))
            print(f"{h:>7g} {name:>7} | {_cell(a):>30} | {_cell(b):>30} | {differ}")


if __name__ == "__main__":
    main()
