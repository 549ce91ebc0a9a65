"""The greedy tables of the shipped policies: exactness margins and decision cost (issue 13).

For each shipped policy (:mod:`hasim.pilots.greedy_table`) this prints

* the time to build its table (101250 network rows, once per process);
* the spread of the network output over batch compositions of all 101250 rows (whole,
  permuted, chunks of 7, reversed, one row at a time on every 101st state): what a
  BLAS product's batch shape can change;
* the smallest lead of the best action over the second in any state (reward units)
  and the number of unsure states;

then, on the observations of 400 closed-loop encounters (level 1 at 10 nm), the cost of
``act_from_obs`` by the network (the reference path, ``greedy_lookup = False``) against
the table, side by side, and whether both gave the same actions.

::

    .venv/bin/python benchmarks/greedy_table.py
"""

from __future__ import annotations

import copy
import time
from typing import Any

import numpy as np

from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.greedy_table import N_STATES, all_action_inputs
from hasim.pilots.policy_store import SHIPPED_HORIZONS_NM, SHIPPED_LEVELS, load_policy
from hasim.pilots.training.env import encounter_batch
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.types import Int8Array


def _spread(p: Any, x: np.ndarray) -> float:
    z = p.q.value(x)
    perm = np.random.default_rng(0).permutation(N_STATES)
    zp = np.empty_like(z)
    zp[perm] = p.q.value(x[perm])
    zc = np.concatenate([p.q.value(x[a : a + 7]) for a in range(0, N_STATES, 7)])
    zr = p.q.value(x[::-1])[::-1]
    some = np.arange(0, N_STATES, 101)
    z1 = np.stack([p.q.value(x[i : i + 1])[0] for i in some])
    return max(
        float(np.abs(zp - z).max()),
        float(np.abs(zc - z).max()),
        float(np.abs(zr - z).max()),
        float(np.abs(z1 - z[some]).max()),
    )


def _observations() -> list[Any]:
    pol = load_policy(1, 10.0)
    seen: list[Any] = []

    class Grab:
        name, obs_params = pol.name, pol.obs_params

        def reset(self, state: Any) -> None:
            """No memory."""

        def decide(self, c: DecisionContext) -> Int8Array:
            seen.append(c.observation(self.obs_params))
            return pol.decide(c)

    enc = encounter_batch(400, np.random.default_rng(77), p_multi=0.3)
    pilots = PilotSet((Grab(),), np.zeros(enc.state.active.shape, np.int64))
    simulate(enc.state, enc.plan, SimParams(duration_s=240.0), pilots, np.random.default_rng(0))
    return seen


def main() -> None:
    x = all_action_inputs()
    print("| policy | build (ms) | output spread over batches | smallest lead (reward) | unsure |")
    print("|---|---|---|---|---|")
    for level in SHIPPED_LEVELS:
        for h in SHIPPED_HORIZONS_NM:
            p = load_policy(level, h)
            t0 = time.perf_counter()
            table = p.greedy_table()
            build = time.perf_counter() - t0
            print(
                f"| L{level} {h:g} nm | {1e3 * build:.1f} | {_spread(p, x):.2e} | "
                f"{table.margin.min():.2e} | {table.n_unsure} |"
            )
    obs = _observations()
    table_pol = load_policy(1, 10.0)
    ref = copy.copy(table_pol)
    ref.greedy_lookup = False
    same = all(np.array_equal(table_pol.act_from_obs(o), ref.act_from_obs(o)) for o in obs)
    times = {}
    for name, pol in (("network", ref), ("table", table_pol)):
        t0 = time.perf_counter()
        for o in obs:
            pol.act_from_obs(o)
        times[name] = (time.perf_counter() - t0) / len(obs)
    w, n = obs[0].status.shape
    print(
        f"\nact_from_obs on {len(obs)} decisions of {w} worlds x {n} aircraft: network "
        f"{1e6 * times['network']:.0f} us, table {1e6 * times['table']:.0f} us "
        f"(ratio {times['network'] / times['table']:.1f}x); same actions: {same}"
    )


if __name__ == "__main__":
    main()
