r"""The SAA step's hot loops as compiled kernels (issue 13; reference: :mod:`hasim.saa.detection`).

:func:`scan_chosen_rows` does, for every world, what the numpy path does with a pair
list from :func:`hasim.geometry.pruning.candidate_pairs` and the first half of
:func:`hasim.saa.detection.sense_and_avoid`: find the conflicts of every equipped
aircraft with its current velocity (step 1 of the SAA step), choose its earliest
one, test its plan velocity against the latched and the chosen intruder (step 2),
update the latch (step 3), and gather what step 4 needs of the chosen rows. The
resolution (step 4) runs on those few rows through
:func:`hasim.saa.detection.resolve_rows` (by way of
:func:`hasim.saa.detection.resolve_chosen` on the reference path), which calls a resolver's own
kernels (``resolve_compiled``: :mod:`hasim.saa.fasano_kernel`,
:mod:`hasim.saa.mujumdar_kernel`, :mod:`hasim.saa.mvp_kernel`) and the envelope's:
:func:`clip_check` (clip and conflict check) and :func:`grid_pick` (one loop over
rows x candidates that makes and judges each candidate in turn, instead of (m, C)
arrays: at N = 20000 these were about 500 MB a step).

Pairs are found by sweep-and-prune over the swept boxes of the look-ahead segments
in sphere space (z scaled by ``R_h / R_v``, DESIGN 4), each box inflated by ``R/2``
on every axis plus a relative slack of 1e-6 and an absolute one of 1e-12 of the
coordinate magnitude (the argument of :mod:`hasim.geometry.pruning`: a point of each
segment at the time of a conflict lies in its box, and the two points are less than
R apart on every axis). The sweep runs along the most selective axis (smallest mean
box length over the spread); boxes are sorted by their lower bound on it (a stable
sort on exact float keys); for every box the later boxes whose lower bound is not
above its upper one are checked for overlap on the other two axes, and every
overlapping pair gets the exact test of :func:`hasim.saa.detection.detect` in both
directions (each direction whose own aircraft is equipped).

Agreement with the reference path: the arithmetic is the reference's, operation by
operation and in its order, including the 3-term dot products, which numpy's
``einsum`` sums as ``(x + z) + y`` (:func:`hasim.saa.scan_kernel.dot3`; where the
reference uses ``np.linalg.norm`` the kernel sums ``(x + y) + z`` as it does). Ties
go, as in the reference, to the lowest intruder index (the earliest conflict) or the
first candidate (the grid). ``tests/test_saa_compiled.py`` drives
both paths on seeded crowded boxes, degenerate geometries, hypothesis traffic and
the envelope grid, and asserts the same latches, choices and counts, and the same
states after 600 engine steps (bit-identical in every case so far).

numba is imported on the first call only (it is the ``kernels`` extra); the kernels
(:mod:`hasim.saa.scan_kernel`) are compiled once and kept in numba's on-disk cache.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hasim.kernels import as_contiguous as _as
from hasim.kernels import import_kernels
from hasim.types import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from hasim.saa.envelope import Envelope

__all__ = ["clip_check", "grid_pick", "scan_chosen_rows"]

_KERNELS = "hasim.saa.scan_kernel"
"""The module of the kernels (imported by :func:`hasim.kernels.import_kernels`)."""


def scan_chosen_rows(
    pos: FloatArray,
    vel: FloatArray,
    v_plan: FloatArray,
    speed: FloatArray,
    equipped: BoolArray,
    active: BoolArray,
    latched: IntArray,
    z_scale: float,
    radius_m: float,
    hold_radius_m: float,
    lookahead_s: float,
) -> tuple[
    IntArray, IntArray, IntArray, IntArray, IntArray, FloatArray, FloatArray, FloatArray,
    FloatArray,
]:  # fmt: skip
    """Steps 1-3 of the SAA step for every world (module docstring), compiled, on
    real-space arrays (taken to sphere space inside, as
    :func:`hasim.saa.base.to_sphere_space` does), with what step 4 needs of the chosen
    rows gathered as :func:`hasim.saa.detection.resolve_chosen` gathers them.

    Args:
        pos, vel, v_plan: (W, N, 3) positions (m), current and plan velocities (m/s),
            real space. speed: (W, N) cruise speeds, m/s.
        equipped: (W, N) aircraft running SAA (active ones only).
        active: (W, N) aircraft flying (only they are intruders).
        latched: (W, N) int64 latched intruder, -1 for none.
        z_scale: ``R_h / R_v``.
        radius_m: detection radius R (sphere space), m.
        hold_radius_m: hold radius R' of the plan check, m.
        lookahead_s: look-ahead T, s.

    Returns:
        ``(new_latched, n_conflicts, cw, ci, cj, r, v_int, base, spd)``: new_latched
        (W, N) int64, the intruder each aircraft resolves against this step (-1: none);
        n_conflicts (W,) int64, the detected conflicting ordered pairs per world; then,
        for the C resolving aircraft in ``np.nonzero`` order, world, own index and
        chosen intruder (C,) int64, ``p_j - p_i`` and the intruder's velocity in sphere
        space (C, 3), the velocity to resolve (its plan velocity where that conflicts
        with the intruder, else its current one; sphere space, (C, 3)) and its cruise
        speed (C,).

    Raises:
        hasim.kernels.NumbaMissingError: numba is not installed.
    """
    out: tuple[
        IntArray, IntArray, IntArray, IntArray, IntArray, FloatArray, FloatArray, FloatArray,
        FloatArray,
    ] = import_kernels(_KERNELS).scan_rows(
        *_as(np.float64, pos, vel, v_plan, speed), *_as(np.bool_, equipped, active),
        *_as(np.int64, latched), float(z_scale), float(radius_m), float(hold_radius_m),
        float(lookahead_s),
    )  # fmt: skip
    return out


def grid_pick(
    v_clip: FloatArray,
    env: Envelope,
    sin_h: FloatArray,
    cos_h: FloatArray,
    n_speeds: int,
    z_scale: float,
    v_ideal: FloatArray,
    r_s: FloatArray,
    v_int_s: FloatArray,
    radius: float,
    lookahead_s: float,
) -> FloatArray:
    """The envelope's grid command per row (:func:`hasim.saa.envelope.feasible_command`,
    steps 3-4), compiled: among the candidates of :func:`hasim.saa.envelope._grid`
    (same order and arithmetic), the conflict-free one nearest to ``v_ideal`` (first on
    ties), or when none is free, the one of largest miss distance over [0, T] (inside
    the zone: the earliest exit), first on ties, as the reference's argmin / argmax.

    Args:
        v_clip: (m, 3) the clipped commands, m/s, real space; ``env`` their envelope.
        sin_h, cos_h: the grid headings' sines and cosines (numpy's).
        n_speeds: 3 (lowest, clipped, highest speed) or 1 (fixed-speed rows).
        z_scale: ``R_h / R_v``.
        v_ideal: (m, 3) the resolver's commands, m/s, real space.
        r_s, v_int_s: (m, 3) relative position (m) and intruder velocity (m/s) in
            sphere space.
        radius: hold radius in sphere space, m. lookahead_s: look-ahead T, s.

    Returns:
        (m, 3) the chosen commands, m/s, real space.

    Raises:
        hasim.kernels.NumbaMissingError: numba is not installed.
    """
    out: FloatArray = import_kernels(_KERNELS).grid_pick(
        *_as(np.float64, v_clip, _bounds(env), sin_h, cos_h), int(n_speeds), float(z_scale),
        *_as(np.float64, v_ideal, r_s, v_int_s), float(radius), float(lookahead_s),
    )  # fmt: skip
    return out


def clip_check(
    v_ideal: FloatArray,
    env: Envelope,
    r_s: FloatArray,
    v_int_s: FloatArray,
    z_scale: float,
    radius: float,
    lookahead_s: float,
) -> tuple[FloatArray, BoolArray]:
    """Steps 1-2 of :func:`hasim.saa.envelope.feasible_command`, compiled: the (M, 3)
    commands clipped into the envelope (real space, m/s) and the (M,) rows whose clipped
    command still enters the hold sphere within the look-ahead.

    Raises:
        hasim.kernels.NumbaMissingError: numba is not installed.
    """
    out: tuple[FloatArray, BoolArray] = import_kernels(_KERNELS).clip_check(
        *_as(np.float64, v_ideal, _bounds(env), r_s, v_int_s), float(z_scale), float(radius),
        float(lookahead_s),
    )  # fmt: skip
    return out


def _bounds(env: Envelope) -> FloatArray:
    """(4, M) speed and vertical-rate bounds of ``env``, the kernels' layout."""
    if env.stacked is not None:
        return env.stacked
    out: FloatArray = np.stack([env.speed_min, env.speed_max, env.vz_min, env.vz_max])
    return out.astype(np.float64)
