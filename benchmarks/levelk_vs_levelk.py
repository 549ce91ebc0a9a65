"""Why level-k vs level-k fails for k = 2 and not for k = 1: the first manoeuvres.

Flies L1 vs L1 and L2 vs L2 (same policy on both aircraft) on the same random
encounters and records, for every encounter, the two pilots' actions at the first
decision at which each detects the other. Prints how often each combination occurs
(complementary vertical split, same direction, turns, one pilot straight ...) and the
LoS rate within each, per pairing (docs/pilots.md, "Level-k vs level-k").

::

    python benchmarks/levelk_vs_levelk.py [--n 2000] [--seed 11] [--horizon-nm 10]
"""

from __future__ import annotations

import sys
from collections import Counter
from typing import Any

import numpy as np

from common import encounter_args
from hasim.pilots.actions import DOWN, LEFT, RIGHT, STRAIGHT, UP
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.registry import level_policy_for
from hasim.scenarios.encounters import generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.studies.encounters.study import study_duration_s

NAMES = {LEFT: "left", STRAIGHT: "straight", RIGHT: "right", UP: "up", DOWN: "down"}


def kind(a: int, b: int) -> str:
    """A name for the first actions (a, b) of the two pilots."""
    vertical = {UP, DOWN}
    if a in vertical and b in vertical:
        return "vertical split (one up, one down)" if a != b else "both climb or both descend"
    if STRAIGHT in (a, b):
        return "straight and " + NAMES[b if a == STRAIGHT else a] if a != b else "both straight"
    if a in vertical or b in vertical:
        return "one turns, one pitches"
    return "both turn"


class FirstActions:
    """Wraps a policy; keeps each pilot's action at its first detection."""

    def __init__(self, inner: Any, n: int) -> None:
        self.inner, self.name = inner, inner.name
        self.first = np.full((n, 2), -1, np.int64)

    def reset(self, state: Any) -> None:
        self.inner.reset(state)

    def decide(self, ctx: DecisionContext) -> Any:
        act = self.inner.decide(ctx)
        det = ctx.observation(self.inner.obs_params).status == 1
        new = det & (self.first < 0)
        self.first[new] = act[new]
        return act


def main(argv: list[str] | None = None) -> int:
    args = encounter_args(__doc__, argv)
    enc = generate_encounters(args.n, np.random.default_rng(args.seed))
    params = SimParams(duration_s=study_duration_s(enc), saa_equipped="none")
    for level in (1, 2):
        pol = FirstActions(level_policy_for(level, args.horizon_nm), args.n)
        pilots = PilotSet((pol,), np.zeros((args.n, 2), np.int64))
        res = simulate(enc.state, enc.plan, params, pilots, np.random.default_rng(0))
        los = res.metrics.los_events.sum(axis=1) > 0
        both = np.asarray((pol.first >= 0).all(axis=1), dtype=bool)
        pairs = zip(pol.first.tolist(), both.tolist(), strict=True)
        names = np.array([kind(a, b) if ok else "" for (a, b), ok in pairs])
        groups = Counter(names[both].tolist())
        print(f"## L{level} vs L{level}: LoS {100 * los.mean():.1f}%, both detect in "
              f"{int(both.sum())} of {args.n}")  # fmt: skip
        print("| first actions | encounters | LoS |")
        print("|---|---|---|")
        for name, count in groups.most_common():
            sel = names == name
            print(f"| {name} | {count} | {100 * los[sel].mean():.1f}% |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
