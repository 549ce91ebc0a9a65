"""Benchmark: the responsibility study's wall time against BlueSky's for the same simulated time.

Runs the responsibility study (paper IV-B: {manned, shared, uas} x {SAA1, SAA2, MVP} x
seeds, 191 aircraft, trained pilots, through the study runner with ``--n-jobs``
workers) into a temporary directory once per kernel path (``--kernels``) and per
batch size (``--batch``: worlds per engine call, ``auto`` the runner's choice), and counts
the simulated seconds of its runs. BlueSky cannot fly our pilots, so its figure is the
time its CD&R engine needs for the same simulated seconds at N = 191: the
sim-s/wall-s of bench_sim.py (CSTATEBASED + MVP, 191 aircraft of the engine benchmark's
traffic, measured in the same run) divided into the study's simulated seconds. That
is the comparison of issue 13's "responsibility study >= 10x faster than BlueSky for the
same simulated time". The full study is ``--seeds 0-29`` (270 runs); the default is a
quarter-hour subset.

::

    .venv/bin/python benchmarks/study.py [--seeds 0-2] [--kernels compiled numpy]
        [--batch auto 1] [--n-jobs 2] [--preset interaction] [--no-bluesky]

``--preset`` runs the study on a shipped base config (``interaction``: 30 UAS, 218
aircraft; BlueSky's figure stays its rate at N = 191).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

from common import default_bench_sim_path, generate_traffic, run_bluesky, write_traffic_csv
from hasim.kernels import kernels_available
from hasim.runner.runs import canonical_json
from hasim.runner.sweep import parse_seeds
from hasim.studies.airspace.batch import simulation_config
from hasim.studies.airspace.run import expand, parse_airspace_run
from hasim.studies.responsibility.study import (
    DEFAULT_RESOLVERS,
    MODES,
    run_responsibility_study,
    study_base_config,
)


def simulated_seconds(base: dict[str, object], seeds: list[int]) -> float:
    """Total simulated time of the study's runs (each run's own auto duration), s."""
    total = 0.0
    for r in DEFAULT_RESOLVERS:
        for m in MODES:
            cfg = parse_airspace_run({**base, "mode": m, "resolver": r}, "study benchmark")
            total += sum(expand(cfg, s).scenario.sim.duration_s for s in seeds)
    return total


def main() -> None:
    """Run the benchmark and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="0-2", help="study seeds (0-29: the full study)")
    ap.add_argument(
        "--kernels",
        nargs="+",
        choices=("compiled", "numpy"),
        default=["compiled", "numpy"] if kernels_available() else ["numpy"],
    )
    ap.add_argument(
        "--batch",
        nargs="+",
        default=["auto", "1"],
        help="worlds per engine call, each measured: auto (the runner's choice) or a number",
    )
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--preset", help="a shipped base config, e.g. interaction (30 UAS)")
    ap.add_argument("--no-bluesky", action="store_true")
    ap.add_argument("--bluesky-python", type=Path, default=Path("/work/bsvenv/bin/python"))
    ap.add_argument("--bench-sim", type=Path, default=default_bench_sim_path())
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    base = study_base_config(None, preset=args.preset)
    sim_s = simulated_seconds(base, seeds)
    n_runs = len(seeds) * len(MODES) * len(DEFAULT_RESOLVERS)
    load = "/".join(f"{x:.1f}" for x in os.getloadavg())
    cpus = os.cpu_count()
    cfg = parse_airspace_run({**base, "mode": MODES[0], "resolver": DEFAULT_RESOLVERS[0]}, "b")
    n_aircraft = len(expand(cfg, seeds[0]).scenario.aircraft)
    cfgs = [
        parse_airspace_run({**base, "mode": m, "resolver": r}, "b")
        for m in MODES
        for r in DEFAULT_RESOLVERS
    ]
    cells = {canonical_json(simulation_config(c)) for c in cfgs}
    print(
        f"# responsibility study{f' (preset {args.preset})' if args.preset else ''}: {n_runs} "
        f"runs, seeds {args.seeds}, {sim_s:.0f} simulated s of {n_aircraft} aircraft; "
        f"n_jobs {args.n_jobs}; load avg {load} on {cpus} CPUs"
    )
    print(
        f"# batched, the study flies {len(cells) * len(seeds)} worlds for its {n_runs} runs "
        "(a seed's manned-mode runs are one world: nobody resolves there); the rates "
        "below count every run's simulated seconds"
    )
    walls: dict[tuple[str, str], float] = {}
    for k in args.kernels:
        for b in args.batch:
            batch = None if b == "auto" else int(b)
            with tempfile.TemporaryDirectory(prefix="hasim-study-bench-") as tmp:
                t0 = time.perf_counter()
                run_responsibility_study(
                    Path(tmp) / "study", seeds=seeds, base={**base, "kernels": k},
                    n_jobs=args.n_jobs, batch=batch,
                )  # fmt: skip
                walls[k, b] = time.perf_counter() - t0
            print(f"hasim   : {walls[k, b]:.1f} s wall (kernels {k}, batch {b}; "
                  f"{sim_s / walls[k, b]:.0f} simulated s per wall s over {args.n_jobs} "
                  "workers)", flush=True)  # fmt: skip
    bs_rate = math.nan
    if not args.no_bluesky:
        with tempfile.TemporaryDirectory(prefix="hasim-study-bench-bs-") as tmp:
            csv_path = Path(tmp) / "traffic_n191_seed42.csv"
            write_traffic_csv(generate_traffic(191, 42), csv_path)
            bs = run_bluesky(args.bluesky_python, args.bench_sim, csv_path, 191, 600.0, 42, 480.0)
        if bs.ok:
            bs_rate = bs.sim_s_per_wall_s
            print(f"BlueSky : {bs_rate:.1f} sim-s/wall-s at N = 191 (bench_sim.py, one process) "
                  f"-> {sim_s / bs_rate:.0f} s for the study's simulated time")  # fmt: skip
        else:
            print(f"BlueSky : failed ({bs.note})")
    head = (args.kernels[0], args.batch[0])
    if math.isfinite(bs_rate):
        ratio = (sim_s / bs_rate) / walls[head]
        verdict = "MET" if ratio >= 10 else "NOT met"
        per = ratio / args.n_jobs
        print(f"ratio   : {ratio:.1f}x (kernels {head[0]}, batch {head[1]}; aim >= 10x: "
              f"{verdict}); {per:.1f}x per hasim worker against BlueSky's one process")  # fmt: skip
    for (k, b), wall in walls.items():
        if (k, b) != head:
            print(f"  kernels {k}, batch {b}: {wall / walls[head]:.2f}x the wall time of "
                  f"kernels {head[0]}, batch {head[1]}")  # fmt: skip


if __name__ == "__main__":
    main()
