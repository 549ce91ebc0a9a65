"""Streams trajectories to Parquet at a chosen rate (DESIGN 10).

Rows are buffered and written as row groups, so a long run of a large airspace is
never held whole in memory; the buffer is one preallocated array per column (at most
``rows_per_group`` rows plus one snapshot), so its memory does not depend on how many
snapshots a run takes (one small Arrow batch per snapshot used to cost ~10 kB each,
which grew without bound for few aircraft; issue 15 item 4). The file is written
under a temporary name and renamed into place by :meth:`ParquetRecorder.close`, so a
crash never leaves a half-written ``trajectories.parquet`` behind.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from hasim.dynamics.state import AircraftState
from hasim.geometry.frames import local_to_latlon
from hasim.types import BoolArray
from hasim.units import m_to_ft

__all__ = ["FRAME_KEY", "GEO_SCHEMA", "SCHEMA", "FanOut", "ParquetRecorder", "Recorder"]

SCHEMA = pa.schema(
    [
        ("t_s", pa.float64()),
        ("world", pa.int32()),
        ("id", pa.string()),
        ("kind", pa.int8()),
        ("level", pa.int8()),
        ("x_m", pa.float64()),
        ("y_m", pa.float64()),
        ("z_m", pa.float64()),
        ("vx_mps", pa.float64()),
        ("vy_mps", pa.float64()),
        ("vz_mps", pa.float64()),
        ("heading_rad", pa.float64()),
        ("pitch_rad", pa.float64()),
        ("active", pa.bool_()),
        ("in_los", pa.bool_()),
    ]
)
"""Columns of ``trajectories.parquet`` (SI units, named with their unit)."""
GEO_FIELDS = [("lat_deg", pa.float64()), ("lon_deg", pa.float64()), ("alt_ft", pa.float64())]
"""Columns added when the run has a ``[frame]``: the position on the map (the inverse
of the frame's azimuthal equidistant projection, :func:`hasim.geometry.frames.
local_to_latlon`) and the altitude in feet, for overlays and ADS-B comparisons."""
GEO_SCHEMA = pa.schema([*SCHEMA, *(pa.field(n, t) for n, t in GEO_FIELDS)])
"""``trajectories.parquet`` of a run with a frame (its schema metadata :data:`FRAME_KEY`
holds the frame origin ``[lat0_deg, lon0_deg]`` as JSON)."""
FRAME_KEY = "hasim.frame"
"""Schema-metadata key of the frame origin in a geo ``trajectories.parquet``."""


class Recorder(Protocol):
    """Anything that can take snapshots of the state."""

    every_s: float

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Store one snapshot."""
        ...

    def close(self) -> None:
        """Finish writing."""
        ...


class ParquetRecorder:
    """Writes one row per aircraft slot per snapshot.

    Args:
        path: final file path.
        ids: aircraft ids of each slot (world-independent, length N).
        every_s: snapshot period, s.
        rows_per_group: rows buffered before a row group is flushed.
        frame_deg: the scenario's ``[frame]`` origin (lat0, lon0), deg: adds the
            :data:`GEO_FIELDS` columns (None: the :data:`SCHEMA` columns only).
        alert: add the ``alert_level`` column (int8, after ``in_los``): each DAA
            ownship's DO-365 alert level, -1 for the other aircraft (a run with ``[daa]``).
    """

    def __init__(
        self,
        path: Path,
        ids: Sequence[str],
        every_s: float,
        rows_per_group: int = 200_000,
        frame_deg: tuple[float, float] | None = None,
        alert: bool = False,
    ) -> None:
        self.path = Path(path)
        self.frame_deg = frame_deg
        self.alert = alert
        fields = [*SCHEMA, *([pa.field("alert_level", pa.int8())] if alert else [])]
        if frame_deg is None:
            self.schema = pa.schema(fields)
        else:
            geo = [pa.field(n, t) for n, t in GEO_FIELDS]
            meta = {FRAME_KEY: json.dumps(list(frame_deg))}
            self.schema = pa.schema([*fields, *geo]).with_metadata(meta)
        self.ids = np.asarray(list(ids), dtype=object)
        self.every_s = float(every_s)
        self.rows_per_group = rows_per_group
        self._tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        self._writer: pq.ParquetWriter | None = None
        self._cols: list[np.ndarray] | None = None  # one buffer per column of SCHEMA
        self._rows = 0

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Buffer one snapshot of every slot of every world."""
        w, n = state.n_worlds, state.n_aircraft
        flat = w * n
        cols = [
            np.full(flat, state.t),
            np.repeat(np.arange(w, dtype=np.int32), n),
            np.tile(self.ids[:n], w),
            state.kind.reshape(flat),
            state.level.reshape(flat),
            state.pos[..., 0].reshape(flat),
            state.pos[..., 1].reshape(flat),
            state.pos[..., 2].reshape(flat),
            state.vel[..., 0].reshape(flat),
            state.vel[..., 1].reshape(flat),
            state.vel[..., 2].reshape(flat),
            state.psi.reshape(flat),
            state.theta.reshape(flat),
            state.active.reshape(flat),
            in_los.reshape(flat),
        ]
        if self.alert:
            a = state.alert
            cols.append(np.full(flat, -1, np.int8) if a is None else a.reshape(flat))
        if self.frame_deg is not None:
            lat, lon = local_to_latlon(cols[5], cols[6], *self.frame_deg)
            cols += [np.asarray(lat, float), np.asarray(lon, float), m_to_ft(cols[7])]
        if self._cols is None or self._cols[0].shape[0] < self._rows + flat:
            self._grow(cols, self._rows + flat)
        assert self._cols is not None
        for buf, c in zip(self._cols, cols, strict=True):
            buf[self._rows : self._rows + flat] = c
        self._rows += flat
        if self._rows >= self.rows_per_group:  # the row groups of the per-snapshot version
            self._flush()

    def _grow(self, like: Sequence[np.ndarray], need: int) -> None:
        """(Re)allocate the column buffers for at least ``need`` rows, keeping the rows."""
        cap = max(need, self.rows_per_group + need - self._rows)
        new = [np.empty(cap, dtype=np.asarray(c).dtype) for c in like]
        if self._cols is not None:
            for dst, src in zip(new, self._cols, strict=True):
                dst[: self._rows] = src[: self._rows]
        self._cols = new

    def _flush(self) -> None:
        if self._cols is None or self._rows == 0:
            return
        if self._writer is None:
            self._writer = pq.ParquetWriter(self._tmp, self.schema)
        arrays = [
            pa.array(c[: self._rows], type=f.type)
            for c, f in zip(self._cols, self.schema, strict=True)
        ]
        self._writer.write_table(pa.Table.from_arrays(arrays, schema=self.schema))
        self._rows = 0

    def close(self) -> None:
        """Flush, close and move the file into place atomically."""
        self._flush()
        if self._writer is None:
            self._writer = pq.ParquetWriter(self._tmp, self.schema)
        self._writer.close()
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Discard everything written so far."""
        if self._writer is not None:
            self._writer.close()
        self._tmp.unlink(missing_ok=True)


class FanOut:
    """Several recorders in the engine's one recorder slot, each at its own period.

    The engine calls :meth:`record` every ``dt_s`` (``every_s``); a child whose period is
    n steps gets the instants a run with it alone would give it (the start, then every
    n steps).
    """

    def __init__(self, recorders: Sequence[Recorder], dt_s: float) -> None:
        self.every_s = dt_s
        self.children = [(r, max(1, round(r.every_s / dt_s))) for r in recorders]
        self.calls = 0

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Hand the instant to the children whose period it is."""
        for r, n in self.children:
            if self.calls % n == 0:
                r.record(state, in_los)
        self.calls += 1

    def close(self) -> None:
        """Close every child."""
        for r, _ in self.children:
            r.close()

    def abort(self) -> None:
        """Abort every child that can be aborted."""
        for r, _ in self.children:
            abort = getattr(r, "abort", None)
            if callable(abort):
                abort()
