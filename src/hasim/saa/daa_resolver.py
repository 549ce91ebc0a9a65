"""The ``daa_bands`` resolver: DO-365 guidance bands as a sense-and-avoid logic (docs/daa.md).

Selectable beside SAA1, SAA2 and MVP (``[saa] resolver = "daa_bands"``, ``hasim study
responsibility --resolvers daa_bands``). The SAA step (:mod:`hasim.saa.detection`) calls
it, as every resolver, for each UAS in conflict with its chosen intruder (the protected
ellipsoid within the look-ahead); it then flies DAIDALUS's guidance for that intruder:

* when the pair is in a corrective conflict (DO-365: some alert level at least as severe
  as the corrective region, MID, has its volume violated now or within its alerting
  time on straight lines; otherwise it keeps the velocity it starts from, without
  computing bands);
* the horizontal direction bands of the pair (:func:`~hasim.saa.bands_regions.raw_bands`,
  DO_365B_no_SUM parameters and alerting) about the velocity it starts from;
* when that direction lies in a band at least as severe as MID, it turns to the
  resolution on the preferred side (the nearer of the nearest clear directions left and
  right, :func:`~hasim.saa.bands_resolution.resolutions`; a RECOVERY direction counts as
  clear), keeping its horizontal speed and vertical rate;
* otherwise (the direction is clear, or no direction is) it keeps its velocity.

So a UAS with this resolver acts on the DO-365 well-clear volumes and their alerting
times, not on the ellipsoid that triggered the call (``radius`` is not used; the
velocity envelope only clips its command, it does not replace it by one clear of the
ellipsoid): it turns later and less than SAA1, SAA2 or MVP, as DO-365 guidance does.
The bands are computed at each call from the instant's state alone (no M of N,
persistence or resolution hysteresis across instants: the SAA step's latch gives the
continuity), one pair at a time (single threat, like the other resolvers). Pure: the
same inputs give the same bits.
"""

from __future__ import annotations

import numpy as np

from hasim.saa.alerting import DO_365B_NO_SUM, AlertingParams
from hasim.saa.bands import DO_365B_BANDS, BandsParams
from hasim.saa.bands_regions import ORDER, in_conflict, raw_bands, severe_regions
from hasim.saa.bands_resolution import nearer_is_up, resolutions
from hasim.types import BoolArray, FloatArray

__all__ = ["DaaBands"]


class DaaBands:
    """DO-365 direction-band guidance (module doc).

    Args:
        z_scale: the SAA's ``R_h / R_v``: the resolver is called in sphere space and
            divides z by it to reach real space (set by :meth:`with_z_scale`).
        alerting: the DO-365 alerting (the bands' regions and times).
        bands: the bands parameters.
    """

    name = "daa_bands"
    own_volumes = True
    """The SAA step only clips this resolver's command to the envelope (no replacement
    by a command clear of the ellipsoid: :func:`hasim.saa.detection.resolve_chosen`)."""

    def __init__(
        self,
        z_scale: float = 1.0,
        alerting: AlertingParams = DO_365B_NO_SUM,
        bands: BandsParams = DO_365B_BANDS,
    ) -> None:
        if not z_scale > 0:
            raise ValueError(f"DaaBands.z_scale must be > 0, got {z_scale}")
        self.z_scale, self.alerting, self.bands = float(z_scale), alerting, bands

    def with_z_scale(self, z_scale: float) -> DaaBands:
        """This resolver for sphere-space inputs scaled by ``z_scale``."""
        return DaaBands(z_scale, self.alerting, self.bands)

    def corrective(self, r: FloatArray, v_own: FloatArray, v_int: FloatArray) -> BoolArray:
        """Pairs (M,) in a corrective conflict (module doc; real space, r = intruder - own)."""
        a = self.alerting
        severe = severe_regions(self.bands.corrective_region)
        out = np.zeros(r.shape[0], bool)
        for lvl in a.alerter.levels:
            if lvl.region in severe:
                t_alert = min(lvl.alerting_time_s, a.lookahead_s)
                out |= in_conflict(r, v_int - v_own, lvl, a.lookahead_s, t_alert)
        return out

    def heading_command(self, r: FloatArray, v_own: FloatArray, v_int: FloatArray) -> float:
        """The commanded compass heading, rad (real space; r = intruder - own), or NaN to
        keep the current velocity (from the bands alone: :meth:`resolve` calls it only for
        pairs in a corrective conflict)."""
        rb = raw_bands("hdir", v_own, r[None, :], v_int[None, :], self.alerting, self.bands)
        low, up, _, _ = resolutions(
            rb.coloring, rb.spec.own, True, ORDER[self.bands.corrective_region]
        )
        side = nearer_is_up(low, up, rb.spec.own, True)  # NaN resolutions: None too
        if side is None:
            return float("nan")
        return float(up if side else low)

    def resolve(
        self,
        r: FloatArray,
        v_own: FloatArray,
        v_int: FloatArray,
        radius: float,
        speed: FloatArray,
    ) -> FloatArray:
        """Commanded own velocity (M, 3), sphere space (:class:`~hasim.saa.base.Resolver`)."""
        r = np.atleast_2d(np.asarray(r, np.float64))
        v_own = np.atleast_2d(np.asarray(v_own, np.float64))
        v_int = np.atleast_2d(np.asarray(v_int, np.float64))
        unscale = np.array([1.0, 1.0, 1.0 / self.z_scale])
        real = [x * unscale for x in (r, v_own, v_int)]
        out = v_own.copy()
        for m in np.flatnonzero(self.corrective(*real)):  # one bands search per conflict
            psi = self.heading_command(real[0][m], real[1][m], real[2][m])
            if np.isnan(psi):
                continue
            gs = float(np.hypot(v_own[m, 0], v_own[m, 1]))
            out[m, 0], out[m, 1] = gs * np.sin(psi), gs * np.cos(psi)
        return out
