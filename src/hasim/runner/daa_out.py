"""A run's DO-365 alerting outcome on disk: ``daa.parquet`` and the summary's ``daa`` block.

``daa.parquet``: one row per (instant, ownship, intruder) within the logging range, the
columns of :data:`hasim.saa.daa.LOG_COLUMNS` with ids for the slots and lengths in the
units of their names (SI; the DAIDALUS alerting table, docs/daa.md). The summary block,
per DAA ownship: the most severe alert, the seconds at each level, the first time of
each level, the loss of DAA well clear (LoWC: inside the corrective level's volume of
some intruder) in seconds and events with its first time and its severity (the smallest
horizontal and vertical separation while in it, m; None without LoWC), and the alert lead time (the
first LoWC minus the first corrective alert; None when either never happened).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from hasim.io.atomic import atomic_write_bytes
from hasim.saa.daa import DaaMonitor
from hasim.saa.daa_bands import BandsLog

__all__ = ["daa_summary", "write_bands_table", "write_daa_table"]


def _t(x: float) -> float | None:
    return None if math.isnan(x) else round(float(x), 6)


def _finite(x: float) -> float | None:
    return round(float(x), 6) if math.isfinite(x) else None


def daa_summary(mon: DaaMonitor, ids: Sequence[str], world: int = 0) -> dict[str, Any]:
    """The ``daa`` block of ``summary.json`` for one world."""
    levels = mon.params.alerting.alerter.levels
    owners = []
    for i in np.flatnonzero(mon.own[world]):
        first = [_t(mon.first_at[world, i, k]) for k in range(len(levels))]
        lowc_first = _t(mon.first_lowc[world, i])
        corrective = first[min(1, len(first) - 1)]
        lead = None
        if lowc_first is not None and corrective is not None:
            lead = round(lowc_first - corrective, 6)
        reached = [k + 1 for k, f in enumerate(first) if f is not None]
        seconds = mon.seconds_at[world, i]
        owners.append(
            {
                "id": ids[int(i)],
                "max_alert": max(reached, default=0),
                "seconds_at_level": {str(k): round(float(x), 6) for k, x in enumerate(seconds)},
                "first_alert_s": {str(k + 1): first[k] for k in range(len(levels))},
                "lowc_s": round(float(mon.lowc_s[world, i]), 6),
                "lowc_events": int(mon.lowc_events[world, i]),
                "first_lowc_s": lowc_first,
                "lowc_min_horizontal_m": _finite(mon.lowc_min_h[world, i]),
                "lowc_min_vertical_m": _finite(mon.lowc_min_v[world, i]),
                "alert_lead_s": lead,
            }
        )
    return {
        "alerting": mon.params.preset,
        "alerter": mon.params.alerting.alerter.name,
        "projection": mon.params.projection,
        "ownships": owners,
    }


def write_daa_table(mon: DaaMonitor, ids: Sequence[str], path: Path) -> None:
    """``daa.parquet`` (atomically): the monitor's rows with the slots as ids."""
    tab = mon.table()
    names = np.asarray(list(ids), dtype=object)
    cols: dict[str, Any] = {}
    for name, values in tab.items():
        if name in ("ownship", "intruder"):
            cols[name] = pa.array(names[values.astype(np.int64)].tolist(), pa.string())
        elif name in ("world", "alert_level", "raw_alert_level"):
            cols[name] = pa.array(values.astype(np.int32))
        elif name == "lowc":
            cols[name] = pa.array(values.astype(bool))
        else:
            cols[name] = pa.array(values.astype(np.float64))
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(cols), sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes())


def write_bands_table(log: BandsLog, ids: Sequence[str], path: Path) -> None:
    """``daa_bands.parquet`` (atomically): the bands rows (:data:`hasim.saa.daa_bands.
    BANDS_COLUMNS`) with the ownship slots as ids."""
    tab = log.table()
    cols: dict[str, Any] = {}
    for name, values in tab.items():
        if name == "ownship":
            cols[name] = pa.array([ids[int(k)] for k in values], pa.string())
        elif name == "world":
            cols[name] = pa.array(values, pa.int32())
        elif name in ("family", "unit", "region", "current_region", "preferred"):
            cols[name] = pa.array(values, pa.string())
        else:
            cols[name] = pa.array(values, pa.float64())
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(cols), sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes())
