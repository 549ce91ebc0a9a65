"""Benchmark: the single-encounter study (paper Fig. 5) in encounters per second (issue 5).

Runs :func:`hasim.studies.encounters.study.run_encounter_study` in this process
(``workers = 1``) for ``--n`` encounters (default 5000) per (horizon, pairing) and prints

* per horizon: the difficult labelling time (once per horizon, shared by its pairings);
* per (horizon, pairing): the batch's wall time, and "labelled": the batch plus its
  horizon's labelling, i.e. the issue's aim (5000 encounters of one horizon and pairing,
  difficult labelling included, in < 10 s), with encounters per second and ms per
  encounter;
* the whole study: encounters per second over every batch and label;
* against BlueSky, run in the same benchmark on the same machine after ours:
  ``benchmarks/bluesky_pairwise.py`` in BlueSky's venv (``--bluesky-python``;
  ``benchmarks/bluesky_setup.sh``) flies ``--bluesky-n`` pairwise encounters of 300 s
  (``RESET``, ``CRE``, ``CRECONFS``, C++ CD + MVP), and the ratio of ms per encounter
  is printed. The baseline README states 213 ms for that loop on this kind of machine
  (printed for reference). Our encounters last ``duration`` s (the latest CPA + 60 s,
  about 300 s for the default generator), so the comparison is per encounter of the
  same simulated length; BlueSky's encounters have no pilot model, ours fly trained
  NFQ policies (or the stand-in) and the oracle. ``--no-bluesky`` skips it.

``--stand-in`` replaces the trained policies by a rule (pitch away from a detected
intruder) when they are not shipped, so the engine's cost can be measured before
training finishes; the output says so.

Run from the repository root:
    /work/venv/bin/python benchmarks/encounters.py [--n 5000] [--horizons 5,7.5,10] \\
        [--pairings L1vL0,...] [--seed 0] [--stand-in] [--bluesky-n 100] [--no-bluesky]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import re
import subprocess
import tempfile
import time
from pathlib import Path

from hasim.pilots.base import PilotPolicy
from hasim.pilots.level0 import Level0
from hasim.pilots.registry import PilotSpec, PilotUnavailableError, get_pilot
from hasim.pilots.rules import VerticalRule
from hasim.studies.encounters.study import (
    DEFAULT_PAIRINGS,
    EncounterStudyConfig,
    PilotFactory,
    run_encounter_study,
)

BLUESKY_STATED_MS: float = 213.0
"""BlueSky 1.1.1 pairwise Monte Carlo, ms per 300 s encounter (baselines/bluesky/README.md)."""
BLUESKY_ENCOUNTER_S: float = 300.0
"""Simulated length of BlueSky's encounters, s."""
AIM_S: float = 10.0
"""Issue 5: one horizon and pairing of 5000 encounters, labelling included, in < 10 s."""


def _stand_in(spec: PilotSpec) -> PilotPolicy:
    if spec.name == "level0":
        return Level0()
    return VerticalRule(spec.horizon_nm or 10.0)


def run_bluesky_pairwise(python: Path, n: int, seed: int) -> float:
    """ms per encounter of ``benchmarks/bluesky_pairwise.py`` (nan if it cannot run)."""
    script = Path(__file__).with_name("bluesky_pairwise.py")
    if not python.is_file():
        print(f"BlueSky: no interpreter at {python} (benchmarks/bluesky_setup.sh)")
        return float("nan")
    with tempfile.TemporaryDirectory() as wd:
        env = {**os.environ, "BS_WORKDIR": wd}
        out = subprocess.run(
            [str(python), str(script), str(n), str(seed)],
            capture_output=True, text=True, env=env, cwd=wd, check=False,
        )  # fmt: skip
    m = re.search(r"ms_per_encounter=([0-9.]+).*los_encounters=(\d+)", out.stdout)
    if out.returncode != 0 or m is None:
        print(f"BlueSky failed: {(out.stderr or out.stdout).strip().splitlines()[-1:]}")
        return float("nan")
    print(f"BlueSky (measured now, {n} encounters, C++ CD + MVP): {m[1]} ms per "
          f"{BLUESKY_ENCOUNTER_S:g} s encounter, {m[2]} of {n} lost separation")  # fmt: skip
    return float(m[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--horizons", default="5,7.5,10")
    ap.add_argument("--pairings", default=",".join(DEFAULT_PAIRINGS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--stand-in", action="store_true", help="rule pilots if not shipped")
    ap.add_argument("--bluesky-n", type=int, default=100, help="BlueSky encounters")
    ap.add_argument("--no-bluesky", action="store_true", help="skip BlueSky")
    ap.add_argument("--bluesky-python", type=Path, default=Path("/work/bsvenv/bin/python"))
    a = ap.parse_args()
    horizons = tuple(float(h) for h in a.horizons.split(","))
    cfg = EncounterStudyConfig(
        n=a.n, horizons_nm=horizons, pairings=tuple(a.pairings.split(",")), seed=a.seed
    )
    factory: PilotFactory | None = None
    pilots = "trained policies (hasim.pilots.registry)"
    try:
        get_pilot("level1", horizon_nm=horizons[0])
    except PilotUnavailableError as exc:
        if not a.stand_in:
            msg = f"{exc}; rerun with --stand-in to time the engine with rule pilots"
            raise SystemExit(msg) from None
        factory, pilots = _stand_in, "STAND-IN rule pilots (trained policies not shipped)"
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"hasim encounter study: n = {cfg.n}, seed {cfg.seed}, pilots: {pilots}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {load[0]:.2f} before the run")  # fmt: skip
    t0 = time.perf_counter()
    res = run_encounter_study(cfg, factory)
    wall = time.perf_counter() - t0
    print(f"simulated duration per encounter: {res.duration_s:g} s; "
          f"generation {res.timings_s['generate'] * 1e3:.1f} ms")  # fmt: skip
    print()
    print(f"{'horizon':>8} {'pairing':>8} {'label s':>8} {'sim s':>7} {'labelled s':>11} "
          f"{'enc/s':>8} {'ms/enc':>7} {'aim <10 s':>9}")  # fmt: skip
    worst = 0.0
    for (h, p), out in res.cases.items():
        lab = res.timings_s[f"difficult_{h:g}"]
        tot = lab + out.wall_s
        worst = max(worst, tot)
        ok = "yes" if tot < AIM_S * cfg.n / 5000 else "NO"
        print(f"{h:>8g} {p:>8} {lab:>8.2f} {out.wall_s:>7.2f} {tot:>11.2f} "
              f"{cfg.n / tot:>8.0f} {1e3 * tot / cfg.n:>7.3f} {ok:>9}")  # fmt: skip
    n_enc = cfg.n * len(res.cases)
    ms = 1e3 * wall / n_enc
    print()
    print(f"whole study: {len(res.cases)} batches x {cfg.n} = {n_enc} encounters in "
          f"{wall:.1f} s (labelling included): {n_enc / wall:.0f} encounters/s, "
          f"{ms:.3f} ms per encounter")  # fmt: skip
    print(f"BlueSky stated (baselines/bluesky/README.md): {BLUESKY_STATED_MS:g} ms per "
          f"{BLUESKY_ENCOUNTER_S:g} s encounter")  # fmt: skip
    if not a.no_bluesky:
        bs_ms = run_bluesky_pairwise(a.bluesky_python, a.bluesky_n, a.seed)
        if math.isfinite(bs_ms):
            lengths = f"ours {res.duration_s:g} s long, BlueSky's {BLUESKY_ENCOUNTER_S:g} s"
            print(f"ratio: hasim {bs_ms / ms:.0f}x BlueSky per encounter ({lengths})")
    verdict = "met" if worst < AIM_S * cfg.n / 5000 else "NOT met"
    print(f"aim (one horizon and pairing, labelling included, < 10 s per 5000): {verdict}; "
          f"slowest {worst:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
