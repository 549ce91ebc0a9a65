"""Manned-UAS encounters and their figures (issue 14, items 1-2; docs/responsibility.md).

Whole-airspace averages drown the manned-UAS signal in manned-manned avoidance, and a
LoS count of zero ranks nothing. These figures are per **encounter**:

* **Definition.** On the seed's *reference* trajectories, every manned aircraft flying
  level-0 (straight to its destination) and every UAS its waypoints, nobody resolving
  (:mod:`hasim.studies.airspace.reference`), a (manned, UAS) pair is an encounter when
  it comes within the pilots' distance horizon (3D distance ``<= horizon``) or the
  UAS's protected zone (the SAA ellipsoid, ``(h / R_h)^2 + (v / R_v)^2 <= 1``). The
  reference depends on the traffic only, so the same encounters exist in every mode and
  with every resolver:
  the modes are compared encounter by encounter (paired by seed and pair). Its window
  is ``[t_in - pre_s, t_out + post_s]`` around the reference's first and last instant
  inside (``pre_s`` the SAA look-ahead, ``post_s`` 300 s for the return to the clearance).
* **Figures of the run** (:class:`EncounterTracker`). Over the whole run, while both
  fly: the minimum horizontal and vertical separation, the minimum normalised
  separation ``s = max(h / D, v / H)`` (LoS minima D, H: LoS iff ``s < 1``), the
  intrusion ``max(0, 1 - min s)``, LoS and NMAC, the time in LoS and in the UAS zone.
  Within the window, for each of the two aircraft: the largest horizontal and vertical
  distance from its *reference track* (the polyline of its reference positions, sampled
  every step for UAS, every 5 s for manned aircraft, then simplified to 5 m;
  :func:`hasim.sim.metrics.polyline_offsets`) and its time off
  that track (more than 0.1 nm or 100 ft from it), the time its manoeuvre takes, and
  the two planes in one number, ``max(h / D, v / H)`` (``*_deviation_norm``). The
  reference track is the aircraft undisturbed: a UAS on its waypoints, a manned
  aircraft on its start heading and climb. Trained pilots fly back to their planned
  track instead (docs/pilots.md), which is the same line for aircraft that cruise at
  their destination's level; for the others (``manned_level`` false in the rows) the
  climb profiles differ and their vertical deviation includes the difference.

The reference scan and the tracker are :class:`~hasim.sim.recorder.Recorder` s called
every step, vectorised over the (world, manned, UAS) pairs of a batch; a world that has
ended (all inactive) stops counting. :func:`encounter_tracker` simulates the references
a :class:`~hasim.studies.airspace.reference.ReferenceMemo` does not hold yet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hasim.dynamics.state import AircraftState, FlightPlan
from hasim.kernels import as_contiguous, import_kernels
from hasim.sim.metrics import polyline_offsets
from hasim.sim.params import SimParams
from hasim.studies.airspace.reference import (
    InteractionParams,
    ReferenceMemo,
    ReferenceScan,
    WorldReference,
    reference_inputs,
)
from hasim.types import BoolArray, FloatArray, IntArray
from hasim.units import ft_to_m, m_to_ft, m_to_nm, nm_to_m

__all__ = [
    "OFF_TRACK_H_M",
    "OFF_TRACK_V_M",
    "REFERENCES",
    "EncounterTracker",
    "encounter_figures",
    "encounter_tracker",
    "world_references",
]

OFF_TRACK_H_M: float = nm_to_m(0.1)
"""Horizontal distance from the planned track beyond which an aircraft is off it, m."""
OFF_TRACK_V_M: float = ft_to_m(100.0)
"""Vertical distance from the planned track beyond which an aircraft is off it, m."""


def _separation(
    state: AircraftState, w: IntArray, m: IntArray, u: IntArray
) -> tuple[FloatArray, FloatArray, BoolArray]:
    d = state.pos[w, u] - state.pos[w, m]
    both: BoolArray = state.active[w, m] & state.active[w, u]
    return np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2]), both


class EncounterTracker:
    """The figures of the encounters in a run (a Recorder called every step).

    Args:
        refs: each world's reference (its encounters are tracked, against its tracks).
        p: the volumes.
    """

    def __init__(
        self, refs: Sequence[WorldReference], p: InteractionParams, kernels: Any = None
    ) -> None:
        self.every_s = p.dt_s
        self.p = p
        self.kernels = kernels  # hasim.studies.airspace.encounter_kernel, or None: numpy
        cat = np.concatenate
        self.w = cat([np.full(r.m.size, w, np.int64) for w, r in enumerate(refs)] + [[]]).astype(
            np.int64
        )
        self.m = cat([r.m for r in refs] + [[]]).astype(np.int64)
        self.u = cat([r.u for r in refs] + [[]]).astype(np.int64)
        self.t_in = cat([r.t_in for r in refs] + [[]]).astype(float)
        self.t_out = cat([r.t_out for r in refs] + [[]]).astype(float)
        self.ref_min_sep = cat([r.min_sep for r in refs] + [[]]).astype(float)
        self.manned_level = cat([r.manned_level for r in refs] + [[]]).astype(bool)
        self.lo, self.hi = self.t_in - p.pre_s, self.t_out + p.post_s
        # (E, K, 3) reference tracks of the manned aircraft, then of the UAS
        self.tracks = [
            _stacked([t for r in refs for t in r.tracks_m]),
            _stacked([t for r in refs for t in r.tracks_u]),
        ]
        e = self.w.size
        # packed for the kernel; the named rows are views into them
        self.pairs = np.stack([self.w, self.m, self.u])
        self.window = np.stack([self.lo, self.hi])
        self.vol = np.array([p.zone_h_m, p.zone_v_m, p.los_h_m, p.los_v_m, p.nmac_h_m,
                             p.nmac_v_m, OFF_TRACK_H_M, OFF_TRACK_V_M])  # fmt: skip
        self.mins, self.flags = np.full((3, e), np.inf), np.zeros((2, e), bool)
        self.times, self.dev = np.zeros((2, e)), np.zeros((3, 2 * e))
        self.min_h, self.min_v, self.min_sep = self.mins
        self.los, self.nmac = self.flags
        self.time_los, self.time_zone = self.times
        self.dev_h, self.dev_v, self.off = self.dev
        self.started = False

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        """Fold in one instant (the first call, at the start, adds no time)."""
        p = self.p
        dt = p.dt_s if self.started else 0.0
        self.started = True
        if self.w.size == 0:
            return
        if self.kernels is not None:
            (pos,), (active,) = (
                as_contiguous(np.float64, state.pos),
                as_contiguous(bool, state.active),
            )
            self.kernels.track_encounters(
                pos, active, float(state.t), dt, self.pairs, self.window, *self.tracks,
                self.vol, self.mins, self.flags, self.times, self.dev,
            )  # fmt: skip
            return
        h, v, both = _separation(state, self.w, self.m, self.u)
        self.min_h[:] = np.where(both, np.minimum(self.min_h, h), self.min_h)
        self.min_v[:] = np.where(both, np.minimum(self.min_v, v), self.min_v)
        sep = np.maximum(h / p.los_h_m, v / p.los_v_m)
        self.min_sep[:] = np.where(both, np.minimum(self.min_sep, sep), self.min_sep)
        los = both & (h < p.los_h_m) & (v < p.los_v_m)
        self.los |= los
        self.nmac |= both & (h < p.nmac_h_m) & (v < p.nmac_v_m)
        self.time_los += np.where(los, dt, 0.0)
        zone = both & ((h / p.zone_h_m) ** 2 + (v / p.zone_v_m) ** 2 < 1.0)
        self.time_zone += np.where(zone, dt, 0.0)
        window = (self.lo <= state.t) & (state.t <= self.hi)
        e = self.w.size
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
        e = self.w.size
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


REFERENCES = ReferenceMemo(1024)
"""This process's memo of world references (:class:`ReferenceMemo`)."""


def encounter_tracker(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    horizon_nm: float,
    durations_s: Sequence[float],
    keys: Sequence[str | None] | None = None,
    memo: ReferenceMemo | None = REFERENCES,
) -> EncounterTracker:
    """The tracker of every world's encounters for the run itself.

    The worlds whose reference is not in ``memo`` under their key are simulated
    (:func:`reference_inputs`; as one batch) and their encounters found; the others
    come from the memo.

    Args:
        state, plan, params: the run's (W worlds).
        horizon_nm: the pilots' distance horizon.
        durations_s: (W,) each world's duration, s.
        keys: (W,) what each world's reference depends on (None: not memoised), e.g.
            :func:`hasim.studies.airspace.summary.reference_key`.
        memo: where references are kept (None: always simulate).
    """
    p, kernels = _volumes_and_kernels(params, horizon_nm)
    refs = world_references(state, plan, params, horizon_nm, durations_s, keys, memo)
    return EncounterTracker(refs, p, kernels)


def _volumes_and_kernels(params: SimParams, horizon_nm: float) -> tuple[InteractionParams, Any]:
    """The run's encounter volumes, and the recorders' kernels (None: numpy)."""
    kernels = None
    if params.kernels == "compiled":
        kernels = import_kernels("hasim.studies.airspace.encounter_kernel")
    return InteractionParams.of(params, horizon_nm), kernels


def world_references(
    state: AircraftState,
    plan: FlightPlan,
    params: SimParams,
    horizon_nm: float,
    durations_s: Sequence[float],
    keys: Sequence[str | None] | None = None,
    memo: ReferenceMemo | None = REFERENCES,
) -> list[WorldReference]:
    """Every world's :class:`WorldReference`: from ``memo`` under its key, else
    simulated (the missing worlds as one batch) and put there (arguments as
    :func:`encounter_tracker`)."""
    from hasim.sim.engine import fly_worlds

    p, kernels = _volumes_and_kernels(params, horizon_nm)
    keys = list(keys) if keys is not None else [None] * state.n_worlds
    refs = [memo.get(k) if memo is not None else None for k in keys]
    missing = [w for w, r in enumerate(refs) if r is None]
    if missing:
        sub, sub_plan = state.take_worlds(missing), plan.take_worlds(missing)
        scan = ReferenceScan(sub, sub_plan, p, kernels)
        ref_params, ref_pilots = reference_inputs(params, sub)
        rng = np.random.default_rng(0)  # level-0 draws nothing
        fly_worlds(
            sub, sub_plan, ref_params, ref_pilots, rng, [durations_s[w] for w in missing], scan
        )
        for i, w in enumerate(missing):
            ref = scan.world_reference(i)
            refs[w] = ref
            if memo is not None:
                memo.put(keys[w], ref)
    return [r for r in refs if r is not None]
