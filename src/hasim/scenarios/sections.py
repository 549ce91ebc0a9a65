"""The tables of a scenario file beside its aircraft: ``[sim]``, ``[separation]``,
``[saa]``, ``[dynamics]``, ``[box]``, ``[frame]`` (DESIGN 8, 11; docs/scenarios.md).

Pydantic v2 models, strict and closed like the whole schema
(:mod:`hasim.scenarios.schema`, which re-exports them); every numeric field has the
range of :mod:`hasim.scenarios.limits`.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from hasim.scenarios import limits as L
from hasim.scenarios.fields import FieldError, ResolverName
from hasim.units import FT, KM, NM

__all__ = [
    "BoxConfig",
    "DynamicsConfig",
    "FrameConfig",
    "SaaConfig",
    "SeparationConfig",
    "SimConfig",
    "StrictModel",
]


class StrictModel(BaseModel):
    """Closed, strict, finite and frozen: the base of every scenario model."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class SimConfig(StrictModel):
    """``[sim]``: time and randomness of the run (DESIGN 3)."""

    duration_s: float = Field(gt=0, le=L.MAX_DURATION_S, description="Simulated time, s.")
    dt_s: float = Field(
        1.0, ge=L.MIN_DT_S, le=L.MAX_DT_S, description="Integration step, s (DESIGN 3)."
    )
    decision_period_s: float = Field(
        5.0,
        gt=0,
        le=L.MAX_DECISION_PERIOD_S,
        description="Pilots decide every this many s (paper IV-A); a multiple of dt_s.",
    )
    seed: int = Field(0, ge=0, le=L.MAX_SEED, description="Seed of the run's random generator.")
    record_every_s: float | None = Field(
        None,
        gt=0,
        le=L.MAX_DURATION_S,
        description="Trajectory snapshot period, s; a multiple of dt_s (absent: every dt_s).",
    )
    kernels: Literal["numpy", "compiled"] | None = Field(
        None,
        description=(
            'Hot-path implementation: "numpy" (the reference) or "compiled" (numba); '
            "absent: compiled for runs of at least 200000 aircraft-steps, else numpy "
            "(hasim.kernels.auto_kernels; the same results either way)."
        ),
    )

    @model_validator(mode="after")
    def _steps(self) -> SimConfig:
        if self.dt_s > self.decision_period_s:
            raise FieldError(
                "dt_s", f"{self.dt_s} s is longer than decision_period_s {self.decision_period_s} s"
            )
        ratio = self.decision_period_s / self.dt_s
        if abs(ratio - round(ratio)) > 1e-9:
            raise FieldError(
                "decision_period_s",
                f"{self.decision_period_s} s is not a whole multiple of dt_s {self.dt_s} s",
            )
        if self.record_every_s is not None:
            rec = self.record_every_s / self.dt_s
            if rec < 1 - 1e-9 or abs(rec - round(rec)) > 1e-9:
                raise FieldError(
                    "record_every_s",
                    f"{self.record_every_s} s is not a whole multiple of dt_s {self.dt_s} s",
                )
        if self.dt_s > self.duration_s:
            raise FieldError("dt_s", f"{self.dt_s} s is longer than duration_s {self.duration_s} s")
        if self.duration_s / self.dt_s > L.MAX_STEPS:
            raise FieldError(
                "duration_s",
                f"{self.duration_s} s at dt_s {self.dt_s} s is {self.duration_s / self.dt_s:.3g} "
                f"steps, more than the {L.MAX_STEPS} a run may take",
            )
        return self


class SeparationConfig(StrictModel):
    """``[separation]``: loss-of-separation and NMAC cylinders (DESIGN 4, paper IV-A)."""

    horizontal_nm: float = Field(
        5.0, ge=L.MIN_SEPARATION_NM, le=L.MAX_SEPARATION_NM, description="LoS horizontal, nm."
    )
    vertical_ft: float = Field(
        1000.0, ge=L.MIN_SEPARATION_FT, le=L.MAX_SEPARATION_FT, description="LoS vertical, ft."
    )
    nmac_horizontal_ft: float = Field(
        500.0, ge=L.MIN_SEPARATION_FT, description="NMAC horizontal radius, ft."
    )
    nmac_vertical_ft: float = Field(
        100.0, ge=L.MIN_SEPARATION_FT, description="NMAC vertical half-height, ft."
    )

    @model_validator(mode="after")
    def _nested(self) -> SeparationConfig:
        if self.nmac_horizontal_ft * FT > self.horizontal_nm * NM:
            raise FieldError(
                "nmac_horizontal_ft",
                f"{self.nmac_horizontal_ft} ft is wider than the LoS minimum "
                f"{self.horizontal_nm} nm (a collision must be a loss of separation)",
            )
        if self.nmac_vertical_ft > self.vertical_ft:
            raise FieldError(
                "nmac_vertical_ft",
                f"{self.nmac_vertical_ft} ft is taller than the LoS minimum {self.vertical_ft} ft",
            )
        return self


class SaaConfig(StrictModel):
    """``[saa]``: the UAS sense-and-avoid logic (DESIGN 5)."""

    resolver: ResolverName = Field(
        "fasano", description="Resolver name (fasano/saa1, mujumdar/saa2, mvp)."
    )
    lookahead_s: float = Field(
        120.0,
        ge=L.MIN_LOOKAHEAD_S,
        le=L.MAX_LOOKAHEAD_S,
        description="Conflict detection look-ahead, s.",
    )
    zone_horizontal_nm: float = Field(
        6.5,
        ge=L.MIN_ZONE_NM,
        le=L.MAX_ZONE_NM,
        description="Protected-zone horizontal semi-axis R_h, nm.",
    )
    zone_vertical_ft: float = Field(
        1800.0,
        ge=L.MIN_ZONE_FT,
        le=L.MAX_ZONE_FT,
        description="Protected-zone vertical semi-axis R_v, ft.",
    )
    mujumdar_mode: Literal["relative", "absolute"] = Field(
        "relative", description="SAA2 speed scaling (DESIGN 5)."
    )
    equipped: Literal["uas", "all", "none"] = Field(
        "uas", description="Which aircraft run the SAA."
    )
    clear_margin: float = Field(
        0.02, ge=0, lt=1, description="Release hysteresis, a fraction of zone_horizontal_nm."
    )


class DynamicsConfig(StrictModel):
    """``[dynamics]``: aircraft dynamics and envelopes (DESIGN 3, paper II)."""

    manned_tau_s: float = Field(
        10.0, ge=L.MIN_TAU_S, le=L.MAX_TAU_S, description="Manned heading/pitch lag, s (eqs 3-4)."
    )
    uas_tau_s: float = Field(
        1.0, ge=L.MIN_TAU_S, le=L.MAX_TAU_S, description="UAS velocity-vector lag, s (paper eq 1)."
    )
    manned_min_speed_kt: float = Field(
        150.0, ge=L.MIN_SPEED_KT, le=L.MAX_SPEED_KT, description="Slowest manned speed, kt (II-B)."
    )
    manned_max_speed_kt: float = Field(
        550.0, ge=L.MIN_SPEED_KT, le=L.MAX_SPEED_KT, description="Fastest manned speed, kt (II-B)."
    )
    manned_max_pitch_deg: float = Field(
        10.0, gt=0, le=90, description="Largest manned pitch, deg (paper: +-10 deg actions)."
    )
    uas_max_climb_fpm: float = Field(
        3000.0,
        ge=L.MIN_CLIMB_FPM,
        le=L.MAX_CLIMB_FPM,
        description="Largest UAS climb rate, ft/min.",
    )
    uas_max_descent_fpm: float = Field(
        3000.0,
        ge=L.MIN_CLIMB_FPM,
        le=L.MAX_CLIMB_FPM,
        description="Largest UAS descent rate, ft/min.",
    )
    uas_min_speed_kt: float = Field(
        200.0, ge=L.MIN_SPEED_KT, le=L.MAX_SPEED_KT, description="Slowest UAS speed, kt."
    )
    uas_max_speed_kt: float = Field(
        360.0, ge=L.MIN_SPEED_KT, le=L.MAX_SPEED_KT, description="Fastest UAS speed, kt."
    )
    uas_capture_radius_nm: float = Field(
        0.5,
        ge=0.01,
        le=50.0,
        description="A UAS waypoint counts as reached within this radius, nm.",
    )

    @model_validator(mode="after")
    def _envelopes(self) -> DynamicsConfig:
        for who in ("manned", "uas"):
            lo = getattr(self, f"{who}_min_speed_kt")
            hi = getattr(self, f"{who}_max_speed_kt")
            if lo > hi:
                raise FieldError(f"{who}_min_speed_kt", f"{lo} kt is above {who}_max_speed_kt {hi}")
        return self


class BoxConfig(StrictModel):
    """``[box]``: the airspace box, centred on the origin (DESIGN 3, 8.3)."""

    width_km: float | None = Field(
        None, ge=1.0, le=L.MAX_BOX_KM, description="East-west extent, km (absent: unbounded)."
    )
    length_km: float | None = Field(
        None, ge=1.0, le=L.MAX_BOX_KM, description="North-south extent, km (absent: unbounded)."
    )
    floor_ft: float = Field(0.0, ge=0, le=L.MAX_ALT_FT, description="Lowest altitude, ft.")
    ceiling_ft: float = Field(45000.0, gt=0, le=L.MAX_ALT_FT, description="Highest altitude, ft.")

    @model_validator(mode="after")
    def _order(self) -> BoxConfig:
        if self.floor_ft >= self.ceiling_ft:
            raise FieldError("floor_ft", f"{self.floor_ft} ft is not below ceiling_ft")
        return self

    def half_extent_m(self) -> tuple[float, float]:
        """Half width (x) and half length (y), m; infinite when unbounded."""
        hx = math.inf if self.width_km is None else 0.5 * self.width_km * KM
        hy = math.inf if self.length_km is None else 0.5 * self.length_km * KM
        return hx, hy


class FrameConfig(StrictModel):
    """``[frame]``: origin of the local frame, enabling lat/lon positions (DESIGN 1)."""

    lat0_deg: float = Field(gt=-90, lt=90, description="Latitude of the origin, deg.")
    lon0_deg: float = Field(ge=-180, le=180, description="Longitude of the origin, deg.")
