"""``hasim export``: a run's trajectories as a ``traffic``-library file (issue 16, item 5).

A run with a ``[frame]`` records its aircraft on the map (``lat_deg``, ``lon_deg``,
``alt_ft``; :data:`hasim.sim.recorder.GEO_SCHEMA`). :func:`export_traffic` writes those
rows in the layout of the ``traffic`` library (and of ``hasim import opensky``, which
reads it back): ``timestamp`` (UTC, the run's start plus ``t_s``), ``icao24`` and
``callsign`` (the aircraft id), ``latitude``, ``longitude``, ``altitude`` (ft),
``groundspeed`` (kt), ``track`` (true, deg: the grid heading of the velocity turned
through the meridian convergence), ``vertical_rate`` (ft/min), ``onground`` (false).
Only active aircraft of one world are written. Parquet or CSV by the file's suffix,
written atomically.
"""

from __future__ import annotations

import datetime as dt
import io
import json
from pathlib import Path

import numpy as np

from hasim.io import UserError
from hasim.io.atomic import atomic_write_bytes
from hasim.scenarios.traffic import true_heading_from_grid
from hasim.sim.recorder import FRAME_KEY
from hasim.units import mps_to_fpm, mps_to_kt

__all__ = ["TRAFFIC_EXPORT_COLUMNS", "export_traffic"]

TRAFFIC_EXPORT_COLUMNS: tuple[str, ...] = (
    "timestamp", "icao24", "callsign", "latitude", "longitude", "altitude", "groundspeed",
    "track", "vertical_rate", "onground",
)  # fmt: skip
"""The columns written, in order (the ``traffic`` library's names and units)."""


def export_traffic(
    run_dir: str | Path, out: str | Path, *, start_utc: dt.datetime, world: int = 0
) -> int:
    """Write ``run_dir/trajectories.parquet`` as a ``traffic``-layout file ``out``.

    Returns:
        The number of rows written.

    Raises:
        UserError: no trajectories, a run without a frame (no map position), an unknown
            world, a suffix other than .parquet/.pq/.csv; nothing is written then.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    path = Path(run_dir) / "trajectories.parquet"
    suffix = Path(out).suffix.lower()
    if suffix not in (".parquet", ".pq", ".csv"):
        raise UserError(f"--out {out}: give a .parquet or .csv file")
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise UserError(f"{path}: not a readable trajectories file ({str(exc)[:80]})") from None
    meta = table.schema.metadata or {}
    if "lat_deg" not in table.column_names or FRAME_KEY.encode() not in meta:
        raise UserError(
            f"{path}: the run has no [frame], so no position on the map; give the scenario "
            "a [frame] (lat0_deg, lon0_deg) and run it again"
        )
    lat0, lon0 = (float(v) for v in json.loads(meta[FRAME_KEY.encode()]))
    in_world = table["world"].to_numpy() == world
    if not np.any(in_world):
        raise UserError(f"--world {world}: {path} has no rows for that world")
    sel = in_world & table["active"].to_numpy(zero_copy_only=False)
    col = {n: table[n].to_numpy(zero_copy_only=False)[sel] for n in table.column_names}
    vx, vy, vz = col["vx_mps"], col["vy_mps"], col["vz_mps"]
    grid_track = np.arctan2(vx, vy)
    xy = np.column_stack([col["x_m"], col["y_m"]])
    track = true_heading_from_grid(xy, grid_track, lat0, lon0) if len(xy) else np.empty(0)
    start = start_utc if start_utc.tzinfo else start_utc.replace(tzinfo=dt.UTC)
    stamps = pa.array(
        [start + dt.timedelta(seconds=float(t)) for t in col["t_s"]], pa.timestamp("us", "UTC")
    )
    ids = pa.array(col["id"], pa.string())
    out_table = pa.table(
        {
            "timestamp": stamps,
            "icao24": ids,
            "callsign": ids,
            "latitude": pa.array(col["lat_deg"], pa.float64()),
            "longitude": pa.array(col["lon_deg"], pa.float64()),
            "altitude": pa.array(col["alt_ft"], pa.float64()),
            "groundspeed": pa.array(mps_to_kt(np.hypot(vx, vy)), pa.float64()),
            "track": pa.array(track, pa.float64()),
            "vertical_rate": pa.array(mps_to_fpm(vz), pa.float64()),
            "onground": pa.array(np.zeros(len(ids), bool), pa.bool_()),
        }
    )
    buf = io.BytesIO()
    if suffix == ".csv":
        pacsv.write_csv(out_table, buf)
    else:
        pq.write_table(out_table, buf)
    atomic_write_bytes(out, buf.getvalue())
    return int(out_table.num_rows)
