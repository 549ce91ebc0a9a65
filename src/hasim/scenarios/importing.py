"""What the traffic importers share: the import report and the envelope clips (DESIGN 8.3).

Both importers (OpenSky state vectors, :mod:`hasim.scenarios.opensky`; BlueSky
``.scn``, :mod:`hasim.scenarios.bluesky_scn`) never drop an aircraft or change a value
silently: every aircraft of the source ends up imported or excluded with its reason,
and every clip and fill is listed in the :class:`ImportReport` with the ids
(docs/traffic.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from hasim.geometry.pruning import pairs_within
from hasim.scenarios.loader import parse_scenario
from hasim.scenarios.schema import DynamicsConfig, ScenarioConfig, SeparationConfig
from hasim.types import BoolArray, FloatArray
from hasim.units import FPM, FT, KT, NM, deg_to_rad, m_to_ft, mps_to_fpm, mps_to_kt

__all__ = [
    "MAX_VERTICAL_RATE_FPM",
    "ImportReport",
    "circular_centre",
    "clip_envelope",
    "clip_report",
    "imported_scenario",
    "note_initial_los",
]

MAX_VERTICAL_RATE_FPM: float = 6000.0
"""Largest plausible vertical rate of an en-route aircraft, ft/min; larger ones are clipped."""


@dataclass
class ImportReport:
    """What an import did to every aircraft (OpenSky and BlueSky importers).

    Every aircraft of the source is in ``imported`` or in exactly one ``excluded``
    reason; ``clipped`` maps a field to ``{id: original value}``; ``filled`` lists
    ids whose missing value was replaced; ``rows`` counts row- or command-level events;
    ``flagged`` maps a plausibility concern to ``{id: detail}`` for aircraft imported as
    reported but worth a look (e.g. airborne far below a jet's speed at its altitude).
    """

    source: str
    fmt: str
    time_s: float | None = None
    centre_lat_deg: float | None = None
    centre_lon_deg: float | None = None
    aircraft_in_source: list[str] = field(default_factory=list)
    imported: list[str] = field(default_factory=list)
    excluded: dict[str, dict[str, Any]] = field(default_factory=dict)
    clipped: dict[str, dict[str, float]] = field(default_factory=dict)
    filled: dict[str, list[str]] = field(default_factory=dict)
    rows: dict[str, int] = field(default_factory=dict)
    renamed: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    flagged: dict[str, dict[str, str]] = field(default_factory=dict)

    def exclude(self, reason: str, ident: str, detail: Any = None) -> None:
        """Record ``ident`` as excluded for ``reason``."""
        self.excluded.setdefault(reason, {})[ident] = detail

    def as_dict(self) -> dict[str, Any]:
        """The report as plain JSON-able data."""
        return {
            "source": self.source,
            "format": self.fmt,
            "time_s": self.time_s,
            "centre_lat_deg": self.centre_lat_deg,
            "centre_lon_deg": self.centre_lon_deg,
            "aircraft_in_source": len(self.aircraft_in_source),
            "imported": list(self.imported),
            "excluded": {k: dict(v) for k, v in self.excluded.items()},
            "clipped": {k: dict(v) for k, v in self.clipped.items()},
            "filled": {k: list(v) for k, v in self.filled.items()},
            "rows": dict(self.rows),
            "renamed": dict(self.renamed),
            "notes": list(self.notes),
            "flagged": {k: dict(v) for k, v in self.flagged.items()},
        }

    def summary_lines(self) -> list[str]:
        """Human-readable lines: every count with the affected ids."""
        when = ""
        if self.time_s is not None:
            utc = datetime.fromtimestamp(self.time_s, UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
            when = f" at t = {self.time_s:.0f} s ({utc})" if self.fmt == "opensky" else ""
        out = [
            f"{self.fmt} import of {self.source}{when}: {len(self.aircraft_in_source)} aircraft, "
            f"{len(self.imported)} imported, {sum(len(v) for v in self.excluded.values())} excluded"
        ]
        if self.centre_lat_deg is not None:
            out.append(f"  frame centre: {self.centre_lat_deg:.6f}, {self.centre_lon_deg:.6f} deg")
        for reason, items in self.excluded.items():
            out.append(f"  excluded ({reason}): {len(items)}: {_ids(items)}")
        for what, items in self.clipped.items():
            out.append(f"  clipped {what}: {len(items)}: {_ids(items)}")
        for what, flags in self.flagged.items():
            shown = ", ".join(f"{k} ({v})" for k, v in flags.items())
            out.append(f"  flagged {what}: {len(flags)}: {shown}")
        for what, ids in self.filled.items():
            out.append(f"  filled {what}: {len(ids)}: {', '.join(ids)}")
        for what, n in self.rows.items():
            out.append(f"  {what}: {n}")
        if self.renamed:
            out.append(f"  renamed to stay unique: {_ids(self.renamed)}")
        out += [f"  note: {n}" for n in self.notes]
        return out


def _ids(items: dict[str, Any]) -> str:
    parts = []
    for k, v in items.items():
        if v is None:
            parts.append(k)
        elif isinstance(v, float):
            parts.append(f"{k} ({v:.6g})")
        else:
            parts.append(f"{k} ({v})")
    return ", ".join(parts)


def circular_centre(lat_deg: FloatArray, lon_deg: FloatArray) -> tuple[float, float]:
    """Mean latitude and circular-mean longitude (safe across the antimeridian), deg."""
    lon = deg_to_rad(np.asarray(lon_deg, dtype=np.float64))
    c_lon = math.degrees(math.atan2(float(np.mean(np.sin(lon))), float(np.mean(np.cos(lon)))))
    return float(np.mean(lat_deg)), c_lon


def note_initial_los(ids: list[str], pos_m: FloatArray, report: ImportReport) -> None:
    """Note the pairs already in loss of separation (5 nm / 1000 ft) at t = 0: kept, as found."""
    sep = SeparationConfig()
    n = len(ids)
    if n < 2:
        return
    _, i, j = pairs_within(
        pos_m[None], np.ones((1, n), dtype=bool), sep.horizontal_nm * NM, sep.vertical_ft * FT
    )
    if i.size:
        pairs = ", ".join(f"{ids[a]}/{ids[b]}" for a, b in zip(i, j, strict=True))
        report.notes.append(
            f"{i.size} pairs in loss of separation at t = 0 (kept as found): {pairs}"
        )


def clip_envelope(
    ids: list[str],
    alt_m: FloatArray,
    speed_mps: FloatArray,
    vz_mps: FloatArray,
    dyn: DynamicsConfig,
    max_vertical_rate_fpm: float,
    report: ImportReport,
    alt_bounds_ft: tuple[float, float] = (0.0, 45000.0),
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Clip manned altitude, speed and vertical rate into the model's envelope, reporting each.

    Altitude to ``alt_bounds_ft`` (paper II box), speed to the manned range (paper
    II-B, 150-550 kt), then ``|vz|`` to ``min(max_vertical_rate_fpm, v sin 10 deg)``
    (the pitch limit). Values within 1e-9 relative of a bound are rounding, not clips.
    """
    lo_a, hi_a = alt_bounds_ft[0] * FT, alt_bounds_ft[1] * FT
    lo_v, hi_v = dyn.manned_min_speed_kt * KT, dyn.manned_max_speed_kt * KT
    alt2 = clip_report(
        ids,
        alt_m,
        lo_a,
        hi_a,
        report,
        f"altitude to [{alt_bounds_ft[0]:g}, {alt_bounds_ft[1]:g}] ft",
        m_to_ft,
    )
    spd2 = clip_report(
        ids,
        speed_mps,
        lo_v,
        hi_v,
        report,
        f"speed to [{dyn.manned_min_speed_kt:g}, {dyn.manned_max_speed_kt:g}] kt",
        mps_to_kt,
    )
    lim = np.minimum(
        max_vertical_rate_fpm * FPM,
        spd2 * math.sin(deg_to_rad(dyn.manned_max_pitch_deg)) * (1 - 1e-9),
    )
    vz2 = clip_report(
        ids,
        vz_mps,
        -lim,
        lim,
        report,
        f"vertical rate to {max_vertical_rate_fpm:g} ft/min (or the 10 deg pitch limit)",
        mps_to_fpm,
    )
    return alt2, spd2, vz2


def clip_report(
    ids: list[str], v: FloatArray, lo: FloatArray | float, hi: FloatArray | float,
    report: ImportReport, what: str, unit: Any,
) -> FloatArray:  # fmt: skip
    """``clip(v, lo, hi)``; each real clip goes to ``report.clipped[what][id]`` in ``unit``."""
    lo_a = np.broadcast_to(np.asarray(lo, dtype=np.float64), v.shape)
    hi_a = np.broadcast_to(np.asarray(hi, dtype=np.float64), v.shape)
    tol = 1e-9 * np.maximum(np.abs(lo_a), np.abs(hi_a))
    out: FloatArray = np.clip(v, lo_a, hi_a)
    real: BoolArray = (v < lo_a - tol) | (v > hi_a + tol)
    for k in np.flatnonzero(real):
        report.clipped.setdefault(what, {})[ids[k]] = float(unit(v[k]))
    return out


def imported_scenario(
    name: str, rep: ImportReport, aircraft: list[dict[str, Any]],
    width_km: float | None, length_km: float | None, duration_s: float,
) -> ScenarioConfig:  # fmt: skip
    """The validated scenario of imported aircraft (lat/lon starts about the report's centre)."""
    n_excl = sum(len(v) for v in rep.excluded.values())
    n_clip = sum(len(v) for v in rep.clipped.values())
    data: dict[str, Any] = {
        "name": name,
        "description": (
            f"Imported ({rep.fmt}) from {Path(rep.source).name}: {len(rep.imported)} of "
            f"{len(rep.aircraft_in_source)} aircraft, {n_excl} excluded, {n_clip} values clipped "
            "(hasim import; rules in docs/traffic.md)"
        ),
        "sim": {"duration_s": duration_s},
        "box": {"width_km": width_km, "length_km": length_km},  # None: unbounded
        "frame": {"lat0_deg": rep.centre_lat_deg, "lon0_deg": rep.centre_lon_deg},
        "aircraft": aircraft,
    }
    return parse_scenario(data, rep.source)
