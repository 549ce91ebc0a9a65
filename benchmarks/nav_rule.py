"""The navigation rules' effect, measured: `python benchmarks/nav_rule.py [--n 2000]`.

Flies the evaluation encounters of ``hasim train --evaluate`` (seed
``hasim.pilots.training.evaluate.EVAL_SEED``, or ``--seed``) with the shipped level-1
and level-2 networks under each navigation rule of :class:`hasim.pilots.levelk.LevelKPolicy`
(``clearance``: back to the planned track and level once the return probe is clear;
``destination``: hasim 0.1's, towards the destination with nobody within the horizon;
``off``: the network everywhere), for L1 vs L0, L2 vs L1, L1 vs L1 and L2 vs L2 at
5, 7.5 and 10 nm. Per cell: the LoS count (on the clearance rule's cell also
``(+lost/-saved)``: the encounters that lose separation with it and not with the
destination rule, and the other way round) and the median |final altitude offset| of
the own aircraft (docs/pilots.md, "Back to the clearance").
"""

from __future__ import annotations

import argparse
import copy

import numpy as np

from hasim.pilots.base import PilotPolicy
from hasim.pilots.levelk import Level0Policy, LevelKPolicy, NavRule, obs_params_for
from hasim.pilots.policy_store import load_policy
from hasim.pilots.training.blas import limit_blas_threads
from hasim.pilots.training.env import PairOutcome, encounter_batch, run_pair
from hasim.pilots.training.evaluate import EVAL_SEED
from hasim.units import m_to_ft

RULES: tuple[NavRule, ...] = ("clearance", "destination", "off")


def with_rule(p: PilotPolicy, rule: NavRule) -> PilotPolicy:
    """The same network and rules, with navigation rule ``rule`` (level-0 unchanged)."""
    if not isinstance(p, LevelKPolicy):
        return p
    out = copy.copy(p)  # shares the (read-only) network
    out.nav_rule = rule
    return out


def _cell(out: PairOutcome, ref: PairOutcome | None) -> str:
    dz = float(m_to_ft(float(np.median(np.abs(out.alt_offset_m)))))
    diff = ""
    if ref is not None:
        new = int(np.sum(out.los & ~ref.los))
        saved = int(np.sum(~out.los & ref.los))
        diff = f" (+{new}/-{saved})"
    return f"{int(out.los.sum()):>4} LoS{diff:<10} {dz:>6.0f} ft"


def main() -> None:
    """Parse the arguments, fly every rule, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="encounters")
    ap.add_argument("--seed", type=int, default=EVAL_SEED, help="encounter seed")
    args = ap.parse_args()
    limit_blas_threads(1)
    enc = encounter_batch(args.n, np.random.default_rng(args.seed))
    print(f"{args.n} encounters, seed {args.seed}; per cell: LoS count (clearance row: "
          "encounters lost / saved against the destination rule), median |final altitude "
          "offset| of the own aircraft")  # fmt: skip
    head = " | ".join(f"{r:>26}" for r in RULES)
    print(f"{'horizon':>7} {'pairing':>7} | {head}")
    for h in (5.0, 7.5, 10.0):
        zero = Level0Policy(obs_params_for(h))
        l1, l2 = load_policy(1, h), load_policy(2, h)
        pairs: list[tuple[str, PilotPolicy, PilotPolicy | None]] = [
            ("L1vL0", l1, zero), ("L2vL1", l2, l1), ("L1vL1", l1, None), ("L2vL2", l2, None)
        ]  # fmt: skip
        for name, own, other in pairs:
            outs = {
                r: run_pair(
                    with_rule(own, r),
                    None if other is None else with_rule(other, r),
                    enc,
                    np.random.default_rng(0),
                )
                for r in RULES
            }
            cells = [_cell(outs["clearance"], outs["destination"])]
            cells += [_cell(outs[r], None) for r in RULES[1:]]
            print(f"{h:>5g}nm {name:>7} | " + " | ".join(f"{c:>26}" for c in cells))


if __name__ == "__main__":
    main()
