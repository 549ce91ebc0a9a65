"""``[daa]`` of a scenario: DO-365 alerting presets or a custom alerter (docs/scenarios.md).

:class:`DaaConfig` is the validated table; :func:`daa_params` its SI form for the step
loop (:class:`hasim.saa.daa.DaaParams`). ``alerting = "custom"`` defines the alerter in
the file: ``[[daa.levels]]`` (levels 1..K in order of severity, each a WCV_TAUMOD volume
with alerting and early alerting times) and the look-ahead, M of N, hysteresis and
persistence fields, DAIDALUS's names in SI-with-unit form.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from hasim.saa.daa import DaaParams
from hasim.scenarios.fields import FieldError
from hasim.scenarios.sections import StrictModel
from hasim.units import ft_to_m, nm_to_m

__all__ = ["DaaConfig", "DaaLevelConfig", "daa_params"]


class DaaLevelConfig(StrictModel):
    """One ``[[daa.levels]]`` entry: an alert level's well-clear volume and alerting times."""

    dthr_nm: float = Field(gt=0, le=50, description="Horizontal threshold DTHR, nm.")
    zthr_ft: float = Field(gt=0, le=10000, description="Vertical threshold ZTHR, ft.")
    tthr_s: float = Field(0.0, ge=0, le=600, description="Modified-tau threshold TTHR, s.")
    tcoa_s: float = Field(0.0, ge=0, le=600, description="Time-to-co-altitude threshold, s.")
    alerting_time_s: float = Field(gt=0, le=3600, description="Alerting time, s.")
    early_alerting_time_s: float = Field(
        gt=0, le=3600, description="Early alerting time (>= the alerting time), s."
    )
    region: Literal["NONE", "FAR", "MID", "NEAR"] = Field("NONE", description="Bands region.")

    @model_validator(mode="after")
    def _times(self) -> DaaLevelConfig:
        if self.early_alerting_time_s < self.alerting_time_s:
            raise FieldError("early_alerting_time_s", "must be >= alerting_time_s")
        return self


class DaaConfig(StrictModel):
    """``[daa]``: DO-365 DAA alerting of every UAS against every other aircraft
    (:mod:`hasim.saa.daa`, docs/daa.md). ``alerting = "custom"`` takes the alerter from
    ``[[daa.levels]]`` (levels 1..K in order of severity) and the fields after it."""

    alerting: Literal[
        "DO_365B_no_SUM", "DO_365B_no_SUM_Phase_II", "DO_365B_no_SUM_Non_Coop", "custom"
    ] = Field(
        "DO_365B_no_SUM",
        description="Alerting: DAIDALUS v2.0.4's DO_365B_no_SUM.conf, alerter 1-3, or custom.",
    )
    projection: Literal["local", "daidalus"] = Field(
        "local",
        description=(
            'Pair geometry: the local frame, or "daidalus": recorded tracks projected as '
            "DAIDALUS does (tangent plane at the ownship)."
        ),
    )
    log_range_nm: float = Field(
        50.0, gt=0, le=1000, description="Pairs within this range are written to daa.parquet, nm."
    )
    table: bool = Field(True, description="Write daa.parquet (the per-pair alerting table).")
    ownships: Literal["uas", "all"] = Field(
        "uas",
        description='Who monitors: the UAS (DO-365) or "all" aircraft (LoWC between any two).',
    )
    bands: bool = Field(
        False,
        description=(
            "Compute each ownship's DAA guidance bands every instant (daa_bands.parquet; "
            "the DO_365B_no_SUM bands parameters)."
        ),
    )
    turn_rate_deg_s: float = Field(
        3.0, gt=0, le=30, description="Bands: the ownship's turn rate, deg/s."
    )
    horizontal_accel_mps2: float = Field(
        2.0, gt=0, le=20, description="Bands: horizontal acceleration, m/s^2."
    )
    vertical_accel_g: float = Field(
        0.25, gt=0, le=2, description="Bands: vertical acceleration, g."
    )
    levels: list[DaaLevelConfig] | None = Field(
        None, min_length=1, max_length=8, description='"custom": the alert levels, 1 first.'
    )
    lookahead_s: float = Field(180.0, gt=0, le=3600, description='"custom": look-ahead, s.')
    m: int = Field(2, ge=1, le=32, description='"custom": M of N, m.')
    n: int = Field(4, ge=1, le=32, description='"custom": M of N, n (>= m).')
    hysteresis_time_s: float = Field(5.0, ge=0, le=600, description='"custom": hysteresis, s.')
    persistence_time_s: float = Field(4.0, ge=0, le=600, description='"custom": persistence, s.')

    @model_validator(mode="after")
    def _custom(self) -> DaaConfig:
        if (self.alerting == "custom") != (self.levels is not None):
            raise FieldError("levels", 'give [[daa.levels]] exactly when alerting = "custom"')
        if self.n < self.m:
            raise FieldError("n", f"must be >= m ({self.m})")
        return self


def daa_params(daa: DaaConfig) -> DaaParams:
    """``[daa]`` in SI (:class:`hasim.saa.daa.DaaParams`)."""
    from hasim.saa.daa import ALERTING_PRESETS

    if daa.levels is None:
        alerting = ALERTING_PRESETS[daa.alerting]
    else:
        from hasim.geometry.wellclear import WellClearVolume
        from hasim.saa.alerting import Alerter, AlertingParams, AlertLevel

        levels = tuple(
            AlertLevel(
                WellClearVolume(nm_to_m(lv.dthr_nm), ft_to_m(lv.zthr_ft), lv.tthr_s, lv.tcoa_s),
                lv.alerting_time_s,
                lv.early_alerting_time_s,
                lv.region,
            )
            for lv in daa.levels
        )
        alerting = AlertingParams(
            Alerter("custom", levels), daa.lookahead_s, daa.m, daa.n,
            daa.hysteresis_time_s, daa.persistence_time_s,
        )  # fmt: skip
    from dataclasses import replace

    from hasim.saa.bands import DO_365B_BANDS
    from hasim.units import G0

    kinematics = replace(
        DO_365B_BANDS,
        turn_rate_rps=math.radians(daa.turn_rate_deg_s),
        horizontal_accel_mps2=daa.horizontal_accel_mps2,
        vertical_accel_mps2=daa.vertical_accel_g * G0,
    )
    return DaaParams(
        alerting, daa.alerting, daa.projection, nm_to_m(daa.log_range_nm), daa.table,
        daa.ownships, daa.bands, kinematics,
    )  # fmt: skip
