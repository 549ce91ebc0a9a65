"""Parameters of the synthetic crowded-airspace generator (DESIGN 8.3; docs/traffic.md).

Every number of :func:`hasim.scenarios.traffic.generate_airspace` is a field here,
with its unit in the name. The defaults are the paper's box (600 km x 300 km x
45000 ft, paper II; 188 manned aircraft and 3 UAS) and the traffic mix calibrated
in ``docs/traffic.md``:

* **cruise jets** (share 0.70): flight levels drawn with the occupancy of the real
  OpenSky sample ``swiss_2018-08-01_1125-1155_opensky.csv`` (all 6947 reports,
  :data:`SAMPLE_LEVELS_FL` / :data:`SAMPLE_LEVEL_COUNTS`), cruise Mach
  N(0.78, 0.03) truncated to [0.72, 0.86] (narrow-bodies cruise at Mach 0.78-0.785,
  wide-bodies at 0.85), true airspeed ``M a(h)`` in the ISA;
* **lower jets** (0.20): climbing, descending or cruising at FL100-FL300 at a CAS of
  250-320 kt, capped at Mach 0.80 (constant-CAS / constant-Mach schedule);
* **turboprops** (0.10): FL100-FL250 at a CAS of 170-220 kt.

Models are strict (a string is not a number), forbid unknown fields and reject
NaN/infinity, like the scenario schema (:mod:`hasim.scenarios.schema`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from hasim.scenarios import limits as L
from hasim.scenarios.loader import validate_model

__all__ = [
    "PAPER_N_MANNED",
    "SAMPLE_LEVELS_FL",
    "SAMPLE_LEVEL_COUNTS",
    "AirspaceParams",
    "CruiseParams",
    "SpeedClassParams",
    "UasPlanParams",
    "VerticalParams",
    "parse_airspace_params",
]

PAPER_N_MANNED: int = 188
"""Manned aircraft of the paper's crowded airspace (paper II)."""

SAMPLE_LEVELS_FL: tuple[int, ...] = tuple(range(300, 451, 10))
"""Flight levels FL300-FL450 (the altitudes of the OpenSky sample, all above FL300)."""
SAMPLE_LEVEL_COUNTS: tuple[int, ...] = (
    2, 84, 28, 636, 695, 901, 1318, 1152, 1276, 520, 7, 84, 0, 132, 0, 112,
)  # fmt: skip
"""Reports of the 30-minute OpenSky sample nearest each of :data:`SAMPLE_LEVELS_FL`.

Computed as ``round(baroaltitude / 1000 ft)`` over all 6947 reports (airborne, 93
aircraft); 95 % of the reports lie within 50 ft of a whole thousand feet. Checked
against the file in ``tests/test_traffic.py``.
"""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class VerticalParams(_Model):
    """Initial vertical rates of a class: level with some probability, else climb/descend."""

    level_share: float = Field(ge=0, le=1, description="Fraction flying level (rate 0).")
    min_rate_fpm: float = Field(
        ge=0, le=L.MAX_CLIMB_FPM, description="Smallest |rate| of the others, ft/min."
    )
    max_rate_fpm: float = Field(
        ge=0, le=L.MAX_CLIMB_FPM, description="Largest |rate|, ft/min (sign 50/50)."
    )

    @model_validator(mode="after")
    def _order(self) -> VerticalParams:
        if self.min_rate_fpm > self.max_rate_fpm:
            raise ValueError(f"min_rate_fpm {self.min_rate_fpm} is above max_rate_fpm")
        return self


class CruiseParams(_Model):
    """Cruise jets: sampled flight levels and a cruise Mach number."""

    share: float = Field(0.70, ge=0, le=1, description="Fraction of the manned aircraft.")
    levels_fl: list[int] = Field(
        default_factory=lambda: list(SAMPLE_LEVELS_FL), description="Candidate flight levels."
    )
    level_weights: list[float] = Field(
        default_factory=lambda: [float(c) for c in SAMPLE_LEVEL_COUNTS],
        description="Relative frequency of each level (default: the OpenSky sample).",
    )
    alt_jitter_ft: float = Field(
        150.0,
        ge=0,
        le=10000.0,
        description="Uniform +- offset about the level, ft (height keeping).",
    )
    mach_mean: float = Field(0.78, gt=0, lt=1, description="Mean cruise Mach number.")
    mach_sd: float = Field(0.03, ge=0, le=1, description="Standard deviation of the cruise Mach.")
    mach_min: float = Field(0.72, gt=0, lt=1, description="Truncation below.")
    mach_max: float = Field(0.86, gt=0, lt=1, description="Truncation above.")
    vertical: VerticalParams = Field(
        default_factory=lambda: VerticalParams(
            level_share=0.94, min_rate_fpm=500.0, max_rate_fpm=2000.0
        ),
        description="Sample: 93.7 % of the reports have |rate| < 100 ft/min.",
    )

    @model_validator(mode="after")
    def _levels(self) -> CruiseParams:
        if len(self.levels_fl) != len(self.level_weights) or not self.levels_fl:
            raise ValueError("levels_fl and level_weights need the same, non-zero length")
        if min(self.level_weights) < 0 or sum(self.level_weights) <= 0:
            raise ValueError("level_weights must be >= 0 with a positive sum")
        if not self.mach_min <= self.mach_mean <= self.mach_max:
            raise ValueError("need mach_min <= mach_mean <= mach_max")
        return self


class SpeedClassParams(_Model):
    """A class flying a calibrated airspeed in an altitude band (TAS from the ISA)."""

    share: float = Field(ge=0, le=1, description="Fraction of the manned aircraft.")
    alt_min_ft: float = Field(ge=0, le=L.MAX_ALT_FT, description="Lowest altitude, ft.")
    alt_max_ft: float = Field(ge=0, le=L.MAX_ALT_FT, description="Highest altitude, ft.")
    cas_min_kt: float = Field(gt=0, le=L.MAX_SPEED_KT, description="Slowest CAS, kt.")
    cas_max_kt: float = Field(gt=0, le=L.MAX_SPEED_KT, description="Fastest CAS, kt.")
    mach_max: float = Field(gt=0, lt=1, description="Mach cap (crossover to constant Mach).")
    vertical: VerticalParams = Field(description="Initial vertical rates.")

    @model_validator(mode="after")
    def _order(self) -> SpeedClassParams:
        if self.alt_min_ft > self.alt_max_ft or self.cas_min_kt > self.cas_max_kt:
            raise ValueError("need alt_min_ft <= alt_max_ft and cas_min_kt <= cas_max_kt")
        return self


def _lower_jets() -> SpeedClassParams:
    return SpeedClassParams(
        share=0.20,
        alt_min_ft=10000.0,
        alt_max_ft=30000.0,
        cas_min_kt=250.0,
        cas_max_kt=320.0,
        mach_max=0.80,
        vertical=VerticalParams(level_share=0.3, min_rate_fpm=1000.0, max_rate_fpm=3000.0),
    )


def _turboprops() -> SpeedClassParams:
    return SpeedClassParams(
        share=0.10,
        alt_min_ft=10000.0,
        alt_max_ft=25000.0,
        cas_min_kt=170.0,
        cas_max_kt=220.0,
        mach_max=0.60,
        vertical=VerticalParams(level_share=0.5, min_rate_fpm=500.0, max_rate_fpm=1500.0),
    )


class UasPlanParams(_Model):
    """UAS (RQ-4-like, paper II-A): random starts and multi-waypoint plans inside the box."""

    count: int = Field(3, ge=0, le=10000, description="Number of UAS (paper: 3).")
    speed_kt: float = Field(
        340.0,
        ge=L.MIN_SPEED_KT,
        le=L.MAX_SPEED_KT,
        description="Airspeed, kt (RQ-4 cruise, paper II-A).",
    )
    alt_min_ft: float = Field(
        20000.0, ge=0, le=L.MAX_ALT_FT, description="Lowest start/waypoint altitude, ft."
    )
    alt_max_ft: float = Field(
        40000.0, ge=0, le=L.MAX_ALT_FT, description="Highest start/waypoint altitude, ft."
    )
    waypoints_min: int = Field(3, ge=1, le=1000, description="Fewest waypoints.")
    waypoints_max: int = Field(6, ge=1, le=1000, description="Most waypoints.")
    leg_min_km: float = Field(50.0, gt=0, le=L.MAX_BOX_KM, description="Shortest leg, km.")
    leg_max_km: float = Field(150.0, gt=0, le=L.MAX_BOX_KM, description="Longest leg, km.")
    margin_km: float = Field(
        20.0, ge=0, le=L.MAX_BOX_KM, description="Waypoints stay this far inside the box."
    )
    max_climb_fpm: float = Field(
        3000.0,
        ge=L.MIN_CLIMB_FPM,
        le=L.MAX_CLIMB_FPM,
        description="Altitude change of a leg <= 0.8 x leg x this / speed.",
    )

    @model_validator(mode="after")
    def _order(self) -> UasPlanParams:
        if self.alt_min_ft > self.alt_max_ft:
            raise ValueError("need alt_min_ft <= alt_max_ft")
        if self.waypoints_min > self.waypoints_max or self.leg_min_km > self.leg_max_km:
            raise ValueError("need waypoints_min <= waypoints_max and leg_min_km <= leg_max_km")
        return self


class AirspaceParams(_Model):
    """Everything the synthetic generator draws from (DESIGN 8.3)."""

    name: str = Field("synthetic_airspace", min_length=1, description="Scenario name.")
    n_manned: int = Field(
        PAPER_N_MANNED, ge=0, le=L.MAX_AIRCRAFT, description="Manned aircraft (paper: 188)."
    )
    box_width_km: float = Field(
        600.0, ge=1.0, le=L.MAX_BOX_KM, description="East-west extent, km (paper II)."
    )
    box_length_km: float = Field(
        300.0, ge=1.0, le=L.MAX_BOX_KM, description="North-south extent, km."
    )
    floor_ft: float = Field(0.0, ge=0, le=L.MAX_ALT_FT, description="Lowest altitude, ft.")
    ceiling_ft: float = Field(
        45000.0, gt=0, le=L.MAX_ALT_FT, description="Highest altitude, ft (paper II)."
    )
    centre_lat_deg: float = Field(
        39.0, gt=-90, lt=90, description="[frame] origin: Colorado, the paper's data region."
    )
    centre_lon_deg: float = Field(-105.5, ge=-180, le=180, description="[frame] origin.")
    destination_beyond_nm: float = Field(
        50.0,
        gt=0,
        le=L.MAX_POSITION_NM,
        description="Manned destinations lie this far past the box edge.",
    )
    separation_h_nm: float = Field(
        5.0,
        ge=L.MIN_SEPARATION_NM,
        le=L.MAX_SEPARATION_NM,
        description="No pair closer at t = 0, nm...",
    )
    separation_v_ft: float = Field(
        1000.0,
        ge=L.MIN_SEPARATION_FT,
        le=L.MAX_SEPARATION_FT,
        description="...and ft (LoS, paper IV-A).",
    )
    duration_s: float = Field(
        3600.0, gt=0, le=L.MAX_DURATION_S, description="[sim] duration_s of the scenario."
    )
    dt_s: float = Field(1.0, ge=L.MIN_DT_S, le=L.MAX_DT_S, description="[sim] dt_s.")
    decision_period_s: float = Field(
        5.0, gt=0, le=L.MAX_DECISION_PERIOD_S, description="[sim] decision_period_s."
    )
    pilot: str = Field("level0", min_length=1, description="Pilot of every manned aircraft.")
    max_rounds: int = Field(
        1000, ge=1, le=1_000_000, description="Rejection rounds before giving up."
    )
    cruise: CruiseParams = Field(default_factory=CruiseParams, description="Cruise jets.")
    lower_jets: SpeedClassParams = Field(default_factory=_lower_jets, description="Lower jets.")
    turboprops: SpeedClassParams = Field(default_factory=_turboprops, description="Turboprops.")
    uas: UasPlanParams = Field(default_factory=UasPlanParams, description="The UAS.")

    @model_validator(mode="after")
    def _consistent(self) -> AirspaceParams:
        total = self.cruise.share + self.lower_jets.share + self.turboprops.share
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"cruise, lower_jets and turboprops shares sum to {total}, not 1")
        if self.floor_ft >= self.ceiling_ft:
            raise ValueError("need floor_ft < ceiling_ft")
        bands = [
            ("cruise.levels_fl", 100.0 * min(self.cruise.levels_fl)),
            ("cruise.levels_fl", 100.0 * max(self.cruise.levels_fl)),
            ("lower_jets.alt_min_ft", self.lower_jets.alt_min_ft),
            ("lower_jets.alt_max_ft", self.lower_jets.alt_max_ft),
            ("turboprops.alt_min_ft", self.turboprops.alt_min_ft),
            ("turboprops.alt_max_ft", self.turboprops.alt_max_ft),
            ("uas.alt_min_ft", self.uas.alt_min_ft),
            ("uas.alt_max_ft", self.uas.alt_max_ft),
        ]
        for name, alt in bands:
            if not self.floor_ft <= alt <= self.ceiling_ft:
                raise ValueError(
                    f"{name}: {alt} ft is outside [{self.floor_ft}, {self.ceiling_ft}]"
                )
        inner_w = self.box_width_km - 2 * self.uas.margin_km
        inner_l = self.box_length_km - 2 * self.uas.margin_km
        if self.uas.count and (inner_w <= 0 or inner_l <= 0):
            raise ValueError("uas.margin_km leaves no room inside the box")
        if self.uas.count and self.uas.leg_max_km > 0.5 * math.hypot(inner_w, inner_l):
            # Every point of a rectangle has points at every distance up to half its
            # diagonal, so a leg of any drawn length always fits.
            raise ValueError("uas.leg_max_km is longer than half the inner box diagonal")
        return self

    def scaled(self, n_manned: int) -> AirspaceParams:
        """The same traffic density with ``n_manned`` aircraft: both box sides x sqrt(n / n0)."""
        k = math.sqrt(max(n_manned, 1) / max(self.n_manned, 1))
        return self.model_copy(
            update={
                "n_manned": n_manned,
                "box_width_km": self.box_width_km * k,
                "box_length_km": self.box_length_km * k,
            }
        )


def parse_airspace_params(data: Mapping[str, Any], source: str = "<airspace>") -> AirspaceParams:
    """Validate generator parameters given as a dict (e.g. a TOML table).

    Raises:
        ScenarioError: ``<source>: <field>: <problem>`` for the first problem.
    """
    return validate_model(AirspaceParams, data, source)
