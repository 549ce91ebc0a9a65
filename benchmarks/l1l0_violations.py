"""Where L1 vs L0's regular losses of separation come from (docs/pilots.md, "Known limitations").

Flies the shipped level-1 policy against level-0 on random encounters and labels each
with the per-pairing difficult oracle (only the level-1 pilot responds, from its own
first detection: docs/difficult.md). For the *regular* encounters that still lose
separation it prints

* the oracle's verdict: ``NO_LOS`` (flying straight would have kept separation: the
  pilot's manoeuvres caused the LoS) or ``ESCAPE`` (a conflict the search resolves);
* where the detection stood when LoS began: the conflict still predicted at the last
  decision before LoS, or already predicted clear (status 0 again) while the
  aircraft were still converging;
* for ``ESCAPE`` encounters, whether the policy's first action at detection is the
  oracle escape's first action;
* the median range at detection, time from detection to LoS, time in LoS and
  horizontal miss distance.

Used to decide what to try next for L1 vs L0 (issue 12): an input that remembers the
last detection only helps where detection is lost while the intruder is a threat.

::

    python benchmarks/l1l0_violations.py [--n 2000] [--seed 11] [--horizon-nm 10]
"""

from __future__ import annotations

import sys
from collections import Counter
from typing import Any

import numpy as np

from common import encounter_args
from hasim.pilots.actions import ACTION_NAMES
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.levelk import Level0Policy, obs_params_for
from hasim.pilots.registry import level_policy_for
from hasim.scenarios.encounters import generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.studies.encounters.difficult import ESCAPE, NO_LOS, SearchParams, label_difficult
from hasim.studies.encounters.study import RESPONDERS, study_duration_s
from hasim.units import NM


class StatusLog:
    """Wraps the level-1 policy: per decision, time, detection status and action of pilot 0."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.name = inner, inner.name
        self.t: list[float] = []
        self.status: list[np.ndarray] = []
        self.action: list[np.ndarray] = []
        self.range_m: list[np.ndarray] = []

    def reset(self, state: Any) -> None:
        self.inner.reset(state)

    def decide(self, ctx: DecisionContext) -> Any:
        act = self.inner.decide(ctx)
        obs = ctx.observation(self.inner.obs_params)
        self.t.append(float(ctx.state.t))
        self.status.append(obs.status[:, 0].copy())
        self.action.append(np.asarray(act[:, 0]).copy())
        d = ctx.state.pos[:, 1] - ctx.state.pos[:, 0]
        self.range_m.append(np.hypot(d[:, 0], d[:, 1]))
        return act


class LosTimes:
    """A recorder (every 1 s) keeping each world's first LoS time, s."""

    every_s = 1.0

    def __init__(self, w: int) -> None:
        self.first = np.full(w, np.inf)

    def record(self, state: Any, in_los: np.ndarray) -> None:
        now = in_los.any(axis=1) & np.isinf(self.first)
        self.first[now] = float(state.t)

    def close(self) -> None:
        pass


def main(argv: list[str] | None = None) -> int:
    args = encounter_args(__doc__, argv)
    h = args.horizon_nm
    enc = generate_encounters(args.n, np.random.default_rng(args.seed))
    duration = study_duration_s(enc)
    label = label_difficult(
        enc.state, enc.plan, h, search=SearchParams(t_end_s=enc.state.t + duration),
        responders=RESPONDERS["own"], own_detection=True,
    )  # fmt: skip
    l1 = StatusLog(level_policy_for(1, h))
    pilots = PilotSet((l1, Level0Policy(obs_params_for(h))), np.tile([[0, 1]], (args.n, 1)))
    state = enc.state.replace(level=np.tile(np.array([[1, 0]], np.int8), (args.n, 1)))
    rec = LosTimes(args.n)
    params = SimParams(duration_s=duration, saa_equipped="none", record_every_s=1.0)
    res = simulate(state, enc.plan, params, pilots, np.random.default_rng(0), recorder=rec)
    m = res.metrics
    los = m.los_events.sum(axis=1) > 0
    t = np.asarray(l1.t)
    status, action, rng_m = np.stack(l1.status), np.stack(l1.action), np.stack(l1.range_m)
    regular = ~label.difficult
    bad = np.nonzero(los & regular)[0]
    print(f"# L1 vs L0, {h:g} nm, {args.n} encounters (seed {args.seed})")
    print(f"LoS {los.sum()} ({100 * los.mean():.2f}%); difficult {label.difficult.sum()}; "
          f"regular with LoS {bad.size} ({100 * bad.size / args.n:.2f}% of all)")  # fmt: skip
    min_h = np.full(args.n, np.nan)
    min_h[m.pair_w] = m.pair_min_h_m
    groups: Counter[str] = Counter()
    first_match: Counter[str] = Counter()
    rng_det, lead, in_los = [], [], []
    for w in bad:
        before = t < rec.first[w]
        det = np.nonzero(before & (status[:, w] == 1))[0]
        verdict = {NO_LOS: "NO_LOS", ESCAPE: "ESCAPE"}.get(int(label.reason[w]), "other")
        if det.size == 0:
            where = "never detected before LoS"
        else:
            last = np.nonzero(before)[0][-1]
            where = "conflict still predicted" if status[last, w] == 1 else "predicted clear"
            d0 = det[0]
            rng_det.append(float(rng_m[d0, w]))
            lead.append(float(rec.first[w] - t[d0]))
            if verdict == "ESCAPE":
                mine, oracle = int(action[d0, w]), int(label.escape[w, 0, 0])
                name = f"{ACTION_NAMES[mine]} (oracle: {ACTION_NAMES[oracle]})"
                first_match["same first action" if mine == oracle else name] += 1
        in_los.append(float(m.time_in_los_s[w].sum()))
        groups[f"{verdict:6s} | {where}"] += 1
    print("\n| oracle | at LoS entry | encounters |\n|---|---|---|")
    for k, v in sorted(groups.items()):
        a, b = k.split(" | ")
        print(f"| {a.strip()} | {b} | {v} |")
    print("\nESCAPE encounters, the policy's first action at detection:")
    for k, v in first_match.most_common():
        print(f"  {v:4d}  {k}")
    if lead:
        print(f"\nmedian horizontal range at first detection {np.median(rng_det) / NM:.2f} nm; "
              f"median time from first detection to LoS {np.median(lead):.0f} s; "
              f"median time in LoS {np.median(in_los):.0f} s; "
              f"median horizontal miss {np.nanmedian(min_h[bad]) / NM:.2f} nm")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
