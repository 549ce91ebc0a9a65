"""Where an aircraft is relative to its planned track: offsets from a 3D polyline (SI).

The plan of an aircraft is a polyline (start, then its waypoints; DESIGN 2). For a
point ``p`` the *foot* is the horizontally closest point of the polyline (each
segment's heights interpolated linearly). :func:`track_offsets` gives, for every
point at once:

* ``distance``: horizontal distance to the foot, m (>= 0);
* ``progress``: along-path horizontal distance from the first vertex to the foot, m;
* ``height``: ``p_z`` minus the foot's height, m (negative below the plan);
* ``cross``: signed distance to the line of the foot's segment, m, **positive to the
  right** of the direction of travel (heading clockwise from north, x east, y north:
  the right of a north-bound segment is east);
* ``course``: the segment's direction, rad, clockwise from north in (-pi, pi];
* ``slope``: the segment's flight-path angle, rad (climb positive).

A degenerate segment (both ends at one horizontal position) has course 0, slope 0 and
``cross`` equal to ``distance``. These are the quantities a pilot needs to fly back to
its clearance (:mod:`hasim.pilots.clearance`) and the metrics' deviations
(:mod:`hasim.sim.metrics`).

>>> import numpy as np
>>> verts = np.array([[0.0, 0.0, 1000.0], [0.0, 10000.0, 2000.0]])  # north, climbing
>>> t = track_offsets(np.array([300.0, 5000.0, 1600.0]), verts)
>>> float(t.distance), float(t.progress), float(t.height), float(t.cross)
(300.0, 5000.0, 100.0, 300.0)
>>> round(float(t.course), 12), round(float(np.degrees(t.slope)), 4)
(0.0, 5.7106)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.types import FloatArray

__all__ = ["TrackOffsets", "track_offsets"]


@dataclass(frozen=True, slots=True)
class TrackOffsets:
    """Offsets of points from their polylines; every field has the points' shape ``(...)``.

    Attributes:
        distance: horizontal distance to the foot, m.
        progress: along-path horizontal distance to the foot, m.
        height: height above the foot, m.
        cross: signed distance to the foot segment's line, m (positive right of travel).
        course: direction of the foot's segment, rad, clockwise from north.
        slope: flight-path angle of the foot's segment, rad.
    """

    distance: FloatArray
    progress: FloatArray
    height: FloatArray
    cross: FloatArray
    course: FloatArray
    slope: FloatArray


def track_offsets(p: FloatArray, verts: FloatArray, compiled: bool = False) -> TrackOffsets:
    """Offsets of points ``p`` (..., 3) from polylines ``verts`` (..., K+1, 3), all SI.

    Repeated vertices give empty segments, which never win against a real one.
    ``compiled``: the feet by :func:`hasim.geometry.track_kernel.track_parts` (numba;
    the two arctan2 by numpy), the same bits.
    """
    if compiled:
        return _track_offsets_compiled(p, verts)
    a = verts[..., :-1, :2]
    b = verts[..., 1:, :2]
    ab = b - a
    seg_len2 = np.einsum("...k,...k->...", ab, ab)
    ap = p[..., None, :2] - a
    u = np.einsum("...k,...k->...", ap, ab) / np.where(seg_len2 > 0, seg_len2, 1.0)
    u = np.clip(np.where(seg_len2 > 0, u, 0.0), 0.0, 1.0)
    foot = a + ab * u[..., None]
    diff = p[..., None, :2] - foot
    d = np.sqrt(np.einsum("...k,...k->...", diff, diff))
    seg_len = np.sqrt(seg_len2)
    cum = np.concatenate([np.zeros((*seg_len.shape[:-1], 1)), np.cumsum(seg_len, -1)], -1)
    k = np.argmin(d, axis=-1)[..., None]

    def pick(x: FloatArray) -> FloatArray:
        out: FloatArray = np.take_along_axis(x, k, -1)[..., 0]
        return out

    dist = pick(d)
    prog = pick(cum[..., :-1]) + pick(u * seg_len)
    za, zb = verts[..., :-1, 2], verts[..., 1:, 2]
    z_foot = pick(za + u * (zb - za))
    length = pick(seg_len)
    real = length > 0
    safe = np.where(real, length, 1.0)
    ex, ey = pick(ab[..., 0]) / safe, pick(ab[..., 1]) / safe
    ax, ay = pick(ap[..., 0]), pick(ap[..., 1])
    cross = np.where(real, ax * ey - ay * ex, dist)  # (p - a) . right, right = (e_y, -e_x)
    course = np.where(real, np.arctan2(ex, ey), 0.0)
    slope = np.where(real, np.arctan2(pick(zb - za), safe), 0.0)
    return TrackOffsets(dist, prog, p[..., 2] - z_foot, cross, course, slope)


def _track_offsets_compiled(p: FloatArray, verts: FloatArray) -> TrackOffsets:
    from hasim.kernels import as_contiguous, import_kernels

    shape = p.shape[:-1]
    flat_p, flat_v = as_contiguous(
        np.float64, p.reshape(-1, 3), verts.reshape(-1, *verts.shape[-2:])
    )
    out, real = import_kernels("hasim.geometry.track_kernel").track_parts(flat_p, flat_v)
    course = np.where(real, np.arctan2(out[4], out[5]), 0.0)
    slope = np.where(real, np.arctan2(out[6], out[7]), 0.0)
    f = [x.reshape(shape) for x in (out[0], out[1], out[2], out[3], course, slope)]
    return TrackOffsets(*f)
