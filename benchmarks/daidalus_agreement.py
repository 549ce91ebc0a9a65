"""hasim's DO-365 well clear and alerting against DAIDALUS v2.0.4 on H1, per quantity.

Reads ``../shared/oracles/daidalus`` (H1.daa, DaidalusqAlerting-no_sum.csv,
DO_365B_no_SUM.conf), projects the states as DAIDALUS does (tests/test_daidalus_oracle.py),
and prints, for each quantity of the CSV that hasim computes, the seconds that agree to
the printed precision (6 decimals: |difference| < 1e-6) and the largest difference
(docs/daa.md)::

    python benchmarks/daidalus_agreement.py [--oracle ../shared/oracles/daidalus]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from hasim.geometry.wellclear import horizontal_miss_distance, tau_mod, wcv_interval  # noqa: E402
from hasim.saa.alerting import alert_series  # noqa: E402
from hasim.saa.daidalus_conf import load_daidalus_conf  # noqa: E402
from hasim.units import NM  # noqa: E402
from test_daidalus_oracle import H1  # noqa: E402  (the projection DAIDALUS uses)
from test_wellclear import csv_column  # noqa: E402


def agree(ours: np.ndarray, gold: np.ndarray) -> tuple[int, float]:
    """(seconds within 1e-6, largest finite difference); inf/NaN must match exactly."""
    same_special = (np.isinf(ours) & np.isinf(gold)) | (np.isnan(ours) & np.isnan(gold))
    fin = np.isfinite(ours) & np.isfinite(gold)
    diff = np.zeros_like(ours)
    diff[fin] = np.abs(ours[fin] - gold[fin])
    ok = same_special | (fin & (diff < 1e-6))
    return int(ok.sum()), float(diff[fin].max(initial=0.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--oracle", type=Path, default=HERE.parents[1] / "shared/oracles/daidalus")
    args = ap.parse_args()
    h1 = H1(args.oracle)
    params = load_daidalus_conf(args.oracle / "DO_365B_no_SUM.conf")
    r, v = h1.relative()
    rows: list[tuple[str, np.ndarray, np.ndarray]] = []
    for k, lvl in enumerate(params.alerter.levels, start=1):
        t_in, t_out = wcv_interval(r, v, lvl.volume, params.lookahead_s)
        ttv = np.where(t_in < t_out, t_in, np.inf)
        name = f"Time to Volume of Alert({k})"
        rows.append((name, ttv, csv_column(args.oracle, name)))
    tm = tau_mod(r[:, :2], v[:, :2], params.alerter.levels[1].volume.dthr_m)
    name = "Projected TAUMOD (WCV*)"
    rows.append((name, np.where(tm < 0, np.nan, tm), csv_column(args.oracle, name)))
    hmd = horizontal_miss_distance(r[:, :2], v[:, :2], params.lookahead_s) / NM
    rows.append(("Projected HMD", hmd, csv_column(args.oracle, "Projected HMD")))
    level = alert_series(r[:, None], v[:, None], h1.t, params)[:, 0].astype(float)
    rows.append(("Alert Level", level, csv_column(args.oracle, "Alert Level")))
    print(f"H1, {h1.n} seconds, DO_365B_no_SUM.conf ({params.alerter.name})")
    for name, ours, gold in rows:
        n_ok, worst = agree(ours, gold)
        print(f"{name:30s} {n_ok:4d}/{h1.n} agree   largest difference {worst:.3g}")


if __name__ == "__main__":
    main()
