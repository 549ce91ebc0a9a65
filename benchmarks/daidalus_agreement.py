"""hasim's DO-365 well clear, alerting and bands against DAIDALUS v2.0.4 on H1, per quantity.

Reads ``../shared/oracles/daidalus`` (H1.daa, DaidalusqAlerting-no_sum.csv,
DaidalusBatch-no_sum.out, DO_365B_no_SUM.conf), projects the states as DAIDALUS does
(tests/test_daidalus_oracle.py), and prints, for each quantity of the CSV that hasim
computes, the seconds that agree to the printed precision (6 decimals: |difference| <
1e-6) and the largest difference; then, per band family of the batch output, the seconds
whose band pieces (edges to 1e-5 and regions), resolutions, current region and preferred
side agree, and the seconds that differ (docs/daa.md)::

    python benchmarks/daidalus_agreement.py [--oracle ../shared/oracles/daidalus]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from daidalus_batch import FAMILIES, read_batch, same_pieces, same_value  # noqa: E402
from hasim.geometry.wellclear import horizontal_miss_distance, tau_mod, wcv_interval  # noqa: E402
from hasim.saa.alerting import alert_series  # noqa: E402
from hasim.saa.bands import DO_365B_BANDS  # noqa: E402
from hasim.saa.bands_filter import BandsTracker  # noqa: E402
from hasim.saa.bands_regions import REGIONS  # noqa: E402
from hasim.saa.daa_bands import FAMILY_UNITS  # noqa: E402
from hasim.saa.daidalus_conf import load_daidalus_conf  # noqa: E402
from hasim.units import NM  # noqa: E402
from test_daidalus_oracle import H1, daidalus_state  # noqa: E402  (DAIDALUS's projection)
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
    bands(args.oracle, h1, level.astype(np.int64))


def bands(oracle: Path, h1: H1, alerts: np.ndarray) -> None:
    """Band pieces, resolutions, current region and preferred side per family."""
    gold = read_batch(oracle / "DaidalusBatch-no_sum.out")
    r, v = h1.relative()
    _, vo = daidalus_state(h1.lat0, h1.lon0, *h1.args[0])
    vo3 = np.concatenate([vo, np.zeros((h1.n, 1))], 1)
    tracker = BandsTracker(load_daidalus_conf(oracle / "DO_365B_no_SUM.conf"), DO_365B_BANDS)
    ok: dict[str, dict[str, list[int]]] = {f: {} for f in FAMILIES}
    for n in range(h1.n):
        last = alerts[n - 1 : n] if n else None
        out = tracker.step(float(h1.t[n]), vo3[n], r[n][None], (vo3[n] + v[n])[None], last)
        for f, b in out.items():
            k = FAMILY_UNITS[f][1]
            g = gold[n][f]
            pieces = [(lo * k, hi * k, REGIONS[o]) for lo, hi, o in b.colors]
            circ = f == "hdir"
            checks = {
                "band regions": same_pieces(pieces, g.pieces),
                "resolutions": same_value(b.low * k, g.low, circ)
                and same_value(b.up * k, g.up, circ),
                "current region": REGIONS[b.current] == g.current,
                "preferred side": b.up_preferred == g.up_preferred,
            }
            for name, good in checks.items():
                ok[f].setdefault(name, [])
                if not good:
                    ok[f][name].append(n)
    for f, per in ok.items():
        for name, bad in per.items():
            where = f"   differ at {bad}" if bad else ""
            print(f"{f:4s} {name:26s} {h1.n - len(bad):4d}/{h1.n} agree{where}")


if __name__ == "__main__":
    main()
