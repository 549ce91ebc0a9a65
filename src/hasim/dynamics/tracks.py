"""Recorded tracks: aircraft that fly time-stamped states open loop (issue 17 item 5).

An aircraft with a recorded track (a DAIDALUS ``.daa`` intruder, replayed ADS-B) is
not flown by the dynamics: at every step its position and velocity are the track's,
linearly interpolated between samples (exact at the samples; no envelope, no pilot,
no SAA); it is in the run from its first sample (which may come after the start:
traffic entering the airspace) to its last. :class:`RecordedTracks` holds the
samples (local frame, and the geodetic ones the DAIDALUS projection of
:mod:`hasim.saa.daa` uses); :class:`TrackPlayer` plays them forward, one cursor per
aircraft, so a step costs O(N) however long the tracks are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.dynamics.state import AircraftState, velocity_to_heading_pitch
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["RecordedTracks", "TrackPlayer"]


@dataclass(frozen=True)
class RecordedTracks:
    """Samples of the recorded tracks of a run; K = the longest track (padded by repeats).

    Attributes:
        tracked: (W, N) the aircraft flies its track.
        t_s: (W, N, K) sample times, s, strictly increasing over the valid samples.
        pos: (W, N, K, 3) local positions, m.
        vel: (W, N, K, 3) local velocities, m/s.
        n: (W, N) valid samples (>= 2 where tracked).
        geo: (W, N, K, 3) latitude, longitude (deg) and altitude (m) of the samples.
        v_enu: (W, N, K, 3) east, north, up velocities of the samples, m/s.
    """

    tracked: BoolArray
    t_s: FloatArray
    pos: FloatArray
    vel: FloatArray
    n: IntArray
    geo: FloatArray
    v_enu: FloatArray

    def take_worlds(self, worlds: IntArray) -> RecordedTracks:
        """The tracks of the worlds ``worlds`` (copies)."""
        return RecordedTracks(
            self.tracked[worlds], self.t_s[worlds], self.pos[worlds], self.vel[worlds],
            self.n[worlds], self.geo[worlds], self.v_enu[worlds],
        )  # fmt: skip


class TrackPlayer:
    """Plays :class:`RecordedTracks` forward in time (module doc)."""

    def __init__(self, tracks: RecordedTracks) -> None:
        self.tr = tracks
        self.tracked = tracks.tracked.copy()  # :meth:`stop` clears ended worlds
        self.cursor = np.zeros(tracks.n.shape, np.int64)  # last sample at or before t
        self.last = np.maximum(tracks.n - 1, 0)

    def stop(self, worlds: list[int]) -> None:
        """The worlds ``worlds`` have ended: their tracks no longer (re)activate anyone."""
        self.tracked[worlds] = False

    def _weights(self, t: float) -> tuple[IntArray, IntArray, FloatArray, BoolArray]:
        tr = self.tr
        ts = tr.t_s
        while True:  # advance every cursor whose next sample is at or before t
            nxt = np.minimum(self.cursor + 1, self.last)
            t_next = np.take_along_axis(ts, nxt[..., None], -1)[..., 0]
            move = self.tracked & (self.cursor < self.last) & (t_next <= t + 1e-9)
            if not move.any():
                break
            self.cursor = np.where(move, nxt, self.cursor)
        k0 = self.cursor
        k1 = np.minimum(k0 + 1, self.last)
        t0 = np.take_along_axis(ts, k0[..., None], -1)[..., 0]
        t1 = np.take_along_axis(ts, k1[..., None], -1)[..., 0]
        span = t1 - t0
        f = np.where(span > 0, np.clip((t - t0) / np.where(span > 0, span, 1.0), 0.0, 1.0), 0.0)
        t_end = np.take_along_axis(ts, self.last[..., None], -1)[..., 0]
        alive = self.tracked & (ts[..., 0] <= t + 1e-9) & (t <= t_end + 1e-9)
        return k0, k1, f, alive

    @staticmethod
    def _lerp(x: FloatArray, k0: IntArray, k1: IntArray, f: FloatArray) -> FloatArray:
        a = np.take_along_axis(x, k0[..., None, None], 2)[:, :, 0]
        b = np.take_along_axis(x, k1[..., None, None], 2)[:, :, 0]
        out: FloatArray = a + f[..., None] * (b - a)
        return out

    def apply(self, state: AircraftState) -> AircraftState:
        """``state`` with every tracked aircraft at its track's state at ``state.t``; it is
        active from its first row to its last (the step loop then removes it while it is
        outside the box), inactive before and after."""
        k0, k1, f, alive = self._weights(state.t)
        m = self.tracked
        pos = np.where(m[..., None], self._lerp(self.tr.pos, k0, k1, f), state.pos)
        vel = np.where(m[..., None], self._lerp(self.tr.vel, k0, k1, f), state.vel)
        speed, psi, theta = velocity_to_heading_pitch(vel)
        return state.replace(
            pos=pos,
            vel=vel,
            speed=np.where(m, speed, state.speed),
            psi=np.where(m, psi, state.psi),
            theta=np.where(m, theta, state.theta),
            psi_cmd=np.where(m, psi, state.psi_cmd),
            theta_cmd=np.where(m, theta, state.theta_cmd),
            vel_cmd=np.where(m[..., None], vel, state.vel_cmd),
            active=np.where(m, alive, state.active),
        )

    def geodetic(self, t: float) -> tuple[FloatArray, FloatArray]:
        """(W, N, 3) geodetic position (lat, lon deg, alt m) and east/north/up velocity
        (m/s) of the tracked aircraft at ``t`` (the cursor must be at ``t``: after
        :meth:`apply` of the same instant)."""
        k0, k1, f, _ = self._weights(t)
        return self._lerp(self.tr.geo, k0, k1, f), self._lerp(self.tr.v_enu, k0, k1, f)
