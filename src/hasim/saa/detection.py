"""Conflict detection, selection, latch and the SAA step shared by all resolvers (DESIGN 5).

Everything works on *pair lists*: ordered pairs ``(world, own i, intruder j)`` that the
engine builds, either all pairs of equipped aircraft or the candidates that pair
pruning keeps (DESIGN 4), so both paths go through the same code. Geometry is done in
the sphere space of DESIGN 4 (z scaled by ``R_h / R_v``).

The step :func:`sense_and_avoid` for each equipped aircraft:

1. *Detection* (paper II-A, the "projected trajectories"): pair p is a conflict when,
   with the current velocities of both aircraft, the relative path enters the
   detection sphere (radius ``R = R_h``) within the look-ahead T, or already is
   inside (:func:`detect`).
2. *Plan check*: the same test with the own *plan* velocity (the waypoint guidance
   command) and the hold radius ``R' = R (1 + clear_margin)``.
3. *Latch* ("resolve until it retains the minimum safe distance", paper II-A;
   :func:`update_latch`): an aircraft keeps resolving against its latched intruder
   while its plan velocity would still conflict with it (radius R', look-ahead T,
   inside counts); it switches to another detected conflict only if that one is
   predicted strictly earlier (entry time of the detection vs the plan's entry time
   against the latched intruder); an aircraft without a latch takes its earliest
   detected conflict; when the plan is clear of the latched intruder and nothing is
   detected it returns to the plan. Because release is judged on the *plan*, not the
   current velocity, the command does not chatter at the cone edge (SAA1 leaves
   ``d_cpa`` exactly on the sphere, so a detection with the current velocity would
   report 'clear' one step after every resolution).
4. *Resolution* (one vectorised resolver call, then the envelope of
   :mod:`hasim.saa.envelope` when one is given): the resolver modifies the plan velocity
   when the plan conflicts with the chosen intruder (SAA1 is then the minimum
   deviation from the plan, and the command tends continuously to the plan as the
   plan clears), otherwise (only the flown trajectory conflicts, e.g. it is a
   resolution against someone else) the current velocity. It aims at radius R', so
   after a resolution the flown path keeps a margin above the detection radius R.

Limitation: the resolvers are single-threat; a command against the chosen intruder
may conflict with another one, which is then seen at the next step.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from hasim.geometry.cpa import sphere_entry_exit
from hasim.saa.base import Resolver, SaaParams, _norm, from_sphere_space, to_sphere_space
from hasim.saa.envelope import Envelope, clip_to_envelope, feasible_command
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "detect",
    "resolve_chosen",
    "resolve_rows",
    "select_earliest",
    "sense_and_avoid",
    "sense_and_avoid_compiled",
    "update_latch",
]


def detect(
    r: FloatArray, v_rel: FloatArray, radius: float, lookahead_s: float
) -> tuple[BoolArray, FloatArray]:
    """Sphere conflicts of M pairs (sphere space, DESIGN 5 conventions).

    Args:
        r: (M, 3) ``p_intruder - p_own``, m.
        v_rel: (M, 3) ``v_own - v_intruder``, m/s; the path is ``r - v_rel t``.
        radius: sphere radius R, m.
        lookahead_s: look-ahead T, s.

    Returns:
        ``(conflict, t_entry)``: conflict (M,) is True when ``|r| < R`` (already
        inside; ``t_entry = 0``) or when the path enters the open ball at a time in
        ``[0, T]`` (``t_entry`` that time, s). ``t_entry = +inf`` where no conflict.

    >>> c, t = detect(np.array([[10000.0, 1000, 0]]), np.array([[400.0, 0, 0]]), 1500.0, 120.0)
    >>> bool(c[0]), round(float(t[0]), 3)
    (True, 22.205)
    """
    r = np.atleast_2d(np.asarray(r, dtype=np.float64))
    v_rel = np.atleast_2d(np.asarray(v_rel, dtype=np.float64))
    t_in, _, hit = sphere_entry_exit(r, -v_rel, radius)
    inside = _norm(r) < radius
    ahead = np.asarray(hit, dtype=bool) & (t_in >= 0.0) & (t_in <= lookahead_s)
    conflict = inside | ahead
    t_entry = np.where(inside, 0.0, np.where(ahead, t_in, np.inf))
    return np.asarray(conflict), np.asarray(t_entry, dtype=np.float64)


def select_earliest(
    owner: IntArray, t_entry: FloatArray, conflict: BoolArray, n_owners: int
) -> IntArray:
    """Index into the M pairs of each owner's earliest conflict.

    Args:
        owner: (M,) owner id of each pair, in ``[0, n_owners)``.
        t_entry: (M,) predicted entry time, s.
        conflict: (M,) mask of pairs in conflict.
        n_owners: number of owners.

    Returns:
        (n_owners,) int64: pair index of the smallest ``t_entry`` among the owner's
        conflicts (ties: the lowest pair index), -1 when the owner has none.

    >>> select_earliest(np.array([0, 0, 2]), np.array([5.0, 3.0, 1.0]),
    ...                 np.array([True, True, True]), 3).tolist()
    [1, -1, 2]
    """
    owner = np.asarray(owner, dtype=np.int64)
    sel = np.flatnonzero(np.asarray(conflict, dtype=bool))
    chosen = np.full(n_owners, -1, dtype=np.int64)
    if sel.size == 0:
        return chosen
    o = owner[sel]
    order = np.lexsort((sel, np.asarray(t_entry, dtype=np.float64)[sel], o))
    o_sorted = o[order]
    first = np.ones(o_sorted.size, dtype=bool)
    first[1:] = o_sorted[1:] != o_sorted[:-1]
    chosen[o_sorted[first]] = sel[order][first]
    return chosen


def update_latch(
    latched_intruder: IntArray,
    candidate_intruder: IntArray,
    plan_conflict_with_latched: BoolArray,
    t_latched: FloatArray,
    t_candidate: FloatArray,
) -> IntArray:
    """New latched intruder per owner ("resolve until cleared", DESIGN 5).

    All arguments have the same shape (one entry per owner).

    Args:
        latched_intruder: intruder currently latched, -1 for none.
        candidate_intruder: earliest *detected* conflict (current velocities), -1 none.
        plan_conflict_with_latched: the plan velocity still conflicts with the
            latched intruder (within the look-ahead, hold radius, inside counts).
        t_latched: the plan's predicted entry time against the latched intruder, s.
        t_candidate: the candidate's predicted entry time, s.

    Returns:
        int64 array: ``candidate`` when there is one and (the latch is not kept or
        the candidate is strictly earlier, ``t_candidate < t_latched``); otherwise the
        latched intruder if kept (latched >= 0 and plan still in conflict); else -1.

    >>> update_latch(np.array([3, 3, 3, -1]), np.array([5, 5, -1, 5]),
    ...              np.array([True, True, False, False]),
    ...              np.array([10.0, 10.0, 10.0, np.inf]),
    ...              np.array([20.0, 5.0, np.inf, 7.0])).tolist()
    [3, 5, -1, 5]
    """
    lat = np.asarray(latched_intruder, dtype=np.int64)
    cand = np.asarray(candidate_intruder, dtype=np.int64)
    keep = (lat >= 0) & np.asarray(plan_conflict_with_latched, dtype=bool)
    earlier = np.asarray(t_candidate) < np.asarray(t_latched)
    switch = (cand >= 0) & (~keep | earlier)
    return np.where(switch, cand, np.where(keep, lat, -1)).astype(np.int64)


def sense_and_avoid(
    pos: FloatArray,
    vel: FloatArray,
    speed: FloatArray,
    equipped: BoolArray,
    v_plan: FloatArray,
    pair_w: IntArray,
    pair_i: IntArray,
    pair_j: IntArray,
    latched: IntArray,
    resolver: Resolver,
    params: SaaParams,
    envelope: Envelope | None = None,
) -> tuple[FloatArray, IntArray, IntArray]:
    """One SAA step for all equipped aircraft of all worlds (DESIGN 5; module doc).

    Args:
        pos: (W, N, 3) positions, m (real space).
        vel: (W, N, 3) current velocities, m/s.
        speed: (W, N) own cruise speeds, m/s.
        equipped: (W, N) True for aircraft running SAA (active UAS).
        v_plan: (W, N, 3) guidance (plan) velocity, m/s.
        pair_w, pair_i, pair_j: (P,) int64 ordered pairs (world, own, intruder) to
            consider; pairs whose own is not equipped or with i == j are ignored. The
            latched pair must be listed to be kept (else the latch is released).
        latched: (W, N) int64 latched intruder index per aircraft, -1 for none.
        resolver: a :class:`~hasim.saa.base.Resolver`. If it has a method
            ``with_z_scale(z_scale)`` (Mujumdar does), the resolver it returns for
            ``z_scale = R_h / R_v`` is used, so speeds are measured in real space.
        params: :class:`~hasim.saa.base.SaaParams`.
        envelope: optional (W, N) velocity envelope of every aircraft. When given,
            each resolution command is made flyable by
            :func:`hasim.saa.envelope.feasible_command` (clipped, or replaced by the
            nearest conflict-free flyable command when clipping would leave the
            conflict unresolved).

    Returns:
        ``(v_cmd, latched_new, n_conflicts)``: v_cmd (W, N, 3) commanded velocity, m/s,
        real space, equal to ``v_plan`` (bit for bit) wherever no resolution is
        active; latched_new (W, N) int64; n_conflicts (W,) int64 number of detected
        conflicting ordered pairs (step 1) per world.
    """
    k = params.z_scale
    resolver = _z_scaled(resolver, k)
    w_n, n_n = equipped.shape
    n_own = w_n * n_n
    pw = np.asarray(pair_w, dtype=np.int64)
    pi = np.asarray(pair_i, dtype=np.int64)
    pj = np.asarray(pair_j, dtype=np.int64)
    own_ok = np.asarray(equipped, dtype=bool)[pw, pi] & (pi != pj)
    owner = pw * n_n + pi
    if pw.size == 0:
        no_lat = np.full((w_n, n_n), -1, dtype=np.int64)
        return np.array(v_plan, dtype=np.float64, copy=True), no_lat, np.zeros(w_n, np.int64)

    pos_s = to_sphere_space(pos, k)
    vel_s = to_sphere_space(vel, k)
    plan_s = to_sphere_space(v_plan, k)
    r = pos_s[pw, pj] - pos_s[pw, pi]
    v_int = vel_s[pw, pj]
    v_cur = vel_s[pw, pi]
    v_pl = plan_s[pw, pi]

    c_cur, t_cur = detect(r, v_cur - v_int, params.radius_m, params.lookahead_s)
    c_pl, t_pl = detect(r, v_pl - v_int, params.hold_radius_m, params.lookahead_s)
    c_cur &= own_ok
    c_pl &= own_ok

    lat_flat = np.asarray(latched, dtype=np.int64).reshape(n_own)
    is_lat = own_ok & (lat_flat[owner] == pj)
    lat_pair = np.full(n_own, -1, dtype=np.int64)
    lat_pair[owner[is_lat]] = np.flatnonzero(is_lat)
    has_lat = lat_pair >= 0
    lp = np.where(has_lat, lat_pair, 0)
    cand = select_earliest(owner, t_cur, c_cur, n_own)
    has_cand = cand >= 0
    cp = np.where(has_cand, cand, 0)

    lat_intr = np.where(has_lat, lat_flat, -1)
    cand_intr = np.where(has_cand, pj[cp], -1)
    plan_conf = has_lat & c_pl[lp]
    t_lat = np.where(has_lat, t_pl[lp], np.inf)
    t_cand = np.where(has_cand, t_cur[cp], np.inf)
    new_lat = update_latch(lat_intr, cand_intr, plan_conf, t_lat, t_cand)

    took_cand = has_cand & (new_lat == cand_intr)
    chosen = np.where(took_cand, cand, np.where(new_lat >= 0, lat_pair, -1))
    owners = np.flatnonzero(chosen >= 0)
    ch = chosen[owners]
    v_cmd = resolve_chosen(
        v_plan, pos_s, vel_s, plan_s, speed, pw[ch], pi[ch], pj[ch], c_pl[ch],
        resolver, params, envelope,
    )  # fmt: skip
    n_conf = np.bincount(pw[c_cur], minlength=w_n).astype(np.int64)
    return v_cmd, new_lat.reshape(w_n, n_n), n_conf


def _z_scaled(resolver: Resolver, z_scale: float) -> Resolver:
    """The resolver to use in sphere space (its ``with_z_scale`` hook, if it has one)."""
    # the Protocol's members, tested directly: isinstance on a runtime Protocol costs
    # about 40 us, paid every step
    if not (hasattr(resolver, "name") and callable(getattr(resolver, "resolve", None))):
        raise TypeError(f"resolver must implement hasim.saa.Resolver, got {type(resolver)!r}")
    hook = getattr(resolver, "with_z_scale", None)
    if callable(hook):  # resolvers that measure speeds in real space (Mujumdar)
        out: Resolver = hook(z_scale)
        return out
    return resolver


def _compiled_resolve(resolver: Resolver) -> Any:
    """The resolver's ``resolve_compiled`` (its kernels), or None: also None for a
    subclass that overrides ``resolve`` below the class defining ``resolve_compiled``
    (its own ``resolve`` is then the one that must run)."""
    if not _kernels_repeat_resolve(type(resolver)):
        return None
    return resolver.resolve_compiled  # type: ignore[attr-defined]


@functools.lru_cache(maxsize=64)
def _kernels_repeat_resolve(cls: type) -> bool:
    """``cls`` has a ``resolve_compiled`` defined by the class whose ``resolve`` it
    inherits (once per class: the step loop asks at every step)."""
    owner = next((c for c in cls.__mro__ if "resolve_compiled" in c.__dict__), None)
    return owner is not None and getattr(cls, "resolve", None) is owner.__dict__.get("resolve")


def resolve_chosen(
    v_plan: FloatArray,
    pos_s: FloatArray,
    vel_s: FloatArray,
    plan_s: FloatArray,
    speed: FloatArray,
    cw: IntArray,
    ci: IntArray,
    cj: IntArray,
    use_plan: BoolArray,
    resolver: Resolver,
    params: SaaParams,
    envelope: Envelope | None = None,
    compiled: bool = False,
) -> FloatArray:
    """Step 4 of the SAA step: resolve the chosen rows, the plan velocity elsewhere.

    Args:
        v_plan: (W, N, 3) plan velocities, m/s (real space).
        pos_s, vel_s, plan_s: (W, N, 3) positions, current and plan velocities in
            sphere space.
        speed: (W, N) cruise speeds, m/s.
        cw, ci, cj: (C,) world, own aircraft and chosen intruder of every resolving
            aircraft, in increasing ``(cw, ci)`` order.
        use_plan: (C,) resolve the plan velocity (True: the plan conflicts with the
            chosen intruder) or else the current one.
        resolver: already adapted to sphere space (:func:`sense_and_avoid` does it).
        params: the SAA parameters.
        envelope: optional velocity envelope (module docstring, step 4). A resolver
            with ``own_volumes = True`` (``daa_bands``: it resolves against the DO-365
            volumes, not the ellipsoid) is only clipped to it.
        compiled: the envelope's grid choice by the compiled loop (same choice), and
            the resolver's ``resolve_compiled`` where it has one (SAA1, SAA2, MVP;
            the same bits).

    Returns:
        (W, N, 3) commanded velocity, m/s, real space: ``v_plan`` bit for bit on every
        row not listed.
    """
    r = pos_s[cw, cj] - pos_s[cw, ci]
    v_int = vel_s[cw, cj]
    base = np.where(use_plan[:, None], plan_s[cw, ci], vel_s[cw, ci])
    spd = np.asarray(speed)[cw, ci]
    return resolve_rows(v_plan, cw, ci, r, v_int, base, spd, resolver, params, envelope, compiled)


def resolve_rows(
    v_plan: FloatArray,
    cw: IntArray,
    ci: IntArray,
    r: FloatArray,
    v_int: FloatArray,
    base: FloatArray,
    spd: FloatArray,
    resolver: Resolver,
    params: SaaParams,
    envelope: Envelope | None = None,
    compiled: bool = False,
) -> FloatArray:
    """:func:`resolve_chosen` from the rows it gathers: ``r`` = ``p_j - p_i``, ``v_int``
    the intruder's velocity, ``base`` the velocity to resolve (all (C, 3), sphere space)
    and ``spd`` (C,) the cruise speed of each resolving aircraft ``(cw, ci)``. The same
    returns."""
    k = params.z_scale
    n_n = v_plan.shape[1]
    v_cmd = np.array(v_plan, dtype=np.float64, copy=True)
    if cw.size == 0:
        return v_cmd
    fast = _compiled_resolve(resolver) if compiled else None
    if fast is not None:  # a resolver with kernels of its own (SAA1, SAA2, MVP): same bits
        v_res = fast(r, base, v_int, params.hold_radius_m, spd)
    else:
        v_res = resolver.resolve(r, base, v_int, params.hold_radius_m, spd)
    v_real = from_sphere_space(v_res, k)
    if envelope is not None and not getattr(resolver, "own_volumes", False):
        v_real = feasible_command(
            v_real, r, v_int, k, params.hold_radius_m, params.lookahead_s,
            envelope.take((cw, ci)), compiled=compiled,
        )  # fmt: skip
    elif envelope is not None:  # a resolver judged on its own volumes: clipped only
        v_real = clip_to_envelope(v_real, envelope.take((cw, ci)))
    v_cmd.reshape(-1, 3)[cw * n_n + ci] = v_real
    return v_cmd


def sense_and_avoid_compiled(
    pos: FloatArray,
    vel: FloatArray,
    speed: FloatArray,
    equipped: BoolArray,
    active: BoolArray,
    v_plan: FloatArray,
    latched: IntArray,
    resolver: Resolver,
    params: SaaParams,
    envelope: Envelope | None = None,
) -> tuple[FloatArray, IntArray, IntArray]:
    """:func:`sense_and_avoid` over every pair, with steps 1-3 and the envelope's grid compiled.

    The compiled scan (:func:`hasim.saa.compiled.scan_chosen_rows`) finds its own pairs
    (no pair list), takes the arrays to sphere space and gathers the chosen rows;
    ``active`` (W, N) says which aircraft can be intruders. Step 4 is
    :func:`resolve_rows`, as in the reference path. Same returns as
    :func:`sense_and_avoid`.

    Raises:
        hasim.saa.compiled.NumbaMissingError: numba is not installed.
    """
    from hasim.saa.compiled import scan_chosen_rows

    k = params.z_scale
    resolver = _z_scaled(resolver, k)
    new_lat, n_conf, cw, ci, _, r, v_int, base, spd = scan_chosen_rows(
        pos, vel, v_plan, speed, np.asarray(equipped, dtype=bool),
        np.asarray(active, dtype=bool), latched, k, params.radius_m,
        params.hold_radius_m, params.lookahead_s,
    )  # fmt: skip
    v_cmd = resolve_rows(
        v_plan, cw, ci, r, v_int, base, spd, resolver, params, envelope, compiled=True
    )
    return v_cmd, new_lat, n_conf
