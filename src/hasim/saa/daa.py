"""DO-365 DAA alerting in a run: every UAS monitors every other aircraft (docs/daa.md).

When a scenario has a ``[daa]`` table (:class:`DaaParams`), the step loop keeps a
:class:`DaaMonitor`: at every instant (the start, then after each step) each UAS
(the DAA ownship; with ``ownships = "all"`` every aircraft) evaluates every other active
aircraft with DO-365B alerting
(:mod:`hasim.saa.alerting`), the state gets each ownship's alert level
(``AircraftState.alert``: the most severe over its intruders; -1 for the other
aircraft), and the monitor accumulates per ownship the seconds at each level, the
first time of each level and the loss of DAA well clear (LoWC: the corrective level's
volume, DO-365's DWC) with its events and severity (the smallest horizontal and
vertical separation while in it), plus, for pairs within ``log_range_m``, one
row per pair and instant (the DAIDALUS alerting table: ``daa.parquet``).

Geometry: ``projection = "local"`` uses the run's local frame; ``"daidalus"`` uses the
geodetic states of recorded tracks (:mod:`hasim.dynamics.tracks`) projected as DAIDALUS
does (orthographic on the plane tangent at the ownship, on a sphere of radius
``1852 * 60 * 180 / pi`` m, velocities by 10 s of great-circle flight), so that a
replayed DAIDALUS encounter gives DAIDALUS's numbers; pairs with an aircraft without a
track fall back to the local frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hasim.dynamics.state import UAS, AircraftState
from hasim.dynamics.tracks import TrackPlayer
from hasim.geometry.frames import (
    DAIDALUS_EARTH_RADIUS_M,
    great_circle_destination,
    latlon_to_tangent_orthographic,
)
from hasim.geometry.wellclear import horizontal_miss_distance, tau_mod, wcv
from hasim.kernels import as_contiguous, import_kernels
from hasim.saa.alerting import (
    DO_365B_NO_SUM,
    DWC_NON_COOP,
    DWC_PHASE_II,
    AlertHysteresis,
    AlertingParams,
    level_interval_array,
    level_intervals,
    raw_levels,
    volume_row,
)
from hasim.saa.bands import DO_365B_BANDS, BandsParams
from hasim.saa.daa_bands import BandsLog
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import NM

__all__ = ["ALERTING_PRESETS", "LOG_COLUMNS", "DaaMonitor", "DaaParams"]

ALERTING_PRESETS: dict[str, AlertingParams] = {
    "DO_365B_no_SUM": DO_365B_NO_SUM,
    "DO_365B_no_SUM_Phase_II": AlertingParams(alerter=DWC_PHASE_II),
    "DO_365B_no_SUM_Non_Coop": AlertingParams(alerter=DWC_NON_COOP),
}
"""``[daa] alerting`` names: DAIDALUS v2.0.4's DO_365B_no_SUM.conf with its alerters 1-3."""

_WCV = "hasim.geometry.wellclear_kernel"
"""The well-clear kernels (``compiled``)."""
_VELOCITY_STEP_S = 10.0  # DAIDALUS's ENUProjection: velocities from 10 s of flight


@dataclass(frozen=True)
class DaaParams:
    """``[daa]``: the alerting of the run's DAA ownships (SI units).

    Attributes:
        alerting: the alerting parameters.
        preset: its name (for the outputs).
        projection: ``"local"`` or ``"daidalus"`` (module doc).
        log_range_m: pairs within this horizontal range get rows in the DAA table, m.
        table: keep the DAA table at all (the summary figures are kept either way).
        ownships: who monitors: ``"uas"`` (DO-365's DAA ownships) or ``"all"`` (every
            aircraft, manned ones too: loss of DAA well clear between any two aircraft,
            the DO-365 volume as a separation standard beside the LoS cylinder).
        bands: compute each ownship's guidance bands every instant
            (:mod:`hasim.saa.daa_bands`, ``daa_bands.parquet``).
        bands_params: their parameters (DAIDALUS's DO_365B_no_SUM ones by default).
    """

    alerting: AlertingParams = field(default_factory=lambda: DO_365B_NO_SUM)
    preset: str = "DO_365B_no_SUM"
    projection: Literal["local", "daidalus"] = "local"
    log_range_m: float = 50.0 * NM
    table: bool = True
    ownships: Literal["uas", "all"] = "uas"
    bands: bool = False
    bands_params: BandsParams = DO_365B_BANDS


LOG_COLUMNS: tuple[str, ...] = (
    "t_s", "world", "ownship", "intruder", "alert_level", "raw_alert_level",
    "time_to_volume_1_s", "time_to_volume_2_s", "time_to_volume_3_s", "tau_mod_s", "hmd_m",
    "horizontal_sep_m", "vertical_sep_m", "tcpa_s", "dcpa_m", "lowc",
)  # fmt: skip
"""Columns of the DAA table (slots as indices; the run directory maps them to ids):
times to each level's volume are inf when none within the look-ahead, ``tau_mod_s``
NaN where undefined, as DAIDALUS prints them blank."""


class DaaMonitor:
    """The DAA alerting of one run (module doc); :meth:`update` at every instant."""

    def __init__(
        self,
        state: AircraftState,
        params: DaaParams,
        dt_s: float,
        player: TrackPlayer | None,
        compiled: bool = False,
    ) -> None:
        self.params, self.dt_s, self.player = params, dt_s, player
        self.compiled = compiled  # the well-clear tests by numba (the same bits)
        levels = params.alerting.alerter.levels
        self._dwc = levels[min(1, len(levels) - 1)].volume  # the DAA well clear (loss of it)
        self._dwc_row = np.array(volume_row(self._dwc))  # the same, kernel layout
        real = state.active if player is None else state.active | player.tr.tracked
        # (tracks that start later are real aircraft too)
        own = real if params.ownships == "all" else real & (state.kind == UAS)
        ww, ii = np.nonzero(own)
        n = state.n_aircraft
        jj = np.tile(np.arange(n), ww.size)
        w, i = np.repeat(ww, n), np.repeat(ii, n)
        keep = (i != jj) & real[w, jj]
        self.w, self.i, self.j = w[keep], i[keep], jj[keep]
        # the pairs' rows of the flattened (W * N, 3) state arrays (one take each)
        self._rows_i, self._rows_j = self.w * n + self.i, self.w * n + self.j
        self.own = own
        self.hyst = AlertHysteresis(self.w.size, params.alerting)
        self.last: IntArray = np.full(self.w.size, -1, np.int64)
        k = len(params.alerting.alerter.levels)
        shape = state.active.shape
        self.seconds_at = np.zeros((*shape, k + 1))
        self.first_at = np.full((*shape, k), np.nan)
        self.lowc_s = np.zeros(shape)
        self.lowc_events = np.zeros(shape, np.int64)
        self.first_lowc = np.full(shape, np.nan)
        self.lowc_min_h = np.full(shape, np.inf)  # severity: closest approach while in LoWC
        self.lowc_min_v = np.full(shape, np.inf)
        self._in_lowc = np.zeros(shape, bool)
        self.rows: list[list[np.ndarray]] = []
        self.bands = BandsLog(params.alerting, params.bands_params) if params.bands else None

    def _relative(self, state: AircraftState) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Relative position, velocity and the ownship's velocity per pair (frame of
        the module doc)."""
        w, i, j = self.w, self.i, self.j
        pos, vel = state.pos.reshape(-1, 3), state.vel.reshape(-1, 3)
        fi, fj = self._rows_i, self._rows_j  # faster than state.pos[w, j]
        po, vo = pos.take(fi, axis=0), vel.take(fi, axis=0)
        s = pos.take(fj, axis=0) - po
        v = vel.take(fj, axis=0) - vo
        if self.params.projection != "daidalus" or self.player is None:
            return s, v, vo
        tracked = self.player.tr.tracked
        both = tracked[w, i] & tracked[w, j]
        if not both.any():
            return s, v, vo
        geo, venu = self.player.geodetic(state.t)
        gs, gv, gvo = _daidalus_relative(geo[w, i], venu[w, i], geo[w, j], venu[w, j])
        b = both[:, None]
        return np.where(b, gs, s), np.where(b, gv, v), np.where(b, gvo, vo)

    def update(self, state: AircraftState) -> AircraftState:
        """The state with each ownship's alert level at ``state.t``; accumulates."""
        p = self.params.alerting
        w, i, j = self.w, self.i, self.j
        act = state.active[w, i] & state.active[w, j]
        s, v, v_own = self._relative(state)
        per_ac = np.where(self.own & state.active, 0, -1).astype(np.int64)
        # the intervals once: the raw level and the table use them
        if self.compiled:
            out = level_interval_array(s, v, p)
            intervals = [(out[lv, 0], out[lv, 1]) for lv in range(out.shape[0])]
            raw, alert = self.hyst.step_compiled(out, act, self.last, state.t, w, i, per_ac)
            sc, vc = as_contiguous(np.float64, s, v)
            lowc_pair = act & import_kernels(_WCV).wcv_now(sc, vc, self._dwc_row)
        else:
            intervals = level_intervals(s, v, p)
            raw = np.where(act, raw_levels(intervals, p, self.last), 0)
            alert = np.where(act, self.hyst.update(raw, state.t), 0)
            np.maximum.at(per_ac, (w, i), np.where(act, alert, -1))
            lowc_pair = act & wcv(s, v, self._dwc)
        if self.bands is not None:
            self.bands.update(state.t, w, i, s, v, v_own, act, self.own & state.active, self.last)
        self.last = alert
        lowc = np.zeros(state.active.shape, bool)
        lowc[w[lowc_pair], i[lowc_pair]] = True
        if lowc_pair.any():
            lw, li, ls = w[lowc_pair], i[lowc_pair], s[lowc_pair]
            np.minimum.at(self.lowc_min_h, (lw, li), np.hypot(ls[:, 0], ls[:, 1]))
            np.minimum.at(self.lowc_min_v, (lw, li), np.abs(ls[:, 2]))
        self._accumulate(state.t, per_ac, lowc)
        if self.params.table:
            self._log(state.t, s, v, intervals, act, raw, alert, lowc_pair)
        return state.replace(alert=per_ac.astype(np.int8))

    def _accumulate(self, t: float, per_ac: IntArray, lowc: BoolArray) -> None:
        dt = self.dt_s
        for k in range(self.seconds_at.shape[-1]):
            self.seconds_at[..., k] += np.where(per_ac == k, dt, 0.0)
            if k > 0:
                new = (per_ac >= k) & np.isnan(self.first_at[..., k - 1])
                self.first_at[..., k - 1] = np.where(new, t, self.first_at[..., k - 1])
        self.lowc_s += np.where(lowc, dt, 0.0)
        self.lowc_events += lowc & ~self._in_lowc
        self.first_lowc = np.where(lowc & np.isnan(self.first_lowc), t, self.first_lowc)
        self._in_lowc = lowc

    def _log(
        self, t: float, s: FloatArray, v: FloatArray,
        intervals: list[tuple[FloatArray, FloatArray]], act: BoolArray, raw: IntArray,
        alert: IntArray, lowc: BoolArray,
    ) -> None:  # fmt: skip
        p = self.params.alerting
        hs = np.hypot(s[:, 0], s[:, 1])
        sel = np.flatnonzero(act & (hs <= self.params.log_range_m))
        if sel.size == 0:
            return
        s, v = s[sel], v[sel]
        ttv = []
        for k in range(3):
            if k < len(intervals):
                t_in, t_out = intervals[k][0][sel], intervals[k][1][sel]
                ttv.append(np.where(t_in < t_out, t_in, np.inf))
            else:
                ttv.append(np.full(sel.size, np.nan))
        dthr = self._dwc.dthr_m
        tm = tau_mod(s[:, :2], v[:, :2], dthr)
        vv = np.einsum("ij,ij->i", v[:, :2], v[:, :2])
        sv = np.einsum("ij,ij->i", s[:, :2], v[:, :2])
        tcpa = np.maximum(np.where(vv > 0, -sv / np.where(vv > 0, vv, 1.0), 0.0), 0.0)
        m = s[:, :2] + v[:, :2] * tcpa[:, None]
        self.rows.append([
            np.full(sel.size, t), self.w[sel], self.i[sel], self.j[sel], alert[sel], raw[sel],
            *ttv, np.where(tm < 0, np.nan, tm),
            horizontal_miss_distance(s[:, :2], v[:, :2], p.lookahead_s), hs[sel],
            np.abs(s[:, 2]), tcpa, np.hypot(m[:, 0], m[:, 1]), lowc[sel],
        ])  # fmt: skip

    def table(self) -> dict[str, np.ndarray]:
        """The DAA rows so far, one array per :data:`LOG_COLUMNS` entry."""
        if not self.rows:
            return {c: np.zeros(0) for c in LOG_COLUMNS}
        cols = [np.concatenate(parts) for parts in zip(*self.rows, strict=True)]
        return dict(zip(LOG_COLUMNS, cols, strict=True))


def _daidalus_relative(
    geo_o: FloatArray, venu_o: FloatArray, geo_i: FloatArray, venu_i: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Relative position and velocity (intruder minus ownship) and the ownship's velocity
    in DAIDALUS's frame (tangent at the ownship)."""
    r = DAIDALUS_EARTH_RADIUS_M
    lat0, lon0 = geo_o[:, 0], geo_o[:, 1]

    def project(geo: FloatArray, venu: FloatArray) -> tuple[FloatArray, FloatArray]:
        x, y = latlon_to_tangent_orthographic(geo[:, 0], geo[:, 1], lat0, lon0, radius_m=r)
        bearing = np.arctan2(venu[:, 0], venu[:, 1])
        dist = np.hypot(venu[:, 0], venu[:, 1]) * _VELOCITY_STEP_S
        lat2, lon2 = great_circle_destination(geo[:, 0], geo[:, 1], bearing, dist, radius_m=r)
        x2, y2 = latlon_to_tangent_orthographic(lat2, lon2, lat0, lon0, radius_m=r)
        pos = np.stack([x, y, geo[:, 2]], -1)
        vel = np.stack([(x2 - x) / _VELOCITY_STEP_S, (y2 - y) / _VELOCITY_STEP_S, venu[:, 2]], -1)
        return pos, vel

    po, vo = project(geo_o, venu_o)
    pi, vi = project(geo_i, venu_i)
    return pi - po, vi - vo, vo
