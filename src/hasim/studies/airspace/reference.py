"""The reference run of an airspace world and its manned-UAS encounters (issue 14).

The reference flies the seed's traffic with nobody resolving (:func:`reference_inputs`:
every manned aircraft level-0, straight to its destination; no sense and avoid; UAS
on their waypoints). :class:`ReferenceScan` records it and finds the (manned, UAS)
pairs that come within the pilots' distance horizon (3D) or the UAS's protected zone,
with their window and each aircraft's reference track (:func:`simplify`); what a
run's tracker needs of a world is a small :class:`WorldReference`, kept by a
:class:`ReferenceMemo` because the modes and resolvers of one seed share it. The
figures of the run are :mod:`hasim.studies.airspace.interaction`.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.dynamics.state import MANNED, UAS, AircraftState, FlightPlan
from hasim.kernels import as_contiguous
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.sim.params import SimParams
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import nm_to_m

__all__ = [
    "POST_S",
    "SAMPLE_S",
    "SIMPLIFY_TOL_M",
    "InteractionParams",
    "ReferenceMemo",
    "ReferenceScan",
    "WorldReference",
    "reference_inputs",
    "simplify",
]

SAMPLE_S: float = 5.0
"""Period of the reference positions kept for the manned reference tracks, s."""
SIMPLIFY_TOL_M: float = 5.0
"""The reference tracks keep the vertices that matter to within this distance, m
(:func:`simplify`): far below the 0.1 nm (185 m) and 100 ft (30 m) off-track limits."""
POST_S: float = 300.0
"""Window after the reference's last instant inside, s (the pilots' return to clearance)."""


@dataclass(frozen=True)
class InteractionParams:
    """The volumes of the encounter definition and of the figures (SI).

    Attributes:
        horizon_m: the pilots' distance horizon (3D), m.
        zone_h_m, zone_v_m: the UAS's protected ellipsoid's semi-axes, m.
        los_h_m, los_v_m, nmac_h_m, nmac_v_m: separation minima, m.
        pre_s, post_s: the window before and after the reference's time inside, s.
        dt_s: step, s.
    """

    horizon_m: float
    zone_h_m: float
    zone_v_m: float
    los_h_m: float
    los_v_m: float
    nmac_h_m: float
    nmac_v_m: float
    pre_s: float
    post_s: float
    dt_s: float

    @classmethod
    def of(cls, params: SimParams, horizon_nm: float) -> InteractionParams:
        """From a run's parameters and its pilots' horizon (the SAA look-ahead before)."""
        return cls(
            horizon_m=nm_to_m(horizon_nm),
            zone_h_m=params.saa.r_h_m,
            zone_v_m=params.saa.r_v_m,
            los_h_m=params.los_h_m,
            los_v_m=params.los_v_m,
            nmac_h_m=params.nmac_h_m,
            nmac_v_m=params.nmac_v_m,
            pre_s=params.saa.lookahead_s,
            post_s=POST_S,
            dt_s=params.dt_s,
        )


def reference_inputs(params: SimParams, state: AircraftState) -> tuple[SimParams, PilotSet]:
    """The reference run's parameters and pilots: no sense and avoid, no DO-365 monitor
    (it moves nobody: ``daa`` is not in the reference's key either), and every manned
    aircraft flown by level-0 (straight to its destination); the rest as the run's."""
    pilots = PilotSet((Level0(),), np.where(state.kind == MANNED, 0, -1).astype(np.int64))
    return dataclasses.replace(params, saa_equipped="none", daa=None), pilots


def simplify(line: FloatArray, tol_m: float, kernels: Any = None) -> FloatArray:
    """The vertices of a polyline that matter (Ramer-Douglas-Peucker, 3D, tolerance m).

    Every dropped vertex lies within ``tol_m`` of the kept polyline's segment that
    spans it, so distances to the result differ from distances to ``line`` by at most
    ``tol_m``. The first and last vertex are kept. The dot products and norms are
    written out term by term (no BLAS, whose summation order and fused multiply-adds
    vary with the machine), so the kernel (``kernels``:
    :mod:`hasim.studies.airspace.encounter_kernel`, or None: numpy) keeps the same
    vertices.
    """
    n = line.shape[0]
    if n <= 2:
        return line
    if kernels is not None:
        kept: FloatArray = line[kernels.simplify_keep(as_contiguous(np.float64, line)[0], tol_m)]
        return kept
    keep = np.zeros(n, bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        s0, s1, s2 = (float(x) for x in line[b] - line[a])
        rel = line[a + 1 : b] - line[a]
        length2 = s0 * s0 + s1 * s1 + s2 * s2
        dot = rel[:, 0] * s0 + rel[:, 1] * s1 + rel[:, 2] * s2
        u = np.clip(dot / length2, 0.0, 1.0) if length2 > 0 else np.zeros(b - a - 1)
        q0, q1, q2 = rel[:, 0] - u * s0, rel[:, 1] - u * s1, rel[:, 2] - u * s2
        d = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        k = int(np.argmax(d))
        if d[k] > tol_m:
            keep[a + 1 + k] = True
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    out: FloatArray = line[keep]
    return out


def _polylines(
    t: FloatArray, pos: FloatArray, w: IntArray, a: IntArray, lo: FloatArray, hi: FloatArray
) -> list[FloatArray]:
    """Each aircraft's samples (``pos`` (T, W, A, 3) at times ``t``) over [lo, hi], with
    one sample beyond each end (at least two vertices)."""
    first = np.clip(np.searchsorted(t, lo, side="left") - 1, 0, t.size - 1)
    last = np.clip(np.searchsorted(t, hi, side="right"), 0, t.size - 1)
    last = np.minimum(np.maximum(last, first + 1), t.size - 1)
    return [pos[f : e + 1, wi, ai] for f, e, wi, ai in zip(first, last, w, a, strict=True)]


def _reference_tracks(
    ref: ReferenceScan, w: IntArray, a: IntArray, lo: FloatArray, hi: FloatArray
) -> list[FloatArray]:
    """The reference polyline of each aircraft (w, a) over its window [lo, hi]: UAS from
    every step's positions, manned aircraft from the :data:`SAMPLE_S` samples."""
    tracks: list[FloatArray] = [np.empty((0, 3))] * w.size
    uas = np.isin(a, ref.uas_cols)
    col = np.searchsorted(ref.uas_cols, a)
    (t_m, pos_m), (t_u, pos_u) = ref.stacked()
    for sel, t, pos, cols in ((~uas, t_m, pos_m, a), (uas, t_u, pos_u, col)):
        k = np.flatnonzero(sel)
        if k.size:
            lines = _polylines(t, pos, w[k], cols[k], lo[k], hi[k])
            for j, line in zip(k, lines, strict=True):
                tracks[j] = simplify(line, SIMPLIFY_TOL_M, ref.kernels)
    return tracks


class ReferenceScan:
    """Finds the encounters on reference trajectories (a Recorder called every step).

    Dense over (world, aircraft slot, UAS column): the UAS columns are the slots that
    hold a UAS in any world; a pair counts where the slot is a manned aircraft and the
    column a UAS of that world.

    Attributes:
        uas_cols: (U,) the UAS columns.
        valid: (W, N, U) the (manned, UAS) pairs.
        t_in, t_out: (W, N, U) first and last time inside the encounter volume, s (NaN).
        min_sep: (W, N, U) the reference's minimum normalised separation ``max(h/D, v/H)``.
        level: (W, N) aircraft that start level with a plan to their own level.
        samples, sample_t: positions (W, N, 3) every :data:`SAMPLE_S`, and their times.
        uas_samples, uas_t: the UAS columns' positions (W, U, 3) every step (their
            tracks turn at waypoints; the manned reference tracks are straight).
    """

    def __init__(
        self, state: AircraftState, plan: FlightPlan, p: InteractionParams, kernels: Any = None
    ) -> None:
        self.every_s = p.dt_s
        self.p = p
        self.kernels = kernels  # hasim.studies.airspace.encounter_kernel, or None: numpy
        self.vol = np.array([p.horizon_m, p.zone_h_m, p.zone_v_m, p.los_h_m, p.los_v_m])
        self.uas_cols = np.flatnonzero(np.any(state.kind == UAS, axis=0))
        col_uas = state.kind[:, self.uas_cols] == UAS
        manned = (state.kind == MANNED) & state.active
        self.valid = manned[:, :, None] & (col_uas & state.active[:, self.uas_cols])[:, None, :]
        shape = self.valid.shape
        self.t_in, self.t_out = np.full(shape, np.nan), np.full(shape, np.nan)
        self.min_sep = np.full(shape, np.inf)
        climb = np.abs(plan.final_target()[..., 2] - plan.start[..., 2])
        self.level = (np.abs(state.vel[..., 2]) < 1e-9) & (climb < 1.0)
        self.sample_every = max(1, round(SAMPLE_S / p.dt_s))
        self.samples: list[FloatArray] = []
        self.sample_t: list[float] = []
        self.uas_samples: list[FloatArray] = []
        self.uas_t: list[float] = []
        self.calls = 0
        self._stacked: (
            tuple[tuple[int, int], tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
            | None
        ) = None

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Fold in one instant."""
        p = self.p
        if self.calls % self.sample_every == 0:
            self.samples.append(state.pos.copy())
            self.sample_t.append(state.t)
        uas_pos = state.pos[:, self.uas_cols]
        self.uas_samples.append(uas_pos)
        self.uas_t.append(state.t)
        self.calls += 1
        if self.kernels is not None:
            (pos,), (active,) = (
                as_contiguous(np.float64, state.pos),
                as_contiguous(bool, state.active),
            )
            self.kernels.scan_reference(
                pos, active, float(state.t), self.uas_cols, self.valid, self.vol,
                self.t_in, self.t_out, self.min_sep,
            )  # fmt: skip
            return
        d = uas_pos[:, None, :, :] - state.pos[:, :, None, :]  # (W, N, U, 3)
        h, v = np.hypot(d[..., 0], d[..., 1]), np.abs(d[..., 2])
        both = self.valid & state.active[:, :, None] & state.active[:, self.uas_cols][:, None, :]
        zone = (h / p.zone_h_m) ** 2 + (v / p.zone_v_m) ** 2 <= 1.0
        inside = both & ((np.hypot(h, v) <= p.horizon_m) | zone)
        self.t_in[...] = np.where(inside & np.isnan(self.t_in), state.t, self.t_in)
        self.t_out[...] = np.where(inside, state.t, self.t_out)
        sep = np.maximum(h / p.los_h_m, v / p.los_v_m)
        self.min_sep[...] = np.where(both, np.minimum(self.min_sep, sep), self.min_sep)

    def stacked(self) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
        """``((sample_t, samples), (uas_t, uas_samples))`` as arrays ((T,), (T, W, A, 3)),
        stacked once for every world's :meth:`world_reference` (again after more steps)."""
        n = (len(self.sample_t), len(self.uas_t))
        if self._stacked is None or self._stacked[0] != n:
            self._stacked = (
                n,
                (np.asarray(self.sample_t), np.stack(self.samples)),
                (np.asarray(self.uas_t), np.stack(self.uas_samples)),
            )
        return self._stacked[1], self._stacked[2]

    def close(self) -> None:
        """Nothing to write."""

    def abort(self) -> None:
        """Nothing to remove."""

    def world_reference(self, w: int) -> WorldReference:
        """What a tracker needs of world ``w``: its encounters and their reference tracks."""
        m, c = np.nonzero(self.valid[w] & ~np.isnan(self.t_in[w]))  # sorted by (m, column)
        u = self.uas_cols[c]
        t_in, t_out = self.t_in[w, m, c], self.t_out[w, m, c]
        lo, hi = t_in - self.p.pre_s, t_out + self.p.post_s
        ww = np.full(m.size, w)
        return WorldReference(
            m=m.astype(np.int64),
            u=u.astype(np.int64),
            t_in=t_in,
            t_out=t_out,
            min_sep=self.min_sep[w, m, c],
            manned_level=self.level[w, m],
            tracks_m=tuple(_reference_tracks(self, ww, m, lo, hi)),
            tracks_u=tuple(_reference_tracks(self, ww, u, lo, hi)),
        )


@dataclass(frozen=True)
class WorldReference:
    """The encounters of one world's reference run (a few kB; :class:`ReferenceMemo`).

    Attributes:
        m, u: (E,) manned and UAS slots of each encounter, sorted by (m, u).
        t_in, t_out: (E,) first and last time inside the encounter volume, s.
        min_sep: (E,) the reference's minimum normalised separation.
        manned_level: (E,) the manned aircraft cruises at its destination's level.
        tracks_m, tracks_u: each aircraft's simplified reference polyline over its
            encounter's window (:func:`simplify`).
    """

    m: IntArray
    u: IntArray
    t_in: FloatArray
    t_out: FloatArray
    min_sep: FloatArray
    manned_level: BoolArray
    tracks_m: tuple[FloatArray, ...]
    tracks_u: tuple[FloatArray, ...]


class ReferenceMemo:
    """A bounded memo of :class:`WorldReference` s by key (least recently used out).

    The reference of a world depends on its traffic only, not on the mode or the
    resolver, so the nine cells of a responsibility study share it; a worker keeps
    the ones it computed. A memo of a pure function: a hit gives the same bits as the
    computation (tested), it only saves the time.
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._items: OrderedDict[str, WorldReference] = OrderedDict()

    def get(self, key: str | None) -> WorldReference | None:
        """The reference stored under ``key`` (None: not stored, or no key)."""
        if key is None or key not in self._items:
            return None
        self._items.move_to_end(key)
        return self._items[key]

    def put(self, key: str | None, ref: WorldReference) -> None:
        """Store ``ref`` under ``key`` (no key: nothing stored)."""
        if key is None:
            return
        self._items[key] = ref
        self._items.move_to_end(key)
        while len(self._items) > self.size:
            self._items.popitem(last=False)
