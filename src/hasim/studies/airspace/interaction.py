"""Manned-UAS encounters and their figures (issue 14, items 1-2; docs/responsibility.md).

Whole-airspace averages drown the manned-UAS signal in manned-manned avoidance, and a
LoS count of zero ranks nothing. These figures are per **encounter**:

* **Definition.** On the seed's *reference* trajectories, every manned aircraft flying
  level-0 (straight to its destination) and every UAS its waypoints, nobody resolving
  (:func:`reference_inputs`), a (manned, UAS) pair is an encounter when it comes within
  the pilots' distance horizon (3D distance ``<= horizon``) or the UAS's protected zone
  (the SAA ellipsoid, ``(h / R_h)^2 + (v / R_v)^2 <= 1``). The reference depends on the
  traffic only, so the same encounters exist in every mode and with every resolver:
  the modes are compared encounter by encounter (paired by seed and pair). Its window
  is ``[t_in - pre_s, t_out + post_s]`` around the reference's first and last instant
  inside (``pre_s`` the SAA look-ahead, ``post_s`` 300 s for the return to the clearance).
* **Figures of the run** (:class:`EncounterTracker`). Over the whole run, while both
  fly: the minimum horizontal and vertical separation, the minimum normalised
  separation ``s = max(h / D, v / H)`` (LoS minima D, H: LoS iff ``s < 1``), the
  intrusion ``max(0, 1 - min s)``, LoS and NMAC, the time in LoS and in the UAS zone.
  Within the window, for each of the two aircraft: the largest horizontal and vertical
  distance from its *reference track* (the polyline of its reference positions, sampled
  every :data:`SAMPLE_S`; :func:`hasim.sim.metrics.polyline_offsets`) and its time off
  that track (more than 0.1 nm or 100 ft from it), the time its manoeuvre takes, and
  the two planes in one number, ``max(h / D, v / H)`` (``*_deviation_norm``). The
  reference track is the aircraft undisturbed: a UAS on its waypoints, a manned
  aircraft on its start heading and climb. Trained pilots fly back to their planned
  track instead (docs/pilots.md), which is the same line for aircraft that cruise at
  their destination's level; for the others (``manned_level`` false in the rows) the
  climb profiles differ and their vertical deviation includes the difference.

Both trackers are :class:`~hasim.sim.recorder.Recorder` s called every step, vectorised
over the (world, manned, UAS) pairs of a batch; a world that has ended (all inactive)
stops counting.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.dynamics.state import MANNED, UAS, AircraftState, FlightPlan
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.sim.metrics import polyline_offsets
from hasim.sim.params import SimParams
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import ft_to_m, m_to_ft, m_to_nm, nm_to_m

__all__ = [
    "OFF_TRACK_H_M",
    "OFF_TRACK_V_M",
    "POST_S",
    "SAMPLE_S",
    "SIMPLIFY_TOL_M",
    "EncounterTracker",
    "InteractionParams",
    "ReferenceScan",
    "encounter_figures",
    "encounter_tracker",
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
OFF_TRACK_H_M: float = nm_to_m(0.1)
"""Horizontal distance from the planned track beyond which an aircraft is off it, m."""
OFF_TRACK_V_M: float = ft_to_m(100.0)
"""Vertical distance from the planned track beyond which an aircraft is off it, m."""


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
    """The reference run's parameters and pilots: no sense and avoid, and every manned
    aircraft flown by level-0 (straight to its destination); the rest as the run's."""
    pilots = PilotSet((Level0(),), np.where(state.kind == MANNED, 0, -1).astype(np.int64))
    return dataclasses.replace(params, saa_equipped="none"), pilots


def encounter_tracker(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    horizon_nm: float,
    durations_s: Sequence[float],
) -> EncounterTracker:
    """Simulate the reference of every world (:func:`reference_inputs`), find its
    encounters, and return the tracker of their figures for the run itself."""
    from hasim.sim.engine import simulate_worlds

    p = InteractionParams.of(params, horizon_nm)
    ref = ReferenceScan(state, plan, p)
    ref_params, ref_pilots = reference_inputs(params, state)
    rng = np.random.default_rng(0)  # level-0 draws nothing
    simulate_worlds(state, plan, ref_params, ref_pilots, rng, durations_s, ref)
    return EncounterTracker(ref, p)


def simplify(line: FloatArray, tol_m: float) -> FloatArray:
    """The vertices of a polyline that matter (Ramer-Douglas-Peucker, 3D, tolerance m).

    Every dropped vertex lies within ``tol_m`` of the kept polyline's segment that
    spans it, so distances to the result differ from distances to ``line`` by at most
    ``tol_m``. The first and last vertex are kept.
    """
    n = line.shape[0]
    if n <= 2:
        return line
    keep = np.zeros(n, bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = line[b] - line[a]
        rel = line[a + 1 : b] - line[a]
        length2 = float(seg @ seg)
        u = np.clip(rel @ seg / length2, 0.0, 1.0) if length2 > 0 else np.zeros(b - a - 1)
        d = np.linalg.norm(rel - u[:, None] * seg, axis=1)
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
    for sel, t, pos, cols in (
        (~uas, ref.sample_t, ref.samples, a),
        (uas, ref.uas_t, ref.uas_samples, col),
    ):
        k = np.flatnonzero(sel)
        if k.size:
            lines = _polylines(np.asarray(t), np.stack(pos), w[k], cols[k], lo[k], hi[k])
            for j, line in zip(k, lines, strict=True):
                tracks[j] = simplify(line, SIMPLIFY_TOL_M)
    return tracks


def _separation(
    state: AircraftState, w: IntArray, m: IntArray, u: IntArray
) -> tuple[FloatArray, FloatArray, BoolArray]:
    d = state.pos[w, u] - state.pos[w, m]
    both: BoolArray = state.active[w, m] & state.active[w, u]
    return np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2]), both


class ReferenceScan:
    """Finds the encounters on reference trajectories (a Recorder called every step).

    Attributes:
        w, m, u: (P,) every (world, manned slot, UAS slot) pair of the state.
        level: (W, N) aircraft that start level with a plan to their own level.
        samples, sample_t: positions (W, N, 3) every :data:`SAMPLE_S`, and their times.
        uas_cols, uas_samples, uas_t: the UAS slots' positions (W, U, 3) every step
            (their tracks turn at waypoints; the manned reference tracks are straight).
        t_in, t_out: (P,) first and last time inside the encounter volume, s (NaN: never).
        min_sep: (P,) the reference's minimum normalised separation ``max(h/D, v/H)``.
    """

    def __init__(self, state: AircraftState, plan: FlightPlan, p: InteractionParams) -> None:
        self.every_s = p.dt_s
        self.p = p
        ww, mm, uu = [], [], []
        for w in range(state.n_worlds):
            man = np.flatnonzero((state.kind[w] == MANNED) & state.active[w])
            uas = np.flatnonzero((state.kind[w] == UAS) & state.active[w])
            ww.append(np.full(man.size * uas.size, w))
            mm.append(np.repeat(man, uas.size))
            uu.append(np.tile(uas, man.size))
        self.w, self.m, self.u = (np.concatenate(x).astype(np.int64) for x in (ww, mm, uu))
        self.t_in = np.full(self.w.size, np.nan)
        self.t_out = np.full(self.w.size, np.nan)
        self.min_sep = np.full(self.w.size, np.inf)
        climb = np.abs(plan.final_target()[..., 2] - plan.start[..., 2])
        self.level = (np.abs(state.vel[..., 2]) < 1e-9) & (climb < 1.0)  # (W, N) cruising
        self.sample_every = max(1, round(SAMPLE_S / p.dt_s))
        self.samples: list[FloatArray] = []  # (W, N, 3) positions every SAMPLE_S
        self.sample_t: list[float] = []
        self.uas_cols = np.flatnonzero(np.any(state.kind == UAS, axis=0))
        self.uas_samples: list[FloatArray] = []  # (W, U, 3) UAS positions every step
        self.uas_t: list[float] = []
        self.calls = 0

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Fold in one instant."""
        p = self.p
        if self.calls % self.sample_every == 0:
            self.samples.append(state.pos.copy())
            self.sample_t.append(state.t)
        self.uas_samples.append(state.pos[:, self.uas_cols])
        self.uas_t.append(state.t)
        self.calls += 1
        h, v, both = _separation(state, self.w, self.m, self.u)
        zone = (h / p.zone_h_m) ** 2 + (v / p.zone_v_m) ** 2 <= 1.0
        inside = both & ((np.hypot(h, v) <= p.horizon_m) | zone)
        self.t_in = np.where(inside & np.isnan(self.t_in), state.t, self.t_in)
        self.t_out = np.where(inside, state.t, self.t_out)
        sep = np.maximum(h / p.los_h_m, v / p.los_v_m)
        self.min_sep = np.where(both, np.minimum(self.min_sep, sep), self.min_sep)

    def close(self) -> None:
        """Nothing to write."""

    def abort(self) -> None:
        """Nothing to remove."""

    def encounters(self, world: int | None = None) -> IntArray:
        """Indices of the pairs that are encounters (of one world, or of all)."""
        hit = ~np.isnan(self.t_in)
        if world is not None:
            hit &= self.w == world
        return np.flatnonzero(hit)


class EncounterTracker:
    """The figures of the encounters in a run (a Recorder called every step).

    Args:
        ref: the reference scan of the same worlds (its encounters are tracked, and its
            positions give the reference tracks).
        p: the volumes.
    """

    def __init__(self, ref: ReferenceScan, p: InteractionParams) -> None:
        self.every_s = p.dt_s
        self.p = p
        k = ref.encounters()
        self.k = k
        self.w, self.m, self.u = ref.w[k], ref.m[k], ref.u[k]
        self.t_in, self.t_out, self.ref_min_sep = ref.t_in[k], ref.t_out[k], ref.min_sep[k]
        self.lo, self.hi = self.t_in - p.pre_s, self.t_out + p.post_s
        self.manned_level = ref.level[self.w, self.m]
        # (E, K, 3) reference tracks of the manned aircraft, then of the UAS
        self.tracks = [
            _stacked(_reference_tracks(ref, self.w, a, self.lo, self.hi)) for a in (self.m, self.u)
        ]
        e = k.size
        self.min_h, self.min_v, self.min_sep = (np.full(e, np.inf) for _ in range(3))
        self.los, self.nmac = np.zeros(e, bool), np.zeros(e, bool)
        self.time_los, self.time_zone = np.zeros(e), np.zeros(e)
        self.dev_h, self.dev_v, self.off = np.zeros(2 * e), np.zeros(2 * e), np.zeros(2 * e)
        self.started = False

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Fold in one instant (the first call, at the start, adds no time)."""
        p = self.p
        dt = p.dt_s if self.started else 0.0
        self.started = True
        if self.k.size == 0:
            return
        h, v, both = _separation(state, self.w, self.m, self.u)
        self.min_h = np.where(both, np.minimum(self.min_h, h), self.min_h)
        self.min_v = np.where(both, np.minimum(self.min_v, v), self.min_v)
        sep = np.maximum(h / p.los_h_m, v / p.los_v_m)
        self.min_sep = np.where(both, np.minimum(self.min_sep, sep), self.min_sep)
        los = both & (h < p.los_h_m) & (v < p.los_v_m)
        self.los |= los
        self.nmac |= both & (h < p.nmac_h_m) & (v < p.nmac_v_m)
        self.time_los += np.where(los, dt, 0.0)
        zone = both & ((h / p.zone_h_m) ** 2 + (v / p.zone_v_m) ** 2 < 1.0)
        self.time_zone += np.where(zone, dt, 0.0)
        window = (self.lo <= state.t) & (state.t <= self.hi)
        e = self.k.size
        for g, (a, tracks) in enumerate(zip((self.m, self.u), self.tracks, strict=True)):
            rows = np.flatnonzero(window & state.active[self.w, a])
            if rows.size == 0:
                continue
            dist, _, dz = polyline_offsets(state.pos[self.w[rows], a[rows]], tracks[rows])
            at = rows + g * e  # manned rows first, then the UAS rows
            self.dev_h[at] = np.maximum(self.dev_h[at], dist)
            self.dev_v[at] = np.maximum(self.dev_v[at], np.abs(dz))
            off = (dist > OFF_TRACK_H_M) | (np.abs(dz) > OFF_TRACK_V_M)
            self.off[at] += np.where(off, dt, 0.0)

    def close(self) -> None:
        """Nothing to write."""

    def abort(self) -> None:
        """Nothing to remove."""

    def _norm_dev(self, row: int) -> float:
        """Largest deviation in units of the separation minima: max(h / D, v / H)."""
        p = self.p
        return max(float(self.dev_h[row]) / p.los_h_m, float(self.dev_v[row]) / p.los_v_m)

    def world(self, w: int, ids: Sequence[str]) -> list[dict[str, Any]]:
        """The encounters of world ``w`` as JSON-ready rows (aviation units), by pair."""
        e = self.k.size
        rows = []
        for j in np.flatnonzero(self.w == w):
            rows.append(
                {
                    "manned": ids[int(self.m[j])],
                    "uas": ids[int(self.u[j])],
                    "ref_t_in_s": _num(self.t_in[j]),
                    "ref_t_out_s": _num(self.t_out[j]),
                    "ref_min_separation_norm": _num(self.ref_min_sep[j]),
                    "manned_level": bool(self.manned_level[j]),
                    "min_horizontal_nm": _num(m_to_nm(float(self.min_h[j]))),
                    "min_vertical_ft": _num(m_to_ft(float(self.min_v[j]))),
                    "min_separation_norm": _num(self.min_sep[j]),
                    "intrusion": _num(max(0.0, 1.0 - float(self.min_sep[j]))),
                    "los": bool(self.los[j]),
                    "nmac": bool(self.nmac[j]),
                    "time_in_los_s": _num(self.time_los[j]),
                    "time_in_zone_s": _num(self.time_zone[j]),
                    "manned_deviation_norm": _num(self._norm_dev(int(j))),
                    "manned_max_deviation_nm": _num(m_to_nm(float(self.dev_h[j]))),
                    "manned_max_vertical_deviation_ft": _num(m_to_ft(float(self.dev_v[j]))),
                    "manned_off_track_s": _num(self.off[j]),
                    "uas_deviation_norm": _num(self._norm_dev(int(e + j))),
                    "uas_max_deviation_nm": _num(m_to_nm(float(self.dev_h[e + j]))),
                    "uas_max_vertical_deviation_ft": _num(m_to_ft(float(self.dev_v[e + j]))),
                    "uas_off_track_s": _num(self.off[e + j]),
                }
            )
        return sorted(rows, key=lambda r: (r["manned"], r["uas"]))


def _stacked(lines: Sequence[FloatArray]) -> FloatArray:
    """(P, K, 3) polylines padded to the longest with their last vertex (empty segments)."""
    if not lines:
        return np.empty((0, 2, 3))
    k = max(x.shape[0] for x in lines)
    out: FloatArray = np.stack(
        [np.concatenate([x, np.repeat(x[-1:], k - x.shape[0], axis=0)]) for x in lines]
    )
    return out


def _num(x: float) -> float | None:
    x = float(x)
    return round(x, 6) if math.isfinite(x) else None


_MEANS: tuple[str, ...] = (
    "min_separation_norm",
    "manned_deviation_norm",
    "uas_deviation_norm",
    "manned_max_deviation_nm",
    "manned_max_vertical_deviation_ft",
    "manned_off_track_s",
    "uas_max_deviation_nm",
    "uas_max_vertical_deviation_ft",
    "uas_off_track_s",
)


def encounter_figures(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The run's scalar encounter figures (row columns ``n_encounters``, ``enc_*``).

    Counts and sums over the encounters (LoS, NMAC, time in LoS and in the zone, the
    largest intrusion) and means over them of :data:`_MEANS` (None without encounters);
    the manned aircraft's figures average over the encounters whose manned aircraft
    cruises at its destination's level (``n_encounters_level`` of them), where its
    reference track is also the track its trained pilot returns to.
    """
    out: dict[str, Any] = {
        "n_encounters": len(rows),
        "enc_los": sum(bool(r["los"]) for r in rows),
        "enc_nmac": sum(bool(r["nmac"]) for r in rows),
        "enc_time_in_los_s": _num(sum(r["time_in_los_s"] or 0.0 for r in rows)),
        "enc_time_in_zone_s": _num(sum(r["time_in_zone_s"] or 0.0 for r in rows)),
        "enc_max_intrusion": max((r["intrusion"] or 0.0 for r in rows), default=None),
    }
    level = [r for r in rows if r["manned_level"]]
    out["n_encounters_level"] = len(level)
    for key in _MEANS:
        among = level if key.startswith("manned_") else rows
        vals = [r[key] for r in among if r[key] is not None]
        out[f"enc_mean_{key}"] = _num(float(np.mean(vals))) if vals else None
    return out
