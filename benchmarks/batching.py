"""Benchmark: world batching, throughput and peak memory against the batch size W.

Each W runs in a fresh process: the airspace runs of seeds 0..W-1 (191 aircraft,
trained pilots, one mode and resolver) simulated as W worlds of one engine call
(:func:`hasim.studies.airspace.batch.simulate_airspace_batch`), against the same runs
one by one in the W = 1 line. It prints per W the wall time, the simulated seconds per
wall second, the speed-up over one-by-one, the peak RSS of the process and its growth
per added world: the figures behind ``hasim.runner.batching.AUTO_MAX_WORLDS`` and
``world_bytes_estimate`` (docs/benchmarks.md, "World batching").

::

    .venv/bin/python benchmarks/batching.py [--worlds 1 2 4 8 16] [--duration-s 1200]
        [--kernels compiled] [--mode shared] [--resolver mvp]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

from hasim.kernels import kernels_available


def child(w: int, duration_s: float, kernels: str, mode: str, resolver: str) -> None:
    """Simulate seeds 0..w-1 in one call; print wall time, simulated s and peak RSS (JSON)."""
    from hasim.studies.airspace.batch import simulate_airspace_batch
    from hasim.studies.airspace.run import parse_airspace_run, simulate_airspace

    cfg = parse_airspace_run(
        {"mode": mode, "resolver": resolver, "duration_s": duration_s, "kernels": kernels},
        "batching benchmark",
    )
    simulate_airspace(parse_airspace_run({**cfg.model_dump(), "duration_s": 10.0}), 0)  # warm
    t0 = time.perf_counter()
    if w == 1:
        simulate_airspace(cfg, 0)
    else:
        simulate_airspace_batch(cfg, list(range(w)))
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"w": w, "wall_s": wall, "sim_s": w * duration_s, "rss": rss}))


def main() -> None:
    """Run every W in its own process and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--duration-s", type=float, default=1200.0)
    ap.add_argument(
        "--kernels",
        choices=("compiled", "numpy"),
        default="compiled" if kernels_available() else "numpy",
    )
    ap.add_argument("--mode", default="shared")
    ap.add_argument("--resolver", default="mvp")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child, args.duration_s, args.kernels, args.mode, args.resolver)
        return
    worlds = sorted(set(args.worlds) | {1})
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    load = "/".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"# airspace runs of 191 aircraft, {args.duration_s:.0f} s each, mode {args.mode}, "
          f"resolver {args.resolver}, kernels {args.kernels}; one process per W; "
          f"load avg {load}")  # fmt: skip
    print("| W | wall (s) | sim-s/wall-s | speed-up | peak RSS (MiB) | RSS per added world (MiB) |")
    print("|---|---|---|---|---|---|")
    base: dict[str, float] = {}
    for w in worlds:
        cmd = [
            sys.executable, __file__, "--child", str(w), "--duration-s", str(args.duration_s),
            "--kernels", args.kernels, "--mode", args.mode, "--resolver", args.resolver,
        ]  # fmt: skip
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
        r = json.loads(out.strip().splitlines()[-1])
        rate = r["sim_s"] / r["wall_s"]
        if w == 1:
            base = {"rate": rate, "rss": r["rss"]}
        per = f"{(r['rss'] - base['rss']) / (w - 1) / 2**20:.1f}" if w > 1 else "-"
        print(f"| {w} | {r['wall_s']:.2f} | {rate:.0f} | {rate / base['rate']:.2f}x | "
              f"{r['rss'] / 2**20:.0f} | {per} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
