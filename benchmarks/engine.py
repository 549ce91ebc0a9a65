"""Benchmark: hasim's airspace engine against BlueSky on the same traffic (issue 2).

For each N (default 191, 2000, 20000) one seeded random traffic set is drawn exactly as
``../shared/baselines/bluesky/bench_sim.py`` draws it (a 600 x 300 km box around 39.5N 105W,
FL100-FL450, TAS 150-550 kt, random headings, level flight), written to a CSV and flown by

* hasim: one world (W = 1), every aircraft manned, level-0, and SAA-equipped with MVP
  (look-ahead 300 s, zone 5 nm / 1000 ft, dt 1 s), which mirrors BlueSky's CD&R
  (ZONER 5, ZONEDH 1000, DTLOOK 300, RESO MVP), timed with ``time.perf_counter`` after a
  10 s warm-up, median of ``--reps`` repetitions from the same warmed state;
* BlueSky 1.1.1 in its own venv: bench_sim.py with TRAFFIC_CSV, CSTATEBASED + MVP, NOCEIL=1
  (its own 10 s warm-up; start-up excluded from its figure), median of ``--bluesky-reps``.

``--kernels compiled numpy`` (the default when numba is installed) times hasim's compiled
and reference kernel paths side by side (:mod:`hasim.saa.compiled`); the first is the
headline figure, the others are printed below it with the speed-up and whether their LoS
counts agree.

Prints per N both figures in simulated seconds per wall second, their ratio, hasim's time
split, and a line against the issue's aims (>= 10x BlueSky at 191, >= 100x at 2000, real
time or better at 20000, cost close to linear in N).

Run from the repository root (see docs/benchmarks.md):
    /work/venv/bin/python benchmarks/engine.py --n 191 2000 20000
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Literal

import numpy as np

from common import (
    BOX_LAT0_DEG,
    BOX_LON0_DEG,
    BlueSkyRun,
    Traffic,
    default_bench_sim_path,
    generate_traffic,
    median,
    read_traffic_csv,
    run_bluesky,
    write_traffic_csv,
)
from hasim.dynamics.state import MANNED, AircraftState, FlightPlan, heading_pitch_to_velocity
from hasim.geometry.frames import latlon_to_local
from hasim.kernels import kernels_available
from hasim.pilots.base import PilotSet
from hasim.pilots.registry import get_pilot
from hasim.saa.base import SaaParams
from hasim.sim.engine import SimResult, simulate
from hasim.sim.params import SimParams
from hasim.units import deg_to_rad, ft_to_m, kt_to_mps, nm_to_m

Row = tuple[int, float, float, float, str]
"""(N, hasim sim-s/wall-s, BlueSky sim-s/wall-s, ratio, aim verdict)."""

DEFAULT_SPAN_S: dict[int, float] = {191: 600.0, 2000: 60.0, 20000: 10.0}
"""Timed simulated span per N when ``--span-s`` is not given, s (BlueSky's cost sets it)."""
FALLBACK_SPAN_S: float = 60.0
"""Span for an N not in :data:`DEFAULT_SPAN_S`, s."""
WARMUP_S: float = 10.0
"""Warm-up simulated before timing, s: bench_sim.py's, and hasim's default."""
AIM_RATIO: dict[int, float] = {191: 10.0, 2000: 100.0}
"""Issue 2: hasim at least this many times BlueSky's sim-s per wall-s."""
AIM_REALTIME_N: int = 20000
"""Issue 2: at this N hasim should run at least real time (>= 1 sim-s per wall-s)."""
DEST_HORIZON_S: float = 24 * 3600.0
"""Level-0 destinations lie this many seconds of flight ahead, so nobody arrives, s."""


def build_hasim_inputs(traffic: Traffic) -> tuple[AircraftState, FlightPlan]:
    """One world of level, manned, level-0 aircraft from the traffic (DESIGN 1-2).

    Horizontal positions are the azimuthal equidistant projection about the box centre;
    altitude is its own coordinate. Each destination lies straight ahead on the initial
    heading, far beyond the span, so level-0 pilots fly straight and level.

    Args:
        traffic: the traffic set (deg, ft, kt).

    Returns:
        The initial state (W = 1) and the flight plans.
    """
    n = traffic.n
    x, y = latlon_to_local(traffic.lat_deg, traffic.lon_deg, BOX_LAT0_DEG, BOX_LON0_DEG)
    trk = deg_to_rad(traffic.trk_deg)
    psi = np.arctan2(np.sin(trk), np.cos(trk))[None, :]  # wrapped to (-pi, pi]
    theta = np.zeros((1, n))
    speed = kt_to_mps(traffic.tas_kt)[None, :]
    pos = np.stack([np.asarray(x), np.asarray(y), ft_to_m(traffic.alt_ft)], axis=-1)[None]
    vel = heading_pitch_to_velocity(speed, psi, theta)
    state = AircraftState(
        t=0.0,
        pos=pos,
        vel=vel,
        speed=speed,
        psi=psi,
        theta=theta,
        psi_cmd=psi.copy(),
        theta_cmd=theta.copy(),
        vel_cmd=vel.copy(),
        kind=np.full((1, n), MANNED, dtype=np.int8),
        active=np.ones((1, n), dtype=np.bool_),
        wp_index=np.zeros((1, n), dtype=np.int64),
        level=np.zeros((1, n), dtype=np.int8),
    )
    dest = pos + vel * DEST_HORIZON_S
    plan = FlightPlan(
        start=pos.copy(), waypoints=dest[:, :, None, :], n_waypoints=np.ones((1, n), np.int64)
    )
    return state, plan


def sim_params(span_s: float, kernels: str = "numpy") -> SimParams:
    """MVP on every aircraft, BlueSky's CD zone and look-ahead, dt = 1 s."""
    saa = SaaParams(resolver="mvp", lookahead_s=300.0, r_h_m=nm_to_m(5.0), r_v_m=ft_to_m(1000.0))
    kind: Literal["numpy", "compiled"] = "compiled" if kernels == "compiled" else "numpy"
    return SimParams(duration_s=span_s, dt_s=1.0, saa_equipped="all", saa=saa, kernels=kind)


class HasimBench:
    """hasim on one traffic set: built and warmed up once, then timed repetitions.

    Every repetition starts from the same warmed state, so all do the same work.
    """

    def __init__(
        self,
        traffic: Traffic,
        span_s: float,
        seed: int,
        warmup_s: float = WARMUP_S,
        kernels: str = "numpy",
    ) -> None:
        state, plan = build_hasim_inputs(traffic)
        self.plan = plan
        self.pilots = PilotSet((get_pilot("level0"),), np.zeros((1, traffic.n), dtype=np.int64))
        self.seed = seed
        self.span_s = span_s
        self.kernels = kernels
        self.params = sim_params(span_s, kernels)
        t0 = time.perf_counter()  # the warm-up includes the kernels' first call (or compile)
        warm_params = sim_params(warmup_s, kernels)
        warm = simulate(state, plan, warm_params, self.pilots, np.random.default_rng(seed))
        self.warmup_wall_s = time.perf_counter() - t0
        self.warm_state = warm.final_state
        self.rates: list[float] = []
        self.walls_s: list[float] = []
        self.cpu_s: list[float] = []
        self.timings_s: list[dict[str, float]] = []
        self.los_events = 0

    def rep(self) -> None:
        """One timed run of ``span_s`` (wall clock by ``time.perf_counter``)."""
        rng = np.random.default_rng(self.seed)
        t0, c0 = time.perf_counter(), time.process_time()
        res: SimResult = simulate(self.warm_state, self.plan, self.params, self.pilots, rng)
        wall = time.perf_counter() - t0
        self.cpu_s.append(time.process_time() - c0)
        self.walls_s.append(wall)
        self.rates.append(self.span_s / wall)
        self.timings_s.append(dict(res.timings_s))
        self.los_events = int(res.metrics.los_events[0].sum())


def _profile(bench: HasimBench) -> None:
    """One cProfile'd repetition (cProfile inflates the many small calls)."""
    import cProfile
    import io
    import pstats

    prof = cProfile.Profile()
    rng = np.random.default_rng(bench.seed)
    prof.runcall(simulate, bench.warm_state, bench.plan, bench.params, bench.pilots, rng)
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("cumulative").print_stats(22)
    print(f"  profile ({bench.kernels}, one run under cProfile):")
    for line in out.getvalue().splitlines():
        if line.strip() and ("(" in line or "ncalls" in line):
            print("    " + line.strip())


def _fmt_rate(x: float) -> str:
    return "n/a" if not math.isfinite(x) else (f"{x:.1f}" if x >= 10 else f"{x:.3g}")


def _aim_line(n: int, hasim: float, bluesky: float, bs_bound: float) -> str:
    if n in AIM_RATIO:
        aim = AIM_RATIO[n]
        if math.isfinite(bluesky):
            ratio = hasim / bluesky
            verdict = "MET" if ratio >= aim else "NOT met"
            return f"aim >= {aim:.0f}x BlueSky: {verdict} ({ratio:.1f}x)"
        return f"aim >= {aim:.0f}x BlueSky: not measured (no BlueSky figure)"
    parts = []
    if n >= AIM_REALTIME_N:
        verdict = "MET" if hasim >= 1.0 else "NOT met"
        parts.append(f"aim real time (>= 1 sim-s/wall-s): {verdict} ({_fmt_rate(hasim)})")
    if not math.isfinite(bluesky) and math.isfinite(bs_bound):
        parts.append(f"ratio >= {hasim / bs_bound:.0f}x (BlueSky below {bs_bound:.3g})")
    return "; ".join(parts) or "no aim for this N"


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--n", type=int, nargs="+", default=[191, 2000, 20000], help="aircraft counts")
    p.add_argument(
        "--span-s",
        type=float,
        nargs="+",
        default=None,
        help="timed simulated span per N (one value for all, or one per --n); "
        "default 600 s at 191, 60 s at 2000, 10 s at 20000",
    )
    p.add_argument(
        "--warmup-s", type=float, default=WARMUP_S, help="hasim warm-up before timing, s"
    )
    p.add_argument("--seed", type=int, default=42, help="traffic and run seed")
    p.add_argument("--reps", type=int, default=3, help="hasim repetitions (median reported)")
    p.add_argument("--bluesky-reps", type=int, default=3, help="BlueSky repetitions (median)")
    p.add_argument("--no-bluesky", action="store_true", help="skip BlueSky")
    p.add_argument("--bluesky-python", type=Path, default=Path("/work/bsvenv/bin/python"))
    p.add_argument("--bench-sim", type=Path, default=default_bench_sim_path())
    p.add_argument(
        "--bluesky-timeout-s",
        type=float,
        default=480.0,
        help="wall-clock limit of one BlueSky run (start-up included)",
    )
    p.add_argument(
        "--scale-box",
        action="store_true",
        help="grow the box area in proportion to N (relative to --scale-ref-n) so the "
        "density stays that of the base 600 x 300 km box at --scale-ref-n aircraft",
    )
    p.add_argument("--scale-ref-n", type=int, default=191)
    p.add_argument("--traffic-dir", type=Path, default=None, help="keep the traffic CSVs here")
    p.add_argument(
        "--profile",
        action="store_true",
        help="after the timed runs, one cProfile'd run of the first kernel path per N "
        "(top 22 functions by cumulative time)",
    )
    p.add_argument(
        "--kernels",
        nargs="+",
        choices=("compiled", "numpy"),
        default=["compiled", "numpy"] if kernels_available() else ["numpy"],
        help="hasim kernel paths, timed side by side; the first one is the headline "
        "figure (default: compiled numpy when numba is installed, else numpy)",
    )
    return p.parse_args()


def _spans(ns: list[int], spans: list[float] | None) -> list[float]:
    if spans is None:
        return [DEFAULT_SPAN_S.get(n, FALLBACK_SPAN_S) for n in ns]
    if len(spans) == 1:
        return spans * len(ns)
    if len(spans) != len(ns):
        raise SystemExit("--span-s: give one value or one per --n")
    return spans


def _bluesky_note(runs: list[BlueSkyRun]) -> str:
    oks = [r for r in runs if r.ok]
    if not oks:
        return runs[-1].note if runs else "skipped"
    f = oks[-1].fields
    walls = ", ".join(r.fields.get("wall", "?") for r in oks)
    return (
        f"median of {len(oks)}; walls {walls}; unique LoS pairs "
        f"{f.get('total_los_unique', '?')}; CD {f.get('CDsel', '?')} CR {f.get('CRsel', '?')}"
    )


def _bench_one(args: argparse.Namespace, n: int, span: float, traffic_dir: Path) -> Row:
    """Draw, write and read back the traffic of one N; time both simulators, interleaved."""
    scale = math.sqrt(n / args.scale_ref_n) if args.scale_box and n > args.scale_ref_n else 1.0
    csv_path = traffic_dir / f"traffic_n{n}_seed{args.seed}.csv"
    write_traffic_csv(generate_traffic(n, args.seed, box_scale=scale), csv_path)
    traffic = read_traffic_csv(csv_path, box_scale=scale)
    w_km, h_km = 600.0 * scale, 300.0 * scale
    box = "scaled (constant density)" if scale != 1.0 else "fixed 600 x 300 km"
    load = "/".join(f"{x:.1f}" for x in os.getloadavg())
    print(
        f"\n=== N = {n}: box {box}: {w_km:.0f} x {h_km:.0f} km, density "
        f"{n / (w_km * h_km) * 1e4:.2f} aircraft / 10^4 km^2; span {span:g} s, seed "
        f"{args.seed}; load avg {load} on {os.cpu_count()} CPUs; traffic {csv_path}",
        flush=True,
    )
    benches = [HasimBench(traffic, span, args.seed, args.warmup_s, k) for k in args.kernels]
    hs = benches[0]
    bs_runs: list[BlueSkyRun] = []
    bs_reps = 0 if args.no_bluesky else args.bluesky_reps
    for k in range(max(args.reps, bs_reps)):  # interleaved: all see the same machine load
        if k < args.reps:
            for b in benches:
                b.rep()
        if k < bs_reps and all(r.ok for r in bs_runs):  # a timeout would only repeat
            bs_runs.append(
                run_bluesky(
                    args.bluesky_python,
                    args.bench_sim,
                    csv_path,
                    n,
                    span,
                    args.seed,
                    args.bluesky_timeout_s,
                )
            )
    h_rate = median(hs.rates)
    walls = ", ".join(f"{w:.2f}" for w in hs.walls_s)
    cpu_rate = span / median(hs.cpu_s)
    print(
        f"hasim   : {_fmt_rate(h_rate)} sim-s/wall-s (kernels {hs.kernels}; median of "
        f"{args.reps}; best {_fmt_rate(max(hs.rates))}; walls {walls} s; per CPU-s "
        f"{_fmt_rate(cpu_rate)}; warm-up {hs.warmup_wall_s:.2f} s; LoS events {hs.los_events})"
    )
    for b in benches[1:]:
        rate = median(b.rates)
        same = "same" if b.los_events == hs.los_events else "DIFFERENT"
        print(
            f"  {b.kernels:<6}: {_fmt_rate(rate)} sim-s/wall-s (median of {args.reps}; "
            f"{hs.kernels} is {h_rate / rate:.2f}x; LoS events {b.los_events}, {same}; "
            f"warm-up {b.warmup_wall_s:.2f} s)"
        )
    for b in benches:
        split = {k: median([t[k] for t in b.timings_s]) for k in b.timings_s[0]}
        total = sum(split.values())
        if total > 0:
            parts = (f"{k} {v:.3f} s ({100 * v / total:.0f}%)" for k, v in split.items())
            print(
                f"  split : {b.kernels}: " + ", ".join(parts) + f"  (median run, "
                f"{span / total:.3g} steps/s)"
            )
    if args.profile:
        _profile(hs)
    b_rate, bs_bound = math.nan, math.nan
    oks = [r for r in bs_runs if r.ok]
    if oks:
        b_rate = median([r.sim_s_per_wall_s for r in oks])
    elif bs_runs:
        # Not even span + warm-up simulated seconds within the limit (start-up included):
        # its stepping rate is below this bound.
        bs_bound = (span + WARMUP_S) / bs_runs[-1].wall_total_s
    if bs_reps:
        best = f"; best {_fmt_rate(max(r.sim_s_per_wall_s for r in oks))}" if oks else ""
        print(f"BlueSky : {_fmt_rate(b_rate)} sim-s/wall-s ({_bluesky_note(bs_runs)}{best})")
    ratio = h_rate / b_rate if math.isfinite(b_rate) else math.nan
    print(f"ratio   : {ratio:.1f}x" if math.isfinite(ratio) else "ratio   : n/a")
    if oks and len(oks) == len(bs_runs):  # repetition k of each ran one after the other
        pairs = [h / r.sim_s_per_wall_s for h, r in zip(hs.rates, oks, strict=False)]
        print(
            f"paired  : {median(pairs):.1f}x (median over repetitions of hasim's rate over "
            f"BlueSky's next run, which share the machine's state: "
            + ", ".join(f"{p:.1f}" for p in pairs)
            + ")"
        )
    aim = _aim_line(n, h_rate, b_rate, bs_bound)
    print(f"aim     : {aim}", flush=True)
    return n, h_rate, b_rate, ratio, aim


def main() -> None:
    """Run the benchmark and print the figures."""
    args = _parse()
    spans = _spans(args.n, args.span_s)
    with tempfile.TemporaryDirectory(prefix="hasim-bench-") as tmp:
        traffic_dir = args.traffic_dir or Path(tmp)
        traffic_dir.mkdir(parents=True, exist_ok=True)
        rows = [
            _bench_one(args, n, span, traffic_dir) for n, span in zip(args.n, spans, strict=True)
        ]
    print("\n| N | hasim sim-s/wall-s | BlueSky sim-s/wall-s | ratio | aim |")
    print("|---|---|---|---|---|")
    for n, h, b, r, aim in rows:
        rs = f"{r:.1f}x" if math.isfinite(r) else "n/a"
        print(f"| {n} | {_fmt_rate(h)} | {_fmt_rate(b)} | {rs} | {aim} |")
    for (n0, h0, *_), (n1, h1, *_) in itertools.pairwise(rows):
        if h0 > 0 and h1 > 0 and n1 != n0:
            k = math.log(h0 / h1) / math.log(n1 / n0)
            print(f"hasim cost per sim-s grows as N^{k:.2f} from N={n0} to N={n1}")


if __name__ == "__main__":
    main()
