"""Turn validated scenario configs into engine inputs, in SI units (DESIGN 1-3, 8).

:func:`build_scenario` makes one world (W = 1); :func:`build_batch` stacks several
single-world scenarios into W worlds padded with inactive slots, so a Monte Carlo
of encounters is one batched simulation (DESIGN 2).

Initial state (engine API): heading ``psi`` from ``heading_deg`` or, when absent,
towards the first target (destination or first waypoint) in the horizontal plane;
pitch ``theta = asin(vz / v)`` from the vertical rate; ``v = |v| (sin psi cos theta,
cos psi cos theta, sin theta)`` (paper eqs 5-7). Commands start equal to the state,
so a level-0 pilot flies straight on (paper III-A). Unused waypoint slots repeat
the last waypoint. Padding slots are inactive, at rest at the origin, without pilot.

Pilots: aircraft with identical pilot specs (name, horizon, base level, variant;
:class:`hasim.pilots.registry.PilotSpec`) share one policy of the
:class:`~hasim.pilots.base.PilotSet`, in order of first appearance; ``state.level``
starts at each pilot's (base) level, -1 for UAS.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hasim.dynamics.params import DynamicsParams
from hasim.dynamics.state import (
    MANNED,
    UAS,
    AircraftState,
    FlightPlan,
    heading_pitch_to_velocity,
    velocity_to_heading_pitch,
)
from hasim.io import UserError
from hasim.kernels import auto_kernels
from hasim.pilots.base import PilotPolicy, PilotSet
from hasim.pilots.registry import PilotSpec
from hasim.saa.base import SaaParams
from hasim.scenarios.daa_section import daa_params
from hasim.scenarios.loader import ScenarioError
from hasim.scenarios.schema import PointConfig, ScenarioConfig
from hasim.scenarios.tracks import recorded_tracks, track_si
from hasim.sim.params import BoxParams, SimParams
from hasim.types import FloatArray, Int8Array
from hasim.units import deg_to_rad, fpm_to_mps, ft_to_m, kt_to_mps, nm_to_m

__all__ = ["Built", "build_batch", "build_scenario", "sim_params"]


@dataclass(frozen=True)
class Built:
    """Everything :func:`hasim.sim.engine.simulate` needs besides the random generator.

    Attributes:
        state: initial state, (W, N) slots.
        plan: flight plans.
        params: simulation parameters (SI).
        pilots: pilot policies and their (W, N) assignment.
        ids: aircraft ids of world 0's slots (length N; padding slots ``"_pad<k>"``).
        world_ids: ids of every world's slots (W tuples of length N).
        frame_deg: the ``[frame]`` origin (lat0, lon0), deg, of the scenario (of every
            world of a batch), or None: no geographic frame.
    """

    state: AircraftState
    plan: FlightPlan
    params: SimParams
    pilots: PilotSet
    ids: tuple[str, ...]
    world_ids: tuple[tuple[str, ...], ...]
    frame_deg: tuple[float, float] | None = None


def sim_params(cfg: ScenarioConfig) -> SimParams:
    """The SI simulation parameters of a config (every value from the config).

    ``[sim] kernels`` absent: :func:`hasim.kernels.auto_kernels` of the run's
    aircraft-steps (compiled for long runs; the same results either way).
    """
    dyn, box, sep, saa = cfg.dynamics, cfg.box, cfg.separation, cfg.saa
    hx, hy = box.half_extent_m()
    n_steps = round(cfg.sim.duration_s / cfg.sim.dt_s)
    return SimParams(
        duration_s=cfg.sim.duration_s,
        dt_s=cfg.sim.dt_s,
        decision_period_s=cfg.sim.decision_period_s,
        kernels=cfg.sim.kernels or auto_kernels(len(cfg.aircraft) * n_steps),
        los_h_m=nm_to_m(sep.horizontal_nm),
        los_v_m=ft_to_m(sep.vertical_ft),
        nmac_h_m=ft_to_m(sep.nmac_horizontal_ft),
        nmac_v_m=ft_to_m(sep.nmac_vertical_ft),
        saa=SaaParams(
            resolver=saa.resolver,
            lookahead_s=saa.lookahead_s,
            r_h_m=nm_to_m(saa.zone_horizontal_nm),
            r_v_m=ft_to_m(saa.zone_vertical_ft),
            mujumdar_mode=saa.mujumdar_mode,
            clear_margin=saa.clear_margin,
        ),
        saa_equipped=saa.equipped,
        dynamics=DynamicsParams(
            manned_tau_s=dyn.manned_tau_s,
            uas_tau_s=dyn.uas_tau_s,
            floor_m=ft_to_m(box.floor_ft),
            ceiling_m=ft_to_m(box.ceiling_ft),
            uas_max_climb_mps=fpm_to_mps(dyn.uas_max_climb_fpm),
            uas_max_descent_mps=fpm_to_mps(dyn.uas_max_descent_fpm),
            uas_min_speed_mps=kt_to_mps(dyn.uas_min_speed_kt),
            uas_max_speed_mps=kt_to_mps(dyn.uas_max_speed_kt),
            max_pitch_rad=deg_to_rad(dyn.manned_max_pitch_deg),
        ),
        box=BoxParams(x_min_m=-hx, x_max_m=hx, y_min_m=-hy, y_max_m=hy),
        uas_capture_radius_m=nm_to_m(dyn.uas_capture_radius_nm),
        record_every_s=cfg.sim.record_every_s,
        daa=None if cfg.daa is None else daa_params(cfg.daa),
    )


@dataclass(frozen=True)
class _World:
    """One world's per-aircraft arrays, (N, ...) without the world axis."""

    pos: FloatArray
    vel: FloatArray
    speed: FloatArray
    psi: FloatArray
    theta: FloatArray
    kind: Int8Array
    level: Int8Array
    waypoints: list[FloatArray]
    level_off: FloatArray  # (N,) m, NaN: none
    tracks: list[FloatArray | None]  # per aircraft: its track's rows in SI (track_si)
    pilots: list[PilotSpec | None]
    ids: list[str]
    source: str


def _horizontal(cfg: ScenarioConfig, points: Sequence[PointConfig]) -> FloatArray:
    """(P, 2) local x, y in m of points given as x_nm/y_nm or lat_deg/lon_deg."""
    xy = np.zeros((len(points), 2))
    geo = np.array([p.lat_deg is not None for p in points], dtype=bool)
    for k, p in enumerate(points):
        if not geo[k]:
            xy[k] = (nm_to_m(float(p.x_nm or 0.0)), nm_to_m(float(p.y_nm or 0.0)))
    if geo.any():
        from hasim.geometry.frames import latlon_to_local

        assert cfg.frame is not None  # the schema requires [frame] for lat/lon
        lat = np.array([p.lat_deg for p in points if p.lat_deg is not None])
        lon = np.array([p.lon_deg for p in points if p.lon_deg is not None])
        x, y = latlon_to_local(lat, lon, cfg.frame.lat0_deg, cfg.frame.lon0_deg)
        xy[geo, 0], xy[geo, 1] = x, y
    return xy


def _wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    a = math.remainder(angle, 2.0 * math.pi)
    return math.pi if a == -math.pi else a


def _world(cfg: ScenarioConfig) -> _World:
    src = cfg.name or "<scenario>"
    acs = cfg.aircraft
    n = len(acs)
    # Every point of the file (starts first, then the targets) projected in one call.
    starts = [
        PointConfig(x_nm=a.x_nm, y_nm=a.y_nm, lat_deg=a.lat_deg, lon_deg=a.lon_deg, alt_ft=a.alt_ft)
        for a in acs
    ]
    targets = [a.targets() for a in acs]
    flat = [p for ts in targets for p in ts]
    xy = _horizontal(cfg, starts + flat)
    start_xy, target_xy = xy[:n], xy[n:]
    hx, hy = cfg.box.half_extent_m()
    pos = np.zeros((n, 3))
    speed, psi, theta = np.zeros(n), np.zeros(n), np.zeros(n)
    waypoints: list[FloatArray] = []
    offset = 0
    for i, ac in enumerate(acs):
        pos[i] = (start_xy[i, 0], start_xy[i, 1], ft_to_m(ac.alt_ft))
        k = len(targets[i])
        wp = np.column_stack(
            [target_xy[offset : offset + k], [ft_to_m(p.alt_ft) for p in targets[i]]]
        )
        offset += k
        waypoints.append(wp)
        if ac.uses_latlon and (abs(pos[i, 0]) > hx or abs(pos[i, 1]) > hy):
            raise ScenarioError(src, f"aircraft[{i}].lat_deg", "start is outside the box")
        if ac.heading_deg is not None:
            psi[i] = _wrap(deg_to_rad(ac.heading_deg))
        else:
            dx, dy = wp[0, 0] - pos[i, 0], wp[0, 1] - pos[i, 1]
            if math.hypot(dx, dy) < 1e-6:
                raise ScenarioError(
                    src,
                    f"aircraft[{i}].heading_deg",
                    "missing: the first target is straight above or below the start",
                )
            psi[i] = math.atan2(dx, dy)
        assert ac.speed_kt is not None  # filled or required by the schema
        speed[i] = kt_to_mps(ac.speed_kt)
        theta[i] = math.asin(fpm_to_mps(ac.vertical_rate_fpm) / speed[i])
    vel = heading_pitch_to_velocity(speed, psi, theta)
    tracks = [None if a.track is None else track_si(a.track) for a in acs]
    if any(t is not None for t in tracks):
        assert cfg.frame is not None  # a track's start is lat/lon: the schema asks a frame
        for i, si in enumerate(tracks):
            if si is not None:  # the track's first row is the start
                vel[i] = recorded_tracks([[si]], 1, _frame_of(cfg)).vel[0, 0, 0]
                speed[i] = float(np.linalg.norm(vel[i]))
    kind = np.array([UAS if a.kind == "uas" else MANNED for a in acs], dtype=np.int8)
    is_uas = kind == UAS
    _, psi_v, theta_v = velocity_to_heading_pitch(vel)
    psi = np.where(is_uas, psi_v, psi)
    theta = np.where(is_uas, theta_v, theta)
    specs = [
        None
        if a.pilot is None
        else PilotSpec.of(a.pilot, a.pilot_horizon_nm, a.pilot_base_level, a.pilot_dynamic_variant)
        for a in acs
    ]
    level = np.array([-1 if p is None else p.level for p in specs], dtype=np.int8)
    return _World(
        pos=pos,
        vel=vel,
        speed=speed,
        psi=psi,
        theta=theta,
        kind=kind,
        level=level,
        waypoints=waypoints,
        level_off=np.array(
            [np.nan if a.level_off_ft is None else ft_to_m(a.level_off_ft) for a in acs]
        ),
        tracks=tracks,
        pilots=specs,
        ids=[a.id for a in acs],
        source=src,
    )


def _stack(
    worlds: Sequence[_World], params: SimParams, frame_deg: tuple[float, float] | None = None
) -> Built:
    """Stack worlds into (W, N) arrays, padding short worlds with inactive slots."""
    w = len(worlds)
    n = max(len(x.ids) for x in worlds)
    k_max = max(len(wp) for x in worlds for wp in x.waypoints)
    pos = np.zeros((w, n, 3))
    vel = np.zeros((w, n, 3))
    speed, psi, theta = np.zeros((w, n)), np.zeros((w, n)), np.zeros((w, n))
    kind = np.full((w, n), MANNED, dtype=np.int8)
    level = np.full((w, n), -1, dtype=np.int8)
    active = np.zeros((w, n), dtype=bool)
    waypoints = np.zeros((w, n, k_max, 3))
    n_wp = np.ones((w, n), dtype=np.int64)
    level_off = np.full((w, n), np.nan)
    assignment = np.full((w, n), -1, dtype=np.int64)
    specs: dict[PilotSpec, tuple[int, str, int]] = {}  # spec -> (policy index, source, aircraft)
    world_ids: list[tuple[str, ...]] = []
    for wi, x in enumerate(worlds):
        m = len(x.ids)
        pos[wi, :m], vel[wi, :m], speed[wi, :m] = x.pos, x.vel, x.speed
        psi[wi, :m], theta[wi, :m] = x.psi, x.theta
        kind[wi, :m], level[wi, :m], active[wi, :m] = x.kind, x.level, True
        level_off[wi, :m] = x.level_off
        for j, wp in enumerate(x.waypoints):
            waypoints[wi, j, : len(wp)] = wp
            waypoints[wi, j, len(wp) :] = wp[-1]
            n_wp[wi, j] = len(wp)
        for j, spec in enumerate(x.pilots):
            if spec is not None:
                if spec not in specs:
                    specs[spec] = (len(specs), x.source, j)
                assignment[wi, j] = specs[spec][0]
        world_ids.append((*x.ids, *(f"_pad{j}" for j in range(m, n))))
    policies: list[PilotPolicy] = []
    for spec, (_, source, j) in specs.items():  # insertion order = policy index
        try:
            policies.append(spec.build())
        except UserError as exc:
            raise ScenarioError(source, f"aircraft[{j}].pilot", str(exc)) from None
    state = AircraftState(
        t=0.0,
        pos=pos,
        vel=vel,
        speed=speed,
        psi=psi,
        theta=theta,
        psi_cmd=psi.copy(),
        theta_cmd=theta.copy(),
        vel_cmd=vel.copy(),
        kind=kind,
        active=active,
        wp_index=np.zeros((w, n), dtype=np.int64),
        level=level,
    )
    state.validate()
    tracks = None
    if frame_deg is not None and any(t is not None for x in worlds for t in x.tracks):
        rows = [[*x.tracks, *([None] * (n - len(x.tracks)))] for x in worlds]
        tracks = recorded_tracks(rows, n, frame_deg)
    plan = FlightPlan(
        start=pos.copy(),
        waypoints=waypoints,
        n_waypoints=n_wp,
        level_off_m=level_off if np.isfinite(level_off).any() else None,
        tracks=tracks,
    )
    return Built(
        state=state,
        plan=plan,
        params=params,
        pilots=PilotSet(policies=tuple(policies), assignment=assignment),
        ids=world_ids[0],
        world_ids=tuple(world_ids),
    )


def build_scenario(cfg: ScenarioConfig) -> Built:
    """One world (W = 1) from a validated config, in SI units.

    Raises:
        ScenarioError: a problem only visible after projecting lat/lon (start
            outside the box, no heading and the target straight above the start).
    """
    frame = _frame(cfg)
    return dataclasses.replace(_stack([_world(cfg)], sim_params(cfg), frame), frame_deg=frame)


def _frame(cfg: ScenarioConfig) -> tuple[float, float] | None:
    return None if cfg.frame is None else (cfg.frame.lat0_deg, cfg.frame.lon0_deg)


def _frame_of(cfg: ScenarioConfig) -> tuple[float, float]:
    frame = _frame(cfg)
    assert frame is not None
    return frame


def build_batch(cfgs: Sequence[ScenarioConfig], *, own_durations: bool = False) -> Built:
    """Stack single-world scenarios into W = len(cfgs) worlds (batched Monte Carlo).

    Worlds with fewer aircraft are padded with inactive slots. All configs must
    give the same simulation parameters (``[sim]`` apart from the seed,
    ``[separation]``, ``[saa]``, ``[dynamics]``, ``[box]``): the engine steps
    every world with one set.

    Args:
        cfgs: the scenarios, one per world.
        own_durations: the worlds may differ in ``sim.duration_s`` too (for
            :func:`hasim.sim.engine.simulate_worlds`, which takes one duration per
            world); ``params.duration_s`` is then the first config's.

    Raises:
        ScenarioError: an empty batch, or parameters that differ from the first config's.
    """
    if not cfgs:
        raise ScenarioError("batch", "", "no scenarios to stack")
    params = sim_params(cfgs[0])
    for k, cfg in enumerate(cfgs[1:], start=1):
        other = sim_params(cfg)
        if own_durations:  # (and so perhaps another automatic kernel path: the same bits)
            other = dataclasses.replace(other, duration_s=params.duration_s, kernels=params.kernels)
        if other != params:
            raise ScenarioError(
                f"batch[{k}] ({cfg.name})",
                "",
                "simulation parameters differ from batch[0]; a batch shares one set",
            )
    frames = {_frame(cfg) for cfg in cfgs}
    frame = frames.pop() if len(frames) == 1 else None
    if frame is None and any(a.track is not None for cfg in cfgs for a in cfg.aircraft):
        raise ScenarioError("batch", "", "worlds with recorded tracks must share one [frame]")
    worlds = [_world(cfg) for cfg in cfgs]
    return dataclasses.replace(_stack(worlds, params, frame), frame_deg=frame)
