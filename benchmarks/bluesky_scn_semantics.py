"""How BlueSky 1.1.1 reads .scn commands, to set hasim's importer against it.

Run with BlueSky's own venv (never hasim's; see benchmarks/bluesky_setup.sh):

    BS_WORKDIR=$(mktemp -d) /path/to/bsvenv/bin/python benchmarks/bluesky_scn_semantics.py

Feeds BlueSky's stack the lines of ``LINES`` (the cases of issue 16: a lower-case id,
VS alone, ALT with a rate, VS then ALT without one), steps 600 s and prints each
aircraft's id, altitude (ft) and vertical speed (ft/min) at 0, 60, 300 and 600 s.
"""

from __future__ import annotations

import os

LINES = [  # the cases of tests/test_scn.py (SEMANTICS)
    "CRE klm102,A320,46.5,8.0,90,FL180,250",
    "CRE AFR7,A320,46.6,8.2,90,FL300,250",
    "VS AFR7,-1500",
    "CRE EZY1,A320,46.4,8.4,90,FL180,250",
    "ALT EZY1,FL200",
    "CRE BAW9,A320,46.3,8.6,90,FL300,250",
    "VS BAW9,-1000",
    "ALT BAW9,FL250",
    "CRE DLH4,A320,46.2,8.8,90,FL300,250",
    "VS DLH4,1000",
    "ALT DLH4,FL250",
]


def main() -> None:
    import bluesky as bs
    from bluesky import stack

    wd = os.environ.get("BS_WORKDIR", "bsworkdir")
    for sub in ("scenario", "output", "plugins", "cache"):
        os.makedirs(os.path.join(wd, sub), exist_ok=True)
    bs.init(mode="sim", detached=True, workdir=wd)
    stack.stack("DT 1.0")
    stack.process()
    for line in LINES:
        stack.stack(line)
        stack.process()
    ft, fpm = 0.3048, 0.3048 / 60.0
    for t_end in (0.0, 60.0, 300.0, 600.0):
        while bs.sim.simt < t_end - 1e-9:
            bs.sim.step()
        for k, ident in enumerate(bs.traf.id):
            print(
                f"t {bs.sim.simt:5.0f} s  {ident:8s} alt {bs.traf.alt[k] / ft:8.0f} ft  "
                f"vs {bs.traf.vs[k] / fpm:7.0f} ft/min"
            )


if __name__ == "__main__":
    main()
