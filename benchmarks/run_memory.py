"""Peak memory of a run against its length: `python benchmarks/run_memory.py [--steps 5000 50000]`.

Each length runs in a fresh process: a two-aircraft scenario (a UAS and a manned
aircraft on 2000 nm legs) through ``hasim.runner.rundir.run_scenario`` with its
trajectories recorded every step, the case where the per-snapshot buffer of the
recorder dominated (issue 15, item 4). Prints the peak RSS (``ru_maxrss``) per length:
a bounded run's figure stops growing once the recorder's row-group buffer is full
(200000 rows).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_CHILD = """
import resource, sys
from pathlib import Path
from hasim.runner.rundir import run_scenario
run_scenario(Path(sys.argv[1]), Path(sys.argv[2]))
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""

_SCENARIO = """name = "memory"
[sim]
duration_s = {steps}.0
[[aircraft]]
id = "uas1"
kind = "uas"
x_nm = -5.0
y_nm = 0.0
alt_ft = 20000.0
waypoints = [{{ x_nm = 2000.0, y_nm = 0.0, alt_ft = 20000.0 }}]
[[aircraft]]
id = "manned1"
kind = "manned"
x_nm = 5.0
y_nm = 0.0
alt_ft = 20000.0
speed_kt = 300.0
destination = {{ x_nm = -2000.0, y_nm = 10.0, alt_ft = 20000.0 }}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, nargs="+", default=[5000, 50000])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for steps in args.steps:
            scen = Path(tmp) / f"s{steps}.toml"
            scen.write_text(_SCENARIO.format(steps=steps), encoding="utf-8")
            t0 = time.perf_counter()
            out = subprocess.run(
                [sys.executable, "-c", _CHILD, str(scen), str(Path(tmp) / f"o{steps}")],
                check=True, capture_output=True, text=True,
            )  # fmt: skip
            rss = float(out.stdout.strip().splitlines()[-1])
            wall = time.perf_counter() - t0
            print(
                f"{steps:>8} steps, trajectories every step: peak RSS {rss:7.1f} MiB, {wall:.1f} s"
            )


if __name__ == "__main__":
    main()
