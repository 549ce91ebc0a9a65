"""Shared pieces of the hasim benchmarks: seeded traffic, its CSV, and the BlueSky baseline.

The traffic follows ``../shared/baselines/bluesky/bench_sim.py`` draw for draw: N aircraft
uniform in a 600 x 300 km box (lat/lon) around 39.5N 105W, altitude U[10000, 45000] ft, true
airspeed U[150, 550] kt, heading U[0, 360) deg, level flight. It is written to a CSV with the
columns ``id, lat, lon, alt_ft, trk_deg, tas_kt`` that bench_sim.py reads through
``TRAFFIC_CSV``, and read back from that file for hasim, so both simulators fly the same
aircraft (floats are written with ``repr``, which round-trips exactly).

This module is benchmark tooling, not part of the package; it is the only place that calls
BlueSky (always in its own venv, through a subprocess).
"""

from __future__ import annotations

import argparse
import cProfile
import csv
import math
import os
import pstats
import re
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from hasim.types import FloatArray

T = TypeVar("T")

__all__ = [
    "BOX_LAT0_DEG",
    "BOX_LON0_DEG",
    "DEV_SEED",
    "BlueSkyRun",
    "Traffic",
    "default_bench_sim_path",
    "encounter_args",
    "encounter_rows",
    "generate_traffic",
    "median",
    "print_phases",
    "profiled_call",
    "read_traffic_csv",
    "run_bluesky",
    "write_traffic_csv",
]

BOX_LAT0_DEG: float = 39.5
"""Latitude of the box centre (bench_sim.py), deg."""
BOX_LON0_DEG: float = -105.0
"""Longitude of the box centre (bench_sim.py), deg."""
_HALF_NS_KM: float = 150.0
"""Half the north-south extent of the base box, km (300 km box)."""
_HALF_EW_KM: float = 300.0
"""Half the east-west extent of the base box, km (600 km box)."""
_KM_PER_DEG_LAT: float = 111.2
"""bench_sim.py's km per degree of latitude (kept so the draws match it exactly)."""
_KM_PER_DEG_LON_EQ: float = 111.32
"""bench_sim.py's km per degree of longitude at the equator."""


@dataclass(frozen=True)
class Traffic:
    """One traffic set, in the units of the CSV (deg, ft, kt).

    Attributes:
        ids: aircraft ids.
        lat_deg, lon_deg: (N,) position, deg.
        alt_ft: (N,) altitude, ft.
        trk_deg: (N,) track = heading (no wind), deg from north towards east.
        tas_kt: (N,) true airspeed, kt.
        box_scale: linear factor applied to the 600 x 300 km box (1 = the base box).
    """

    ids: tuple[str, ...]
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_ft: FloatArray
    trk_deg: FloatArray
    tas_kt: FloatArray
    box_scale: float = 1.0

    @property
    def n(self) -> int:
        """Number of aircraft."""
        return len(self.ids)


def generate_traffic(n: int, seed: int, box_scale: float = 1.0) -> Traffic:
    """Seeded random level traffic drawn exactly as bench_sim.py draws it.

    With ``box_scale == 1`` the draws equal bench_sim.py's own for the same (n, seed).

    Args:
        n: number of aircraft.
        seed: seed of ``numpy.random.default_rng``.
        box_scale: linear scale of the box (area grows as its square); 1 is 600 x 300 km.

    Returns:
        The traffic, in deg / ft / kt.
    """
    rng = np.random.default_rng(seed)
    dlat = box_scale * _HALF_NS_KM / _KM_PER_DEG_LAT
    dlon = box_scale * _HALF_EW_KM / (_KM_PER_DEG_LON_EQ * math.cos(math.radians(BOX_LAT0_DEG)))
    lat = BOX_LAT0_DEG + rng.uniform(-dlat, dlat, n)
    lon = BOX_LON0_DEG + rng.uniform(-dlon, dlon, n)
    alt = rng.uniform(10000.0, 45000.0, n)
    hdg = rng.uniform(0.0, 360.0, n)
    tas = rng.uniform(150.0, 550.0, n)
    ids = tuple(f"AC{i:04d}" for i in range(n))
    return Traffic(ids, lat, lon, alt, hdg, tas, box_scale)


def write_traffic_csv(traffic: Traffic, path: Path) -> None:
    """Write the traffic as ``id, lat, lon, alt_ft, trk_deg, tas_kt`` (exact float repr)."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "lat", "lon", "alt_ft", "trk_deg", "tas_kt"])
        for i, ident in enumerate(traffic.ids):
            w.writerow(
                [
                    ident,
                    repr(float(traffic.lat_deg[i])),
                    repr(float(traffic.lon_deg[i])),
                    repr(float(traffic.alt_ft[i])),
                    repr(float(traffic.trk_deg[i])),
                    repr(float(traffic.tas_kt[i])),
                ]
            )


def read_traffic_csv(path: Path, box_scale: float = 1.0) -> Traffic:
    """Read a traffic CSV written by :func:`write_traffic_csv` (or any with those columns)."""
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))

    def col(name: str) -> FloatArray:
        return np.array([float(r[name]) for r in rows], dtype=np.float64)

    return Traffic(
        tuple(r["id"] for r in rows),
        col("lat"),
        col("lon"),
        col("alt_ft"),
        col("trk_deg"),
        col("tas_kt"),
        box_scale,
    )


def default_bench_sim_path() -> Path:
    """``../shared/baselines/bluesky/bench_sim.py`` relative to the repository root."""
    return Path(__file__).resolve().parents[1].parent / "shared/baselines/bluesky/bench_sim.py"


@dataclass(frozen=True)
class BlueSkyRun:
    """Outcome of one bench_sim.py run.

    Attributes:
        ok: True when a RESULT line was printed.
        sim_s_per_wall_s: simulated seconds per wall second of the stepping (start-up excluded).
        fields: every ``key=value`` of the RESULT and CHECK lines.
        wall_total_s: wall time of the whole subprocess, start-up included, s.
        note: why it failed (timeout, exit code), empty when ok.
    """

    ok: bool
    sim_s_per_wall_s: float
    fields: dict[str, str]
    wall_total_s: float
    note: str = ""


_KV = re.compile(r"(\w+)=(\([^)]*\)|\S+)")


def run_bluesky(
    python: Path,
    bench_sim: Path,
    traffic_csv: Path,
    n: int,
    span_s: float,
    seed: int,
    timeout_s: float,
    dt_s: float = 1.0,
) -> BlueSkyRun:
    """Run bench_sim.py (CSTATEBASED + MVP, NOCEIL=1) on the traffic CSV in BlueSky's venv.

    Args:
        python: BlueSky venv's interpreter.
        bench_sim: path of bench_sim.py.
        traffic_csv: the traffic (TRAFFIC_CSV).
        n: number of aircraft (bench_sim.py takes it from the CSV; passed for the record).
        span_s: timed simulated span, s (bench_sim.py adds a 10 s warm-up).
        seed: passed through (unused by bench_sim.py when TRAFFIC_CSV is set).
        timeout_s: wall-clock limit for the whole subprocess, s.
        dt_s: BlueSky's step, s.

    Returns:
        The parsed result.
    """
    with tempfile.TemporaryDirectory(prefix="bsworkdir-") as wd:
        env = dict(os.environ, TRAFFIC_CSV=str(traffic_csv), BS_WORKDIR=wd, NOCEIL="1")
        cmd = [str(python), str(bench_sim), str(dt_s), "CSTATEBASED", "MVP"]
        cmd += [str(span_s), str(n), str(seed)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(
                cmd, env=env, cwd=wd, capture_output=True, text=True, timeout=timeout_s, check=False
            )
        except subprocess.TimeoutExpired:
            wall = time.perf_counter() - t0
            return BlueSkyRun(False, math.nan, {}, wall, f"timed out after {timeout_s:.0f} s")
        wall = time.perf_counter() - t0
    fields: dict[str, str] = {}
    for line in proc.stdout.splitlines():
        if line.startswith(("RESULT", "CHECK")):
            fields.update(_KV.findall(line))
    if "sim_s_per_wall_s" not in fields:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
        return BlueSkyRun(False, math.nan, fields, wall, f"exit {proc.returncode}: {tail}")
    # simspan / wall carry more digits than the printed one-decimal rate.
    rate = float(fields["simspan"].rstrip("s")) / float(fields["wall"].rstrip("s"))
    return BlueSkyRun(True, rate, fields, wall)


def profiled_call(call: Callable[[], T], profile: bool) -> tuple[T, float, cProfile.Profile | None]:
    """``call()``, its wall time (s, ``time.perf_counter``) and, with ``profile``, the
    cProfile of it (for :func:`print_phases`)."""
    prof = cProfile.Profile() if profile else None
    t0 = time.perf_counter()
    if prof is not None:
        prof.enable()
    try:
        out = call()
    finally:
        if prof is not None:
            prof.disable()
    return out, time.perf_counter() - t0, prof


def print_phases(prof: cProfile.Profile, wall_s: float, phases: dict[str, str]) -> None:
    """Print each phase's cumulative time under ``prof`` and its share of ``wall_s``.

    A phase is a regular expression over ``file:line(function)`` of the profile's rows.
    """
    stats = pstats.Stats(prof)
    width = max(len(p) for p in phases)
    for phase, pattern in phases.items():
        rx = re.compile(pattern)
        rows = [
            v
            for k, v in stats.stats.items()  # type: ignore[attr-defined]
            if rx.search(f"{k[0]}:{k[1]}({k[2]})") is not None
        ]
        cum = sum(r[3] for r in rows)
        print(f"  {phase:{width}s} {cum:6.2f} s ({100 * cum / wall_s:4.1f}%)")


def median(values: Sequence[float]) -> float:
    """Median of the finite values (NaN when there is none)."""
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


DEV_SEED: int = 11
"""The development seed of the pilot benchmarks (never the one results are reported on)."""


def encounter_args(doc: str, argv: list[str] | None) -> argparse.Namespace:
    """``--n`` (2000), ``--seed`` (:data:`DEV_SEED`), ``--horizon-nm`` (10) of the
    single-encounter benchmarks; the first line of ``doc`` is the description."""
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="random encounters")
    ap.add_argument("--seed", type=int, default=DEV_SEED, help="encounter seed")
    ap.add_argument("--horizon-nm", type=float, default=10.0, help="distance horizon, nm")
    return ap.parse_args(argv)


def encounter_rows(
    n: int, seed: int, horizon_nm: float, pairings: Sequence[str], factory: Any = None
) -> dict[str, Any]:
    """The encounter study's summary rows (pairing -> figures) at one horizon.

    ``factory`` maps a pilot spec to a policy (default: the registry's shipped ones).
    """
    from hasim.studies.encounters.study import EncounterStudyConfig, run_encounter_study
    from hasim.studies.encounters.summary import study_summary

    cfg = EncounterStudyConfig(n=n, horizons_nm=(horizon_nm,), pairings=tuple(pairings),
                               seed=seed)  # fmt: skip
    rows: dict[str, Any] = study_summary(run_encounter_study(cfg, factory))["results"][
        f"{horizon_nm:g}"
    ]
    return rows
