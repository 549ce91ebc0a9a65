"""Parameters of the pilot observation space (paper section III-B, DESIGN section 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hasim.geometry.cylinder import LOS_H_M, LOS_V_M
from hasim.units import FPM, deg_to_rad, nm_to_m

__all__ = ["ObservationParams"]


@dataclass(frozen=True, slots=True)
class ObservationParams:
    """Parameters of the observation space (DESIGN 6; defaults justified in docs/pilots.md).

    Attributes:
        horizon_m: distance horizon d_h, sphere radius, m (paper: 5, 7.5 or 10 nm).
        half_angle_h_rad: horizontal half-angle of the sector about the velocity, rad.
        half_angle_v_rad: vertical half-angle (elevation), rad, in [0, pi/2].
        window_s: LoS prediction window, s (paper: 20 s).
        los_h_m: LoS cylinder radius, m (5 nm).
        los_v_m: LoS cylinder half-height, m (1000 ft).
        beta_deadband_rad: |beta| <= this counts as 0 in the sign encoding, rad.
        enc_head_on_rad: |relative heading| >= this is head-on (C#1), rad.
        enc_same_dir_rad: |relative heading| <= this is same direction (C#4), rad.
        enc_v_rate_mps: vertical closure rate above which the pair converges, m/s.
        return_probe_s: look-ahead of the return probe, s (``Observation.return_conflict``).
        return_margin: the return probe's cylinder is the LoS cylinder times this
            (1.2: 6 nm and 1200 ft), so that a pilot does not fly back into a near miss.
    """

    horizon_m: float = nm_to_m(10.0)
    half_angle_h_rad: float = deg_to_rad(110.0)
    half_angle_v_rad: float = deg_to_rad(30.0)
    window_s: float = 20.0
    los_h_m: float = LOS_H_M
    los_v_m: float = LOS_V_M
    beta_deadband_rad: float = deg_to_rad(1.0)
    enc_head_on_rad: float = deg_to_rad(135.0)
    enc_same_dir_rad: float = deg_to_rad(45.0)
    enc_v_rate_mps: float = 100.0 * FPM
    return_probe_s: float = 120.0
    return_margin: float = 1.2

    def __post_init__(self) -> None:
        ok = (
            self.horizon_m > 0
            and 0 <= self.half_angle_h_rad <= math.pi
            and 0 <= self.half_angle_v_rad <= math.pi / 2
            and self.window_s >= 0
            and self.los_h_m > 0
            and self.los_v_m > 0
            and self.beta_deadband_rad >= 0
            and 0 <= self.enc_same_dir_rad <= self.enc_head_on_rad <= math.pi
            and self.enc_v_rate_mps >= 0
            and self.return_probe_s >= 0
            and self.return_margin >= 1.0
        )
        if not ok:
            raise ValueError(f"invalid observation parameters: {self}")
