"""Flyable resolution commands: the performance envelope applied after a resolver (DESIGN 5).

SAA1, SAA2 and MVP compute an ideal velocity without knowing what the aircraft can
fly. SAA1's minimum-norm change against a faster intruder from behind, for
instance, is mostly a speed-up that an RQ-4 cannot make. Clipping such a command
to the envelope silently leaves the UAS in conflict. So every resolution command
goes through :func:`feasible_command`:

1. it is brought into the envelope (vertical rate clipped, speed clipped, direction
   kept: :func:`clip_to_envelope`);
2. if the clipped command still clears the conflict (no entry into the hold sphere
   within the look-ahead), it is flown as it is, so the resolver's own answer is
   kept whenever it is flyable;
3. otherwise the flyable command *closest to the resolver's ideal one* (Euclidean
   distance in m/s) among the conflict-free commands of a grid over the envelope
   (every ``heading_step`` of heading, five vertical rates from the descent to the
   climb limit, the lowest, the clipped and the highest speed) is flown;
4. if no grid command clears it, the one with the largest predicted miss distance
   (minimum distance over the look-ahead) is flown; inside the zone, the one that
   leaves it soonest.

The grid is only evaluated for the rows that need it (vectorised over rows x
candidates), so resolvable conflicts cost nothing extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hasim.geometry.cpa import cpa, sphere_entry_exit
from hasim.saa.base import to_sphere_space
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = ["Envelope", "clip_to_envelope", "feasible_command"]


@dataclass(frozen=True, slots=True)
class Envelope:
    """Per-row velocity envelope, m/s: speed in [speed_min, speed_max], vz in [vz_min, vz_max].

    Manned aircraft fly at constant speed (``speed_min = speed_max``) with the pitch
    bound of their actions; UAS use the limits of
    :class:`~hasim.dynamics.params.DynamicsParams`.
    """

    speed_min: FloatArray
    speed_max: FloatArray
    vz_min: FloatArray
    vz_max: FloatArray
    stacked: FloatArray | None = None
    """The four bounds as one float64 (4, ...) array whose rows the fields are
    (:meth:`of_bounds`; :meth:`take` keeps it): the compiled kernels' layout, with no
    stacking per call. None for an envelope built from four separate arrays."""

    @classmethod
    def of_bounds(cls, bounds: FloatArray) -> Envelope:
        """From a (4, ...) array of (speed_min, speed_max, vz_min, vz_max), m/s."""
        b = np.ascontiguousarray(bounds, dtype=np.float64)
        return cls(b[0], b[1], b[2], b[3], b)

    def take(self, rows: np.ndarray | tuple[np.ndarray, ...]) -> Envelope:
        """The envelope of a subset of rows (an index array, or a tuple of them)."""
        if self.stacked is not None:  # one gather of the (4, ...) array
            idx: tuple[Any, ...] = (slice(None), *rows) if isinstance(rows, tuple) else (
                slice(None), rows,
            )  # fmt: skip
            return Envelope.of_bounds(self.stacked[idx])
        return Envelope(
            self.speed_min[rows], self.speed_max[rows], self.vz_min[rows], self.vz_max[rows]
        )


def clip_to_envelope(v: FloatArray, env: Envelope) -> FloatArray:
    """Clip (M, 3) velocities (m/s, real space) into the envelope, keeping the heading.

    The vertical rate is clipped first, then the speed, by scaling the horizontal
    component; a command with no horizontal part keeps the +y direction.
    """
    vz = np.clip(v[:, 2], env.vz_min, env.vz_max)
    h = np.hypot(v[:, 0], v[:, 1])
    s = np.clip(np.hypot(h, vz), env.speed_min, env.speed_max)
    vz = np.clip(vz, -s, s)
    h_new = np.sqrt(np.maximum(s * s - vz * vz, 0.0))
    has_h = h > 1e-9
    scale = np.where(has_h, h_new / np.where(has_h, h, 1.0), 0.0)
    out = np.empty_like(v)
    out[:, 0] = v[:, 0] * scale
    out[:, 1] = np.where(has_h, v[:, 1] * scale, h_new)
    out[:, 2] = vz
    return out


def _conflict(
    r: FloatArray, v_own_s: FloatArray, v_int_s: FloatArray, radius: float, lookahead_s: float
) -> tuple[BoolArray, FloatArray, FloatArray]:
    """Conflict flag, minimum distance over [0, T] and exit time, in sphere space.

    ``r = p_int - p_own``; the relative path is ``r + (v_int - v_own) t``.
    """
    v = v_int_s - v_own_s
    t_in, t_out, hit = sphere_entry_exit(r, v, radius)
    inside = np.sqrt(np.einsum("...k,...k->...", r, r)) < radius
    conflict = inside | (hit & (t_in >= 0.0) & (t_in <= lookahead_s))
    t_cpa, _ = cpa(r, v)
    t_star = np.clip(t_cpa, 0.0, lookahead_s)
    m = r + v * t_star[..., None]
    d_min = np.sqrt(np.einsum("...k,...k->...", m, m))
    return conflict, d_min, t_out


def _headings(step_rad: float) -> FloatArray:
    """The grid's headings, rad: 0, step, ... below 2 pi."""
    out: FloatArray = np.arange(0.0, 2.0 * np.pi - 1e-12, step_rad)
    return out


def _grid(env: Envelope, v_clip: FloatArray, heading_step_rad: float, n_speeds: int) -> FloatArray:
    """(M, C, 3) candidate commands over the envelope (real space, m/s).

    ``n_speeds`` = 3 (lowest, clipped, highest speed) or 1 (fixed-speed rows: the
    three coincide, so one is enough).
    """
    heads = _headings(heading_step_rad)
    frac = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    vz = env.vz_min[:, None] + (env.vz_max - env.vz_min)[:, None] * frac  # (M, 5)
    s_clip = np.linalg.norm(v_clip, axis=-1)
    if n_speeds == 1:
        spd = s_clip[:, None]
    else:
        spd = np.stack([env.speed_min, s_clip, env.speed_max], -1)  # (M, 3)
    s = spd[:, :, None, None]
    z = np.minimum(np.abs(vz[:, None, :, None]), s) * np.sign(vz[:, None, :, None])
    hor = np.sqrt(np.maximum(s * s - z * z, 0.0))
    hd = heads[None, None, None, :]
    cand = np.stack(
        np.broadcast_arrays(hor * np.sin(hd), hor * np.cos(hd), z * np.ones_like(hd)), -1
    )
    return cand.reshape(v_clip.shape[0], -1, 3)


def _pick(
    rows: IntArray,
    v_ideal: FloatArray,
    v_clip: FloatArray,
    r_s: FloatArray,
    v_int_s: FloatArray,
    z_scale: float,
    radius: float,
    lookahead_s: float,
    env: Envelope,
    heading_step_rad: float,
    n_speeds: int,
    compiled: bool = False,
) -> FloatArray:
    """The grid command chosen for ``rows`` (module docstring, steps 3-4)."""
    if compiled:  # the same candidates and choice, one compiled loop
        from hasim.saa.compiled import grid_pick

        heads = _headings(heading_step_rad)
        chosen: FloatArray = grid_pick(
            v_clip[rows], env.take(rows), np.sin(heads), np.cos(heads), n_speeds, z_scale,
            v_ideal[rows], r_s[rows], v_int_s[rows], radius, lookahead_s,
        )  # fmt: skip
        return chosen
    cand = _grid(env.take(rows), v_clip[rows], heading_step_rad, n_speeds)  # (m, C, 3)
    conf, d_min, t_out = _conflict(
        r_s[rows, None, :],
        to_sphere_space(cand, z_scale),
        v_int_s[rows, None, :],
        radius,
        lookahead_s,
    )
    dist = np.linalg.norm(cand - v_ideal[rows, None, :], axis=-1)
    free = ~conf
    inside = np.linalg.norm(r_s[rows], axis=-1) < radius
    best_free = np.argmin(np.where(free, dist, np.inf), axis=1)
    fallback_score = np.where(inside[:, None], -t_out, d_min)
    best_any = np.argmax(fallback_score, axis=1)
    pick = np.where(np.any(free, axis=1), best_free, best_any)
    out: FloatArray = cand[np.arange(rows.size), pick]
    return out


def feasible_command(
    v_ideal: FloatArray,
    r_s: FloatArray,
    v_int_s: FloatArray,
    z_scale: float,
    radius: float,
    lookahead_s: float,
    env: Envelope,
    heading_step_rad: float = np.deg2rad(5.0),
    compiled: bool = False,
) -> FloatArray:
    """A flyable command for each of M resolutions (see the module docstring).

    Args:
        v_ideal: (M, 3) the resolver's command, m/s, real space.
        r_s: (M, 3) ``p_intruder - p_own`` in sphere space, m.
        v_int_s: (M, 3) intruder velocity in sphere space, m/s.
        z_scale: ``R_h / R_v`` (sphere space = z multiplied by it).
        radius: hold radius in sphere space, m.
        lookahead_s: look-ahead, s.
        env: the envelope of the M own aircraft.
        heading_step_rad: heading spacing of the fallback grid, rad.
        compiled: clip and check (steps 1-2) and choose among the grid with the
            compiled loops of :func:`hasim.saa.compiled.clip_check` and
            :func:`hasim.saa.compiled.grid_pick` (the same bits; needs numba).

    Returns:
        (M, 3) command inside the envelope, m/s, real space.
    """
    if compiled:  # steps 1-2 in one loop, the same bits (hasim.saa.compiled.clip_check)
        from hasim.saa.compiled import clip_check

        v_clip, bad = clip_check(v_ideal, env, r_s, v_int_s, z_scale, radius, lookahead_s)
    else:
        v_clip = clip_to_envelope(v_ideal, env)
        bad, _, _ = _conflict(r_s, to_sphere_space(v_clip, z_scale), v_int_s, radius, lookahead_s)
    if not bad.any():
        return v_clip
    out = v_clip.copy()
    fixed = env.speed_min == env.speed_max
    for n_speeds, group in ((1, bad & fixed), (3, bad & ~fixed)):
        rows = np.flatnonzero(group)
        if rows.size:
            out[rows] = _pick(
                rows,
                v_ideal,
                v_clip,
                r_s,
                v_int_s,
                z_scale,
                radius,
                lookahead_s,
                env,
                heading_step_rad,
                n_speeds,
                compiled,
            )
    return out
