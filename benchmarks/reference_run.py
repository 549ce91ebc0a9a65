"""The reference run of a batch of airspace worlds: wall time and where it goes (issue 13).

Every airspace run of a study finds its manned-UAS encounters on a reference run of
its traffic (every manned aircraft level-0, nobody resolving;
:func:`hasim.studies.airspace.interaction.encounter_tracker`). This flies the
reference of W seeds of the interaction preset (30 UAS) as one batch, without the
memo, after a short warm-up that loads the kernels, and prints the wall time;
``--profile`` prints the cumulative time of the flight, the scan, the reference
tracks and their simplification, and the run's metrics (none since the reference runs
keep none) under cProfile.

::

    .venv/bin/python benchmarks/reference_run.py [--worlds 10] [--duration-s 3600] [--profile]
"""

from __future__ import annotations

import argparse

from airspace_batch import base_config
from common import print_phases, profiled_call
from hasim.scenarios.build import build_batch
from hasim.studies.airspace.interaction import encounter_tracker
from hasim.studies.airspace.run import expand, parse_airspace_run

PHASES: dict[str, str] = {
    "flight (scan incl.)": "stepper.py:.*\\(step\\)",
    "scan": "reference.py:.*\\(record\\)",
    "tracks": "reference.py:.*\\(world_reference\\)",
    "simplification": "reference.py:.*\\(simplify\\)",
    "metrics": "metrics.py:.*\\(update\\)",
}
"""Phase -> the function (cProfile's ``file:line(name)``, a regex) whose cumulative time it is."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", type=int, default=10)
    ap.add_argument("--duration-s", type=float, default=3600.0)
    ap.add_argument("--seed0", type=int, default=1000, help="first seed (default 1000)")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    cfg = parse_airspace_run(base_config("interaction", args.duration_s), "bench")
    seeds = list(range(args.seed0, args.seed0 + args.worlds))
    built = build_batch([expand(cfg, s).scenario for s in seeds], own_durations=True)
    horizon = cfg.levels.horizon_nm
    warm = [60.0] * len(seeds)
    encounter_tracker(built.state, built.plan, built.params, horizon, warm, None, None)
    durations = [args.duration_s] * len(seeds)
    tracker, wall, prof = profiled_call(
        lambda: encounter_tracker(
            built.state, built.plan, built.params, horizon, durations, None, None
        ),
        args.profile,
    )
    n_enc = sum(len(tracker.world(w, ids)) for w, ids in enumerate(built.world_ids))
    print(
        f"reference of {args.worlds} worlds x {args.duration_s:g} s (interaction preset): "
        f"wall {wall:.2f} s, {n_enc} encounters{' under cProfile' if prof else ''}"
    )
    if prof is not None:
        print_phases(prof, wall, PHASES)


if __name__ == "__main__":
    main()
