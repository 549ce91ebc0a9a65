"""How the dynamic level-k rule was chosen: variants and ablations on the same encounters.

For each rule (the three variants of :mod:`hasim.pilots.dynamic`, and the belief
variant with one of its choices changed: prior, reply, hold) the dynamic pairings fly
the same random encounters at one horizon; the table gives every pairing's LoS rate
and the pooled D1vL1 + D2vL2 rate. The static rows (L1vL1, L2vL2) are printed once.
Run on a development seed (default 11), never on the seed the results are reported on.

::

    python benchmarks/dynamic_rules.py [--n 2000] [--seed 11] [--horizon-nm 10]
"""

from __future__ import annotations

import sys
from typing import Any

from common import encounter_args, encounter_rows
from hasim.pilots.dynamic import CAUTIOUS_PRIOR, UNIFORM_PRIOR, WARY_PRIOR, DynamicLevelK
from hasim.pilots.registry import PilotSpec, level_policy_for

RULES: dict[str, dict[str, Any]] = {
    "belief (default)": {},
    "belief, uniform prior": {"prior": UNIFORM_PRIOR},
    "belief, cautious prior at both base levels": {"prior": CAUTIOUS_PRIOR},
    "belief, prior on the own level": {"prior": "own"},
    "belief, no hold": {"hold": False},
    "belief, capped reply": {"reply": "capped"},
    "capped (hasim 0.1)": {"variant": "capped"},
    "literal (paper Fig. 9)": {"variant": "literal"},
}
"""Rule name -> DynamicLevelK arguments (``prior="own"``: 0.5 on the pilot's base level).
The default is the cautious prior at base 1 and the wary prior at base 2."""
DYNAMIC = ("D1vL1", "D2vL2", "D1vD1", "D2vD2", "D2vL1", "D1vL2", "D1vD2")
STATIC = ("L1vL1", "L2vL2", "L2vL1", "L1vL2")


def factory_for(rule: dict[str, Any]) -> Any:
    """A pilot factory flying the registry's policies, dynamic pilots with ``rule``."""

    def make(spec: PilotSpec) -> Any:
        if spec.name != "dynamic":
            return spec.build()
        base, h = int(spec.base_level or 1), float(spec.horizon_nm or 10.0)
        kw = dict(rule)
        if kw.get("prior") == "own":
            prior = [0.25, 0.25, 0.25]
            prior[base] = 0.5
            kw["prior"] = prior
        levels = [level_policy_for(k, h) for k in (0, 1, 2)]
        return DynamicLevelK(base, levels, **kw)

    return make


def main(argv: list[str] | None = None) -> int:
    args = encounter_args(__doc__, argv)
    h = float(args.horizon_nm)
    print(
        f"# {args.n} encounters, seed {args.seed}, {h:g} nm "
        f"(cautious prior {CAUTIOUS_PRIOR}, wary prior {WARY_PRIOR})"
    )
    static = encounter_rows(args.n, args.seed, h, STATIC)
    print("static: " + ", ".join(f"{p} {100 * static[p]['los_rate']:.2f}%" for p in STATIC))
    print("| rule | " + " | ".join(DYNAMIC) + " | pooled D1vL1 + D2vL2 |")
    print("|---|" + "---|" * (len(DYNAMIC) + 1))
    for name, rule in RULES.items():
        res = encounter_rows(args.n, args.seed, h, DYNAMIC, factory_for(rule))
        pooled = (res["D1vL1"]["los_count"] + res["D2vL2"]["los_count"]) / (2 * args.n)
        cells = " | ".join(f"{100 * res[p]['los_rate']:.2f}%" for p in DYNAMIC)
        print(f"| {name} | {cells} | {100 * pooled:.2f}% |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
