"""BlueSky 1.1.1 pairwise Monte Carlo: ms per 300 s two-aircraft encounter (issue 5).

Runs in BlueSky's own venv (``benchmarks/bluesky_setup.sh``), never in hasim's; called
by ``benchmarks/encounters.py`` so that both simulators run on the same machine in the
same benchmark. Each encounter, as in ``../shared/baselines/bluesky/README.md``:
``RESET``; the settings (dt 1 s, C++ state-based CD with a 5 nm / 1000 ft zone and
300 s look-ahead, MVP resolution); an ownship by ``CRE`` (random heading, FL100-FL350,
250-450 kt CAS); an intruder by ``CRECONFS`` (random relative heading, CPA 0-4 nm,
LoS 90-150 s ahead, same level); then 300 steps of 1 s. Process start-up and the first
encounter (warm-up) are excluded from the timing.

Usage: python bluesky_pairwise.py N [SEED]   (env BS_WORKDIR: a work folder; RESO=OFF
turns the resolution off, to check that the encounters are conflicts)
Prints one line: ``RESULT n=... ms_per_encounter=... los_encounters=...``.
"""

import os
import sys
import time

import numpy as np

n = int(sys.argv[1])
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
wd = os.environ.get("BS_WORKDIR", "bsworkdir")
for sub in ("scenario", "output", "plugins", "cache"):
    os.makedirs(os.path.join(wd, sub), exist_ok=True)

import bluesky as bs  # noqa: E402

bs.init(mode="sim", detached=True, workdir=wd)
from bluesky import stack  # noqa: E402


def cmd(c: str) -> None:
    stack.stack(c)
    stack.process()


def encounter(rng: np.random.Generator) -> bool:
    """One encounter; True when the pair lost separation."""
    cmd("RESET")
    for c in ("DT 1.0", "CDMETHOD CSTATEBASED", "ZONER 5", "ZONEDH 1000", "DTLOOK 300"):
        cmd(c)
    cmd(f"RESO {os.environ.get('RESO', 'MVP')}")
    hdg = rng.uniform(0.0, 360.0)
    fl = int(rng.uniform(100, 350))
    cmd(f"CRE OWN B744 39.5 -105.0 {hdg:.1f} FL{fl} {rng.uniform(250, 450):.0f}")
    dpsi, cpa, tlos = rng.uniform(0.0, 360.0), rng.uniform(0.0, 4.0), rng.uniform(90, 150)
    cmd(f"CRECONFS INT B744 OWN {dpsi:.1f} {cpa:.2f} {tlos:.0f} 0 0 {rng.uniform(250, 450):.0f}")
    if bs.traf.ntraf != 2:
        raise SystemExit(f"expected 2 aircraft, got {bs.traf.ntraf}")
    for _ in range(300):
        bs.sim.step()
    return len(bs.traf.cd.lospairs_all) > 0


rng = np.random.default_rng(seed)
encounter(rng)  # warm-up (imports, first allocation)
t0 = time.perf_counter()
los = sum(encounter(rng) for _ in range(n))
wall = time.perf_counter() - t0
print(
    f"RESULT n={n} wall_s={wall:.2f} ms_per_encounter={1e3 * wall / n:.1f} "
    f"simt={bs.sim.simt:.0f} los_encounters={los}"
)
