"""One batched airspace engine call: wall time and where it goes (issue 13).

Simulates W seeds of the responsibility study's airspace run (shared mode, SAA1, trained
dynamic level-k pilots, kernels compiled) as W worlds of one engine call
(``simulate_airspace_batch``), after a short warm-up call that loads the kernels and the
policies, and prints the wall time; ``--profile`` runs the timed call under cProfile and
prints the cumulative time of the decision, the SAA, the dynamics and the metrics.
``--preset interaction`` uses the interaction preset (30 UAS looking 7 s ahead);
``--daa`` adds DO-365B alerting of the UAS and ``--uas N`` sets their number
(``--daa --uas 3``: the configuration of ``hasim paper``'s ``daa`` stage,
``examples/daa_study.toml``).

::

    .venv/bin/python benchmarks/airspace_batch.py [--preset interaction] [--daa] [--uas N]
        [--worlds 10] [--duration-s 3600] [--profile]
"""

from __future__ import annotations

import argparse
from typing import Any

from common import print_phases, profiled_call
from hasim.studies.airspace.batch import simulate_airspace_batch
from hasim.studies.airspace.run import parse_airspace_run

PHASES: dict[str, str] = {
    "decide": "stepper.py:.*\\(_decide\\)",
    "observe": "observation.py:.*\\(observe\\)",
    "saa": "stepper.py:.*\\(_saa\\)",
    "dynamics": "integrate.py:.*\\(step_dynamics\\)",
    "metrics": "metrics.py:.*\\(update\\)",
    "DO-365 monitor": "daa.py:.*\\(update\\)",
}
"""Phase -> the function (cProfile's ``file:line(name)``, a regex) whose cumulative time it is."""


def base_config(preset: str | None, duration_s: float) -> dict[str, Any]:
    cfg: dict[str, Any] = {
        "mode": "shared",
        "resolver": "fasano",
        "duration_s": duration_s,
        "kernels": "compiled",
        "pilots": "trained",
    }
    if preset == "interaction":
        cfg |= {
            "levels": {"horizon_nm": 10.0},
            "saa": {"lookahead_s": 7.0, "zone_horizontal_nm": 6.5, "zone_vertical_ft": 1800.0},
            "traffic": {"uas": {"count": 30}},
        }
    return cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", choices=["paper", "interaction"], default="interaction")
    ap.add_argument("--worlds", type=int, default=10)
    ap.add_argument("--duration-s", type=float, default=3600.0)
    ap.add_argument("--daa", action="store_true", help="DO-365B alerting of the UAS")
    ap.add_argument("--uas", type=int, default=None, help="number of UAS (default: the preset's)")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    data = base_config(args.preset, args.duration_s)
    if args.daa:
        data["daa"] = {"alerting": "DO_365B_no_SUM"}
    if args.uas is not None:
        data["traffic"] = {"uas": {"count": args.uas}}
    cfg = parse_airspace_run(data, "bench")
    warm = parse_airspace_run({**cfg.model_dump(), "duration_s": 20.0}, "warm")
    simulate_airspace_batch(warm, list(range(2)))
    seeds = list(range(args.worlds))
    _, wall, prof = profiled_call(lambda: simulate_airspace_batch(cfg, seeds), args.profile)
    sim_s = args.worlds * args.duration_s
    what = f"{args.preset} preset" + (" with DO-365" if args.daa else "")
    what += f", {args.uas} UAS" if args.uas is not None else ""
    print(
        f"{what}, {args.worlds} worlds x {args.duration_s:g} s: wall {wall:.2f} s"
        f" ({sim_s / wall:.0f} sim-s per wall-s){' under cProfile' if prof else ''}"
    )
    if prof is not None:
        print_phases(prof, wall, PHASES)


if __name__ == "__main__":
    main()
