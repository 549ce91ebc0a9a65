"""Safety and performance metrics, accumulated step by step (DESIGN section 7).

- LoS and NMAC *events*: a pair entering the region counts once, until it leaves;
  split by pair type: manned-manned, manned-UAS, UAS-UAS. Time in LoS is summed
  in pair-seconds.
- Per-pair minimum horizontal and vertical separation (every pair in small worlds;
  in large worlds the pairs that came within twice the separation minima).
- Trajectory deviation: time-average of the horizontal distance from the planned
  path (start to destination for manned aircraft, the waypoint polyline for UAS),
  and the extra path length (flown minus progress along the plan).
- UAS flight time: from the start until the last waypoint is reached.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.geometry.pruning import pairs_within
from hasim.geometry.track import track_offsets
from hasim.kernels import as_contiguous
from hasim.sim.params import SimParams
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "PAIR_TYPES",
    "MetricsAccumulator",
    "MetricsSummary",
    "polyline_distance",
    "polyline_offsets",
]

PAIR_TYPES: tuple[str, ...] = ("manned_manned", "manned_uas", "uas_uas")
"""Pair type index = kind_i + kind_j (MANNED = 0, UAS = 1)."""


def polyline_offsets(p: FloatArray, verts: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Horizontal distance, foot arc length and height above the plan, all m.

    The foot is the horizontally closest point of the polyline (its vertices' heights
    interpolated linearly along each segment); the height is ``p_z`` minus the foot's.

    Args:
        p: (..., 3) points.
        verts: (..., K+1, 3) polyline vertices (repeated vertices give empty segments).

    Returns:
        (distance, progress, height): the smallest horizontal distance to any segment,
        the along-path (horizontal) distance from the first vertex to that foot, and the
        point's height above the foot (negative below).
    """
    t = track_offsets(p, verts)
    return t.distance, t.progress, t.height


def polyline_distance(p: FloatArray, verts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Horizontal distance (m) from points to polylines and the arc length (m) of the foot
    (:func:`polyline_offsets` without the height)."""
    dist, prog, _ = polyline_offsets(p, verts)
    return dist, prog


@dataclass(frozen=True, slots=True)
class MetricsSummary:
    """Accumulated metrics (arrays over worlds; SI units).

    Attributes:
        los_events: (W, 3) LoS events by pair type (see :data:`PAIR_TYPES`).
        nmac_events: (W, 3) NMAC events by pair type.
        time_in_los_s: (W, 3) pair-seconds in LoS by pair type.
        pair_w, pair_i, pair_j: (P,) the tracked pairs.
        pair_min_h_m, pair_min_v_m: (P,) their minimum horizontal / vertical separation.
        pair_los_events, pair_nmac_events: (P,) events of each tracked pair.
        deviation_m: (W, N) time-averaged horizontal distance from the plan.
        vertical_deviation_m: (W, N) time-averaged height difference from the plan
            (absolute, at the horizontally closest point; :func:`polyline_offsets`).
        extra_path_m: (W, N) flown distance minus progress along the plan.
        flown_m: (W, N) flown distance.
        uas_flight_time_s: (W, N) time to reach the last waypoint (NaN if not reached).
        altitude_clips: (W, N) steps clipped at the altitude box.
        active_time_s: (W, N) time each aircraft was active.
    """

    los_events: IntArray
    nmac_events: IntArray
    time_in_los_s: FloatArray
    pair_w: IntArray
    pair_i: IntArray
    pair_j: IntArray
    pair_min_h_m: FloatArray
    pair_min_v_m: FloatArray
    pair_los_events: IntArray
    pair_nmac_events: IntArray
    deviation_m: FloatArray
    vertical_deviation_m: FloatArray
    extra_path_m: FloatArray
    flown_m: FloatArray
    uas_flight_time_s: FloatArray
    altitude_clips: IntArray
    active_time_s: FloatArray

    def world(self, w: int) -> MetricsSummary:
        """World ``w`` alone (W = 1): its rows and its pairs (``pair_w`` 0)."""
        sel = self.pair_w == w
        pairs = {
            f.name: getattr(self, f.name)[sel].copy()
            for f in dataclasses.fields(self)
            if f.name.startswith("pair_")
        }
        pairs["pair_w"] = np.zeros_like(pairs["pair_w"])
        rows = {
            f.name: getattr(self, f.name)[w : w + 1].copy()
            for f in dataclasses.fields(self)
            if not f.name.startswith("pair_")
        }
        return MetricsSummary(**pairs, **rows)


class _SparsePairs:
    """Sorted pair keys with running minima (large worlds); vectorised merge."""

    def __init__(self) -> None:
        self.keys = np.empty(0, np.int64)
        self.min_h = np.empty(0)
        self.min_v = np.empty(0)
        self.los = np.empty(0, np.int64)
        self.nmac = np.empty(0, np.int64)

    def merge(self, keys: IntArray, h: FloatArray, v: FloatArray) -> IntArray:
        """Fold in this step's values; return the positions of ``keys`` in the table."""
        pos = np.searchsorted(self.keys, keys)
        found = pos < self.keys.size
        found[found] = self.keys[pos[found]] == keys[found]
        if not np.all(found):
            new = keys[~found]  # sorted and unique, as ``keys`` is
            at = np.searchsorted(self.keys, new)
            self.keys = np.insert(self.keys, at, new)
            self.min_h = np.insert(self.min_h, at, np.inf)
            self.min_v = np.insert(self.min_v, at, np.inf)
            self.los = np.insert(self.los, at, 0)
            self.nmac = np.insert(self.nmac, at, 0)
            pos = np.searchsorted(self.keys, keys)
        self.min_h[pos] = np.minimum(self.min_h[pos], h)
        self.min_v[pos] = np.minimum(self.min_v[pos], v)
        return pos


class MetricsAccumulator:
    """Accumulates :class:`MetricsSummary` over the steps of one simulation."""

    def __init__(self, state: AircraftState, plan: FlightPlan, params: SimParams) -> None:
        w, n = state.n_worlds, state.n_aircraft
        self.params = params
        self.n = n
        self.kind = state.kind.astype(np.int64)
        self.verts = plan.polyline()
        self.dense = n <= params.dense_pair_limit
        self.kernels: Any = None  # the compiled kernels (hasim.sim.metrics_kernel)
        if params.kernels == "compiled":
            from hasim.kernels import import_kernels

            self.kernels = import_kernels("hasim.sim.metrics_kernel")
            (self.verts,) = as_contiguous(np.float64, self.verts)
            p = params  # fold_pairs' distances: proximity (twice the minima), LoS, NMAC
            self._pair_limits = np.array(
                [2 * p.los_h_m, 2 * p.los_v_m, p.los_h_m, p.los_v_m, p.nmac_h_m, p.nmac_v_m]
            )
        self.los_events = np.zeros((w, 3), np.int64)
        self.nmac_events = np.zeros((w, 3), np.int64)
        self.time_in_los = np.zeros((w, 3))
        self.prev_los = np.empty(0, np.int64)
        self.prev_nmac = np.empty(0, np.int64)
        if self.dense:
            iu, ju = np.triu_indices(n, 1)
            self.iu, self.ju = iu, ju
            self.min_h = np.full((w, iu.size), np.inf)
            self.min_v = np.full((w, iu.size), np.inf)
            self.pair_los = np.zeros((w, iu.size), np.int64)
            self.pair_nmac = np.zeros((w, iu.size), np.int64)
        else:
            self.sparse = _SparsePairs()
        self.dev_sum = np.zeros((w, n))
        self.vdev_sum = np.zeros((w, n))
        self.active_time = np.zeros((w, n))
        self.flown = np.zeros((w, n))
        self.clips = np.zeros((w, n), np.int64)
        self.uas_time = np.full((w, n), np.nan)
        self.in_los = np.zeros((w, n), bool)
        self.update_pairs(state, dt=0.0)

    def _keys(self, w: IntArray, i: IntArray, j: IntArray) -> IntArray:
        return (w * self.n + i) * self.n + j

    def update_pairs(self, state: AircraftState, dt: float) -> None:
        """Separation metrics at the state's instant (LoS/NMAC events, minima)."""
        p = self.params
        if self.dense:
            d = state.pos[:, self.ju, :] - state.pos[:, self.iu, :]
            h = np.hypot(d[..., 0], d[..., 1])
            v = np.abs(d[..., 2])
            both = state.active[:, self.iu] & state.active[:, self.ju]
            self.min_h = np.where(both, np.minimum(self.min_h, h), self.min_h)
            self.min_v = np.where(both, np.minimum(self.min_v, v), self.min_v)
            los = both & (h < p.los_h_m) & (v < p.los_v_m)
            pw, pk = np.nonzero(los)
            pi, pj = self.iu[pk], self.ju[pk]
            hh, vv = h[pw, pk], v[pw, pk]
        elif self.kernels is not None:
            self._fold_pairs_compiled(state, dt)
            return
        else:
            pw, pi, pj = pairs_within(state.pos, state.active, 2 * p.los_h_m, 2 * p.los_v_m)
            d = state.pos[pw, pj] - state.pos[pw, pi]
            hh = np.hypot(d[:, 0], d[:, 1])
            vv = np.abs(d[:, 2])
            slot = self.sparse.merge(self._keys(pw, pi, pj), hh, vv)
            los = (hh < p.los_h_m) & (vv < p.los_v_m)
            pw, pi, pj, hh, vv, slot = pw[los], pi[los], pj[los], hh[los], vv[los], slot[los]
        ptype = self.kind[pw, pi] + self.kind[pw, pj]
        keys = self._keys(pw, pi, pj)
        new_los = ~np.isin(keys, self.prev_los, assume_unique=True)
        np.add.at(self.los_events, (pw[new_los], ptype[new_los]), 1)
        np.add.at(self.time_in_los, (pw, ptype), dt)
        nm = (hh < p.nmac_h_m) & (vv < p.nmac_v_m)
        new_nmac = nm & ~np.isin(keys, self.prev_nmac, assume_unique=True)
        np.add.at(self.nmac_events, (pw[new_nmac], ptype[new_nmac]), 1)
        if self.dense:
            self.pair_los[pw[new_los], pk[new_los]] += 1
            self.pair_nmac[pw[new_nmac], pk[new_nmac]] += 1
        else:
            np.add.at(self.sparse.los, slot[new_los], 1)
            np.add.at(self.sparse.nmac, slot[new_nmac], 1)
        self.prev_los = np.sort(keys)
        self.prev_nmac = np.sort(keys[nm])
        self.in_los = np.zeros_like(self.in_los)
        self.in_los[pw, pi] = True
        self.in_los[pw, pj] = True

    def _fold_pairs_compiled(self, state: AircraftState, dt: float) -> None:
        """:meth:`update_pairs` of large worlds by :func:`hasim.sim.metrics_kernel.fold_pairs`."""
        sp = self.sparse
        table, self.prev_los, self.prev_nmac, self.in_los = self.kernels.fold_pairs(
            *as_contiguous(np.float64, state.pos), *as_contiguous(bool, state.active),
            self.kind, self._pair_limits, float(dt), (sp.keys, sp.min_h, sp.min_v, sp.los, sp.nmac),
            self.prev_los, self.prev_nmac, self.los_events, self.nmac_events, self.time_in_los,
        )  # fmt: skip
        sp.keys, sp.min_h, sp.min_v, sp.los, sp.nmac = table

    def update(
        self,
        prev: AircraftState,
        state: AircraftState,
        clipped: BoolArray,
        uas_done: BoolArray,
        dt: float,
    ) -> None:
        """Fold in one step from ``prev`` to ``state``."""
        moved = prev.active
        if self.kernels is not None and not self.dense:  # one compiled call, the same bits
            sp = self.sparse
            table, self.prev_los, self.prev_nmac, self.in_los = self.kernels.fold_step(
                *as_contiguous(np.float64, prev.pos, state.pos), *as_contiguous(bool, moved),
                self.verts, float(dt), float(state.t),
                (self.flown, self.active_time, self.dev_sum, self.vdev_sum, self.uas_time,
                 self.clips),
                *as_contiguous(bool, clipped, uas_done, state.active), self.kind,
                self._pair_limits, (sp.keys, sp.min_h, sp.min_v, sp.los, sp.nmac),
                self.prev_los, self.prev_nmac,
                (self.los_events, self.nmac_events, self.time_in_los),
            )  # fmt: skip
            sp.keys, sp.min_h, sp.min_v, sp.los, sp.nmac = table
            return
        if self.kernels is None:
            step = np.linalg.norm(state.pos - prev.pos, axis=-1)
            self.flown += np.where(moved, step, 0.0)
            self.active_time += np.where(moved, dt, 0.0)
            dist, _, dz = polyline_offsets(state.pos, self.verts)
            self.dev_sum += np.where(moved, dist * dt, 0.0)
            self.vdev_sum += np.where(moved, np.abs(dz) * dt, 0.0)
        else:
            self.kernels.fold_aircraft(
                *as_contiguous(np.float64, prev.pos, state.pos), *as_contiguous(bool, moved),
                self.verts, float(dt), self.flown, self.active_time, self.dev_sum, self.vdev_sum,
            )  # fmt: skip
        self.clips += clipped
        self.uas_time = np.where(uas_done & np.isnan(self.uas_time), state.t, self.uas_time)
        self.update_pairs(state, dt)

    def summary(self, final: AircraftState, t0: float) -> MetricsSummary:
        """The accumulated metrics (``t0``: start time, for the UAS flight time)."""
        _, prog = polyline_distance(final.pos, self.verts)
        done = ~np.isnan(self.uas_time)
        total = np.sum(np.linalg.norm(np.diff(self.verts[..., :2], axis=-2), axis=-1), axis=-1)
        prog = np.where(done, total, prog)
        if self.dense:
            w_idx, k_idx = np.nonzero(np.isfinite(self.min_h))
            pw, pi, pj = w_idx, self.iu[k_idx], self.ju[k_idx]
            mh, mv = self.min_h[w_idx, k_idx], self.min_v[w_idx, k_idx]
            pl, pn = self.pair_los[w_idx, k_idx], self.pair_nmac[w_idx, k_idx]
        else:
            s = self.sparse
            pw, rem = np.divmod(s.keys, self.n * self.n)
            pi, pj = np.divmod(rem, self.n)
            mh, mv, pl, pn = s.min_h, s.min_v, s.los, s.nmac
        return MetricsSummary(
            los_events=self.los_events.copy(),
            nmac_events=self.nmac_events.copy(),
            time_in_los_s=self.time_in_los.copy(),
            pair_w=pw.astype(np.int64),
            pair_i=pi.astype(np.int64),
            pair_j=pj.astype(np.int64),
            pair_min_h_m=mh.copy(),
            pair_min_v_m=mv.copy(),
            pair_los_events=pl.astype(np.int64),
            pair_nmac_events=pn.astype(np.int64),
            deviation_m=self.dev_sum / np.where(self.active_time > 0, self.active_time, 1.0),
            vertical_deviation_m=self.vdev_sum
            / np.where(self.active_time > 0, self.active_time, 1.0),
            extra_path_m=self.flown - prog,
            flown_m=self.flown.copy(),
            uas_flight_time_s=self.uas_time - t0,
            altitude_clips=self.clips.copy(),
            active_time_s=self.active_time.copy(),
        )
