"""World-batched aircraft state (DESIGN section 2).

Every array has a leading world axis ``W`` and an aircraft axis ``N``. Worlds
never interact; aircraft interact only within their world. Worlds with fewer
aircraft are padded with inactive slots (``active`` False), so a 5000-encounter
Monte Carlo (W=5000, N=2) and the crowded airspace (W=1, N=191) run through the
same code.

Frame: x east, y north, z up (altitude above the box floor), metres. Heading
``psi`` is measured from north towards east, pitch ``theta`` positive up, so
``v = |v| (sin psi cos theta, cos psi cos theta, sin theta)`` (paper eqs 5-7).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hasim.types import BoolArray, FloatArray, Int8Array, IntArray

if TYPE_CHECKING:
    from hasim.dynamics.tracks import RecordedTracks

__all__ = [
    "MANNED",
    "STATE_DTYPES",
    "UAS",
    "AircraftState",
    "FlightPlan",
    "heading_pitch_on_rows",
    "heading_pitch_to_velocity",
    "velocity_to_heading_pitch",
]

MANNED: int = 0
"""``kind`` code of a manned aircraft."""
UAS: int = 1
"""``kind`` code of an unmanned aircraft."""


def heading_pitch_to_velocity(speed: FloatArray, psi: FloatArray, theta: FloatArray) -> FloatArray:
    """Velocity vector from speed (m/s), heading and pitch (rad); paper eqs 5-7.

    Returns an array of shape ``speed.shape + (3,)``.

    >>> v = heading_pitch_to_velocity(np.array(100.0), np.array(np.pi / 2), np.array(0.0))
    >>> np.round(v, 9).tolist()
    [100.0, 0.0, 0.0]
    """
    ct = np.cos(theta)
    return np.stack(
        [speed * np.sin(psi) * ct, speed * np.cos(psi) * ct, speed * np.sin(theta)], axis=-1
    )


def velocity_to_heading_pitch(vel: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Inverse of :func:`heading_pitch_to_velocity`: (speed m/s, heading rad, pitch rad).

    Heading is in (-pi, pi], from north towards east; a zero velocity gives zeros.
    """
    vh = np.hypot(vel[..., 0], vel[..., 1])
    speed = np.hypot(vh, vel[..., 2])
    psi = np.arctan2(vel[..., 0], vel[..., 1])
    theta = np.arctan2(vel[..., 2], vh)
    return speed, psi, theta


def heading_pitch_on_rows(
    vel: FloatArray,
    rows: BoolArray,
    psi: FloatArray,
    theta: FloatArray,
    max_pitch_rad: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Copies of ``psi`` and ``theta`` (..., rad) with the ``rows`` set to the heading and
    pitch of ``vel[rows]`` (pitch clipped to +-``max_pitch_rad`` if given), computed on
    those rows only: the functions are element-wise, so the bits are those of the
    whole array."""
    _, psi_r, th_r = velocity_to_heading_pitch(vel[rows])
    if max_pitch_rad is not None:
        th_r = np.clip(th_r, -max_pitch_rad, max_pitch_rad)
    psi, theta = psi.copy(), theta.copy()
    psi[rows], theta[rows] = psi_r, th_r
    return psi, theta


@dataclass(frozen=True, slots=True)
class AircraftState:
    """State of all aircraft of all worlds at one instant (SI units, radians).

    Attributes:
        t: simulation time, s (all worlds step together).
        pos: (W, N, 3) position, m.
        vel: (W, N, 3) velocity, m/s.
        speed: (W, N) airspeed, m/s: constant for manned aircraft (paper II-B),
            cruise speed for UAS.
        psi: (W, N) heading, rad (manned dynamic state; UAS: of ``vel``).
        theta: (W, N) pitch, rad.
        psi_cmd: (W, N) commanded heading of manned aircraft, rad.
        theta_cmd: (W, N) commanded pitch of manned aircraft, rad.
        vel_cmd: (W, N, 3) commanded velocity of UAS (paper eq 1), m/s.
        kind: (W, N) :data:`MANNED` or :data:`UAS`.
        active: (W, N) False for padding, aircraft that left the box, and finished ones.
        wp_index: (W, N) index of the next waypoint of the flight plan.
        level: (W, N) pilot level (0, 1, 2) of manned aircraft; -1 for UAS.
        alert: (W, N) DO-365 alert level of each DAA ownship (the most severe over its
            intruders; -1 for the other aircraft), or None: no DAA alerting in the run
            (:mod:`hasim.saa.daa`).
    """

    t: float
    pos: FloatArray
    vel: FloatArray
    speed: FloatArray
    psi: FloatArray
    theta: FloatArray
    psi_cmd: FloatArray
    theta_cmd: FloatArray
    vel_cmd: FloatArray
    kind: Int8Array
    active: BoolArray
    wp_index: IntArray
    level: Int8Array
    alert: Int8Array | None = None

    @property
    def n_worlds(self) -> int:
        """Number of worlds W."""
        return int(self.pos.shape[0])

    @property
    def n_aircraft(self) -> int:
        """Aircraft slots per world N (padding included)."""
        return int(self.pos.shape[1])

    def canonical(self) -> AircraftState:
        """The same state with every array C-contiguous in its field's dtype
        (:data:`STATE_DTYPES`), the layout the compiled kernels take: arrays that
        already are come back as they are (no copy), the values are unchanged."""
        changes = {}
        for name, dtype in STATE_DTYPES.items():
            arr = getattr(self, name)
            if arr is not None:
                out: np.ndarray = np.ascontiguousarray(arr, dtype=dtype)
                if out is not arr:
                    changes[name] = out
        return self.replace(**changes) if changes else self

    def is_canonical(self) -> bool:
        """Whether :meth:`canonical` would return the state itself."""
        return all(
            arr is None or (arr.dtype == dtype and arr.flags.c_contiguous)
            for arr, dtype in ((getattr(self, n), d) for n, d in STATE_DTYPES.items())
        )

    def replace(self, **changes: Any) -> AircraftState:
        """A copy with some fields replaced (the state itself is never mutated).

        ``dataclasses.replace`` without its per-call field introspection (the step
        loop replaces the state a few times per step).
        """
        unknown = changes.keys() - _STATE_FIELDS
        if unknown:
            raise TypeError(f"AircraftState has no field(s) {sorted(unknown)}")
        new = object.__new__(type(self))
        for name in _STATE_FIELDS:
            object.__setattr__(new, name, changes[name] if name in changes else getattr(self, name))
        return new

    def take_worlds(self, worlds: Sequence[int]) -> AircraftState:
        """The worlds ``worlds``, in that order (copies)."""
        idx = np.asarray(worlds, dtype=np.int64)
        return AircraftState(
            self.t,
            **{
                f.name: getattr(self, f.name)[idx]
                for f in dataclasses.fields(self)
                if f.name != "t" and getattr(self, f.name) is not None
            },
        )

    def world(self, w: int) -> AircraftState:
        """World ``w`` alone (W = 1; copies)."""
        return AircraftState(
            self.t,
            **{
                f.name: getattr(self, f.name)[w : w + 1].copy()
                for f in dataclasses.fields(self)
                if f.name != "t" and getattr(self, f.name) is not None
            },
        )

    def validate(self) -> None:
        """Check shapes and finiteness; raise ``ValueError`` naming the field."""
        w, n = self.pos.shape[:2]
        shapes = {
            "pos": (w, n, 3),
            "vel": (w, n, 3),
            "vel_cmd": (w, n, 3),
            "speed": (w, n),
            "psi": (w, n),
            "theta": (w, n),
            "psi_cmd": (w, n),
            "theta_cmd": (w, n),
            "kind": (w, n),
            "active": (w, n),
            "wp_index": (w, n),
            "level": (w, n),
        }
        if self.alert is not None:
            shapes["alert"] = (w, n)
        for name, shape in shapes.items():
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"state.{name}: shape {arr.shape}, expected {shape}")
            if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
                raise ValueError(f"state.{name}: not finite")


STATE_DTYPES: dict[str, type] = {
    "pos": np.float64, "vel": np.float64, "speed": np.float64, "psi": np.float64,
    "theta": np.float64, "psi_cmd": np.float64, "theta_cmd": np.float64,
    "vel_cmd": np.float64, "kind": np.int8, "active": np.bool_, "wp_index": np.int64,
    "level": np.int8, "alert": np.int8,
}  # fmt: skip
"""The dtype of each array field of :class:`AircraftState` (:meth:`AircraftState.canonical`)."""

_STATE_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(AircraftState))
"""The fields of :class:`AircraftState`, in order."""


@dataclass(frozen=True, slots=True)
class FlightPlan:
    """The plan of every aircraft: a start point and a polyline of waypoints.

    Manned aircraft have one waypoint, their destination (paper II-B: level-0
    flies straight from its start towards it). UAS have one or more mission
    waypoints (paper II-A). Unused waypoint slots repeat the last one.

    Attributes:
        start: (W, N, 3) start position, m.
        waypoints: (W, N, K, 3) waypoints, m.
        n_waypoints: (W, N) number of valid waypoints (>= 1).
        level_off_m: (W, N) the altitude a manned aircraft levels off at, m (NaN: none;
            the step loop's altitude capture, :mod:`hasim.sim.stepper`), or None: no
            aircraft levels off.
        tracks: the recorded tracks flown open loop (:mod:`hasim.dynamics.tracks`), or
            None: no aircraft flies one.
    """

    start: FloatArray
    waypoints: FloatArray
    n_waypoints: IntArray
    level_off_m: FloatArray | None = None
    tracks: RecordedTracks | None = None

    def take_worlds(self, worlds: Sequence[int]) -> FlightPlan:
        """The plans of the worlds ``worlds``, in that order (copies)."""
        idx = np.asarray(worlds, dtype=np.int64)
        lo = None if self.level_off_m is None else self.level_off_m[idx]
        tr = None if self.tracks is None else self.tracks.take_worlds(idx)
        return FlightPlan(self.start[idx], self.waypoints[idx], self.n_waypoints[idx], lo, tr)

    def current_target(self, wp_index: IntArray) -> FloatArray:
        """(W, N, 3) position of waypoint ``wp_index`` (clipped to the last valid one)."""
        k = np.minimum(wp_index, self.n_waypoints - 1)
        w_n, n = k.shape
        # a plain gather (the same values as take_along_axis, at a fifth of its cost)
        out: FloatArray = self.waypoints[np.arange(w_n)[:, None], np.arange(n)[None, :], k]
        return out

    def final_target(self) -> FloatArray:
        """(W, N, 3) last waypoint (the destination)."""
        return self.current_target(self.n_waypoints - 1)

    def polyline(self) -> FloatArray:
        """(W, N, K+1, 3) the planned track's vertices: the start, then the waypoints."""
        out: FloatArray = np.concatenate([self.start[:, :, None, :], self.waypoints], axis=2)
        return out
