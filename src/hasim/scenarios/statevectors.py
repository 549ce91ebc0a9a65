"""OpenSky state vectors, read and sanity-checked (CSV or Parquet; DESIGN 8.3).

Columns (``shared/data/opensky/README.md``; names case-insensitive, extra columns
ignored): ``time`` (unix s), ``icao24``, ``callsign`` (optional), ``lat``, ``lon``
(deg), ``baroaltitude`` (m), ``velocity`` (ground speed, m/s), ``heading`` (true
track, deg), ``vertrate`` (m/s), ``onground``.

A malformed file is a :class:`~hasim.io.UserError` naming the file, the line (CSV;
line 1 is the header) or row (Parquet) and the column: missing column, ragged row,
text in a numeric field, empty file, or a value no aircraft can report
(:data:`SANITY`, e.g. ``1e308`` m/s or latitude 500). What is merely imperfect is the
importer's to report (:mod:`hasim.scenarios.opensky`).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hasim.io import UserError
from hasim.scenarios.limits import ascii_float, check_id
from hasim.types import FloatArray
from hasim.units import FPM, FT, KT

__all__ = [
    "NUMERIC_COLUMNS",
    "REQUIRED_COLUMNS",
    "SANITY",
    "TRAFFIC_COLUMNS",
    "StateVectors",
    "read_state_vectors",
]

REQUIRED_COLUMNS: tuple[str, ...] = (
    "time", "icao24", "lat", "lon", "baroaltitude", "velocity", "heading", "vertrate", "onground",
)  # fmt: skip
"""Columns an OpenSky file must have (``callsign`` is optional: ids fall back to icao24)."""
NUMERIC_COLUMNS: tuple[str, ...] = (
    "time",
    "lat",
    "lon",
    "baroaltitude",
    "velocity",
    "heading",
    "vertrate",
)
"""The numeric columns, parsed as floats (missing values NaN)."""
SANITY: dict[str, tuple[float, float]] = {
    "time": (0.0, 1e11),
    "lat": (-90.0, 90.0),
    "lon": (-180.0, 180.0),
    "baroaltitude": (-2000.0, 100000.0),
    "velocity": (0.0, 1000.0),
    "heading": (-360.0, 360.0),
    "vertrate": (-1000.0, 1000.0),
}
"""Bounds (SI, deg) outside which a value is corrupt, not merely implausible: an error."""
TRAFFIC_COLUMNS: dict[str, tuple[str, float]] = {
    "timestamp": ("time", 1.0),
    "icao24": ("icao24", 1.0),
    "callsign": ("callsign", 1.0),
    "latitude": ("lat", 1.0),
    "longitude": ("lon", 1.0),
    "altitude": ("baroaltitude", FT),
    "groundspeed": ("velocity", KT),
    "track": ("heading", 1.0),
    "vertical_rate": ("vertrate", FPM),
    "onground": ("onground", 1.0),
}
"""The ``traffic`` library's column -> (OpenSky column, factor to SI): its files carry
feet, knots and ft/min, and a datetime ``timestamp`` (ISO 8601; naive means UTC).
``onground`` is optional there (missing: airborne, reported as filled)."""
_MISSING = frozenset({"", "nan", "null", "none", "na", "n/a", "<na>", "nat"})
_TRUE = frozenset({"true", "t", "1", "yes"})
_FALSE = frozenset({"false", "f", "0", "no"})


@dataclass
class StateVectors:
    """Parsed columns; ``where[k]`` names row k in messages (``line 7`` / ``row 6``)."""

    num: dict[str, FloatArray]
    icao24: list[str]
    callsign: list[str]
    onground: FloatArray  # 1 on ground, 0 airborne, NaN missing
    where: list[str]
    raw: list[tuple[str, ...]]


def _fail(src: str, where: str, column: str, problem: str) -> UserError:
    head = f"{src}: {where}" + (f": column {column}" if column else "")
    return UserError(f"{head}: {problem}")


def _to_float(values: list[str], col: str, src: str, where: list[str]) -> FloatArray:
    out = np.empty(len(values))
    for k, s in enumerate(values):  # file parsing, once per import
        t = s.strip()
        if t.lower() in _MISSING:
            out[k] = math.nan
            continue
        try:
            out[k] = ascii_float(t)
        except ValueError:
            raise _fail(src, where[k], col, f"{t[:40]!r} is not a number") from None
    return out


def _to_bool(values: list[str], src: str, where: list[str]) -> FloatArray:
    out = np.empty(len(values))
    for k, s in enumerate(values):
        t = s.strip().lower()
        if t in _MISSING:
            out[k] = math.nan
        elif t in _TRUE or t in _FALSE:
            out[k] = 1.0 if t in _TRUE else 0.0
        else:
            raise _fail(src, where[k], "onground", f"{s[:40]!r} is not true/false")
    return out


def _columns(names: list[str], src: str, where: str) -> dict[str, int]:
    index: dict[str, int] = {}
    for k, raw in enumerate(names):
        name = raw.strip().lower()
        if name in index:
            raise _fail(src, where, name, "appears twice in the header")
        index[name] = k
    missing = [c for c in REQUIRED_COLUMNS if c not in index]
    if _is_traffic(list(index)):
        missing = [
            c for c in TRAFFIC_COLUMNS if c not in index and c not in ("callsign", "onground")
        ]
    if missing:
        have = ", ".join(n.strip() for n in names) or "nothing"
        raise _fail(src, where, "", f"missing column(s) {', '.join(missing)} (found: {have})")
    return index


def _read_csv(path: Path, src: str) -> tuple[list[str], dict[str, list[str]], list[str]]:
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _fail(src, f"byte {exc.start}", "", "not UTF-8 text") from None
    if not text.strip():
        raise _fail(src, "line 1", "", "empty file (expected a header and data rows)")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader)
        index = _columns(header, src, "line 1")
        cols: dict[str, list[str]] = {name: [] for name in index}
        where: list[str] = []
        for row in reader:
            if not any(c.strip() for c in row):
                continue
            if len(row) != len(header):
                raise _fail(
                    src,
                    f"line {reader.line_num}",
                    "",
                    f"{len(row)} fields, header has {len(header)}",
                )
            for name, k in index.items():
                cols[name].append(row[k])
            where.append(f"line {reader.line_num}")
    except csv.Error as exc:
        raise _fail(src, f"line {reader.line_num}", "", f"unreadable CSV ({exc})") from None
    return list(index), cols, where


def _read_parquet(path: Path, src: str) -> tuple[list[str], dict[str, list[str]], list[str]]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise _fail(src, "file", "", f"not a readable Parquet file ({exc})") from None
    index = _columns(list(table.column_names), src, "schema")
    cols: dict[str, list[str]] = {}
    for name, k in index.items():
        col = table.column(k)
        if name in NUMERIC_COLUMNS and pa.types.is_boolean(col.type):
            raise _fail(src, "schema", name, f"has type {col.type}, not a number")
        cols[name] = ["" if v is None else str(v) for v in col.to_pylist()]
    return list(index), cols, [f"row {k + 1}" for k in range(table.num_rows)]


def _is_traffic(names: list[str]) -> bool:
    """A file in the ``traffic`` library's layout (``latitude``, ``groundspeed``, ...)."""
    low = {n.strip().lower() for n in names}
    return {"latitude", "longitude", "groundspeed"} <= low and "lat" not in low


def _unix_s(text: str) -> str:
    """A ``traffic`` timestamp (unix s, or ISO 8601; naive = UTC) as unix seconds text."""
    import datetime as dt

    t = text.strip()
    if t.lower() in _MISSING:
        return ""
    try:
        return repr(ascii_float(t))
    except ValueError:
        pass
    stamp = dt.datetime.fromisoformat(t.replace("Z", "+00:00"))  # ValueError: not a time
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=dt.UTC)
    return repr(stamp.timestamp())


def _from_traffic(
    names: list[str], cols: dict[str, list[str]], where: list[str], src: str
) -> tuple[list[str], dict[str, list[str]], dict[str, float]]:
    """Rename the ``traffic`` columns to OpenSky's (:data:`TRAFFIC_COLUMNS`); the factors
    that bring their numbers to SI."""
    out: dict[str, list[str]] = {}
    factors: dict[str, float] = {}
    for name in names:
        key = name.strip().lower()
        if key not in TRAFFIC_COLUMNS:
            continue
        target, factor = TRAFFIC_COLUMNS[key]
        out[target] = cols[name]
        if factor != 1.0:
            factors[target] = factor
    stamps = []
    for k, text in enumerate(out["time"]):
        try:
            stamps.append(_unix_s(text))
        except ValueError:
            raise _fail(src, where[k], "timestamp", f"{text[:40]!r} is not a time") from None
    out["time"] = stamps
    out.setdefault("onground", [""] * len(where))
    return list(out), out, factors


def read_state_vectors(path: str | Path) -> StateVectors:
    """Parse and sanity-check an OpenSky CSV or Parquet file (``.parquet``/``.pq`` by suffix).

    Raises:
        UserError: a malformed file, naming the file, line/row and column.
    """
    p, src = Path(path), str(path)
    if not p.is_file():
        raise UserError(f"{src}: file not found")
    reader = _read_parquet if p.suffix.lower() in (".parquet", ".pq") else _read_csv
    names, cols, where = reader(p, src)
    factors: dict[str, float] = {}
    if _is_traffic(names):
        names, cols, factors = _from_traffic(names, cols, where, src)
    if not where:
        raise _fail(src, "line 2" if reader is _read_csv else "row 1", "", "no data rows")
    num = {c: _to_float(cols[c], c, src, where) * factors.get(c, 1.0) for c in NUMERIC_COLUMNS}
    for c, (lo, hi) in SANITY.items():
        v = num[c]
        bad = ~np.isnan(v) & ~((v >= lo) & (v <= hi))
        if bad.any():
            k = int(np.argmax(bad))
            raise _fail(src, where[k], c, f"{v[k]:.6g} is outside [{lo:g}, {hi:g}] (corrupt value)")
    icao24 = [s.strip().lower() for s in cols["icao24"]]
    callsign = [s.strip() for s in cols.get("callsign", [""] * len(where))]
    for col, values in (("icao24", icao24), ("callsign", callsign)):
        for k, ident in enumerate(values):
            if ident:
                try:
                    check_id(ident)
                except ValueError as exc:
                    raise _fail(src, where[k], col, str(exc)) from None
    used = [c for c in names if c in (*REQUIRED_COLUMNS, "callsign")]
    raw = list(zip(*[[s.strip() for s in cols[c]] for c in used], strict=True))
    return StateVectors(
        num=num,
        icao24=icao24,
        callsign=callsign,
        onground=_to_bool(cols["onground"], src, where),
        where=where,
        raw=raw,
    )
