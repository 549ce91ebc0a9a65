"""Parameters of one simulation (SI units). Built from a validated scenario config."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from hasim.dynamics.params import DynamicsParams
from hasim.saa.base import SaaParams
from hasim.saa.daa import DaaParams
from hasim.units import FT, NM

__all__ = ["BoxParams", "SimParams"]


@dataclass(frozen=True, slots=True)
class BoxParams:
    """Horizontal extent of the airspace box, m (x east, y north; infinite: unbounded).

    Aircraft that leave it become inactive. The altitude bounds live in
    :class:`~hasim.dynamics.params.DynamicsParams` (they clip, not deactivate).
    """

    x_min_m: float = -math.inf
    x_max_m: float = math.inf
    y_min_m: float = -math.inf
    y_max_m: float = math.inf


DENSE_PAIR_LIMIT: int = 64
"""Default :attr:`SimParams.dense_pair_limit`: worlds of at most this many aircraft keep
every pair's metrics in dense tables."""


@dataclass(frozen=True, slots=True)
class SimParams:
    """Everything the step loop needs besides the state, plans and pilots.

    Attributes:
        duration_s: simulated time, s.
        dt_s: integration step, s (DESIGN 3: 1 s).
        decision_period_s: pilots decide every this many seconds (paper IV-A: 5 s);
            a multiple of ``dt_s``.
        los_h_m, los_v_m: separation minima, m (paper IV-A: 5 nm, 1000 ft).
        nmac_h_m, nmac_v_m: collision region, m (paper III-B: 500 ft, 100 ft).
        saa: sense-and-avoid parameters (resolver, look-ahead, zone).
        saa_equipped: which aircraft run the SAA: "uas" (the paper), "all" (every
            aircraft, as BlueSky's CD&R does; manned aircraft then turn and pitch to
            the resolver's velocity while resolving) or "none".
        dynamics: dynamics parameters.
        box: horizontal box.
        uas_capture_radius_m: a UAS waypoint counts as reached within this radius, m.
        record_every_s: trajectory recording period, s (None: no recording).
        dense_pair_limit: worlds of at most this many aircraft track every pair
            densely (per-pair minimum separations); larger ones use pruned pairs.
        kernels: "numpy" (the reference path) or "compiled" (the SAA scan and
            resolvers, the envelope, guidance, dynamics, metrics, the pilots'
            observation pairs and the DO-365 well clear as numba kernels, e.g.
            :mod:`hasim.saa.compiled`, :mod:`hasim.sim.metrics_kernel`,
            :mod:`hasim.dynamics.dynamics_kernel`; docs/design.md lists them; needs
            numba, a core dependency). Both give the same results
            (docs/benchmarks.md, "Kernels").
        daa: DO-365 alerting of the UAS (``[daa]``, :mod:`hasim.saa.daa`), or None: off.
    """

    duration_s: float = 600.0
    dt_s: float = 1.0
    decision_period_s: float = 5.0
    los_h_m: float = 5.0 * NM
    los_v_m: float = 1000.0 * FT
    nmac_h_m: float = 500.0 * FT
    nmac_v_m: float = 100.0 * FT
    saa: SaaParams = field(default_factory=SaaParams)
    saa_equipped: Literal["uas", "all", "none"] = "uas"
    dynamics: DynamicsParams = field(default_factory=DynamicsParams)
    box: BoxParams = field(default_factory=BoxParams)
    uas_capture_radius_m: float = 0.5 * NM
    record_every_s: float | None = None
    dense_pair_limit: int = DENSE_PAIR_LIMIT
    kernels: Literal["numpy", "compiled"] = "numpy"
    daa: DaaParams | None = None

    def __post_init__(self) -> None:
        if not (self.duration_s > 0 and self.dt_s > 0):
            raise ValueError("sim: duration_s and dt_s must be > 0")
        ratio = self.decision_period_s / self.dt_s
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("sim: decision_period_s must be a whole multiple of dt_s")
        if self.kernels not in ("numpy", "compiled"):
            raise ValueError(f"sim: kernels must be 'numpy' or 'compiled', got {self.kernels!r}")

    @property
    def n_steps(self) -> int:
        """Number of integration steps."""
        return round(self.duration_s / self.dt_s)

    @property
    def decide_every(self) -> int:
        """Steps between pilot decisions."""
        return round(self.decision_period_s / self.dt_s)
