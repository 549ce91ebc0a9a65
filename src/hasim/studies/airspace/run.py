"""One run of the crowded airspace under a responsibility mode (DESIGN 7, 8.3; paper II, IV-B).

A run is a pure function of (:class:`AirspaceRunConfig`, seed). The seed's
:class:`numpy.random.SeedSequence` spawns three streams: the synthetic traffic
(:func:`hasim.scenarios.traffic.generate_airspace`), the pilot-level assignment
(:func:`hasim.studies.airspace.levels.assign_levels`) and the engine's generator.
The same seed therefore gives the same traffic and the same levels in every mode and
with every resolver (a paired design: modes are compared on identical traffic).

Duration: ``duration_s`` when given; otherwise *auto*, long enough for the UAS to
complete their plans: ``1.25 x`` the longest UAS plan (3D polyline from the start
through every waypoint) flown at the UAS's speed (340 kt), plus 300 s, rounded up to
a whole minute (SAA detours and the slower resolution speeds need the margin). On
the paper's traffic this is 40-90 min.

:func:`expand` gives the scenario of a run (a plain :class:`ScenarioConfig`,
runnable by ``hasim run``); :func:`simulate_airspace` simulates it and returns the
summary (:func:`hasim.sim.summary.summarize` plus the figures of DESIGN 7 below);
the run kind of the study runner is
:data:`hasim.studies.airspace.batch.AIRSPACE_RUN`. Writing a run directory
(``hasim airspace``) is :func:`hasim.studies.airspace.rundir.run_airspace`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hasim.dynamics.state import AircraftState
from hasim.scenarios import limits as L
from hasim.scenarios.airspace_config import AirspaceParams
from hasim.scenarios.fields import ResolverName
from hasim.scenarios.loader import parse_scenario, read_toml, validate_model
from hasim.scenarios.schema import ScenarioConfig
from hasim.studies.airspace.levels import LevelMix, Mode, apply_mode, assign_levels
from hasim.studies.airspace.summary import reference_key, run_summary
from hasim.types import BoolArray, FloatArray, Int8Array
from hasim.units import ft_to_m, kt_to_mps, nm_to_m

__all__ = [
    "AUTO_DURATION_FACTOR",
    "AUTO_DURATION_MARGIN_S",
    "AirspaceOutcome",
    "AirspaceRunConfig",
    "AirspaceSaa",
    "Expanded",
    "Snapshot",
    "auto_duration_s",
    "expand",
    "load_airspace_run",
    "parse_airspace_run",
    "simulate_airspace",
    "trained_pilots_available",
]

AUTO_DURATION_FACTOR: float = 1.25
"""Auto duration: this many times the longest UAS plan time at its speed..."""
AUTO_DURATION_MARGIN_S: float = 300.0
"""...plus this many seconds, rounded up to a whole minute."""


class AirspaceSaa(BaseModel):
    """``[saa]`` of an airspace run: the UAS's sense-and-avoid parameters (absent: the
    scenario defaults, docs/scenarios.md; the resolver and who is equipped are the mode's).

    Attributes:
        lookahead_s: conflict detection look-ahead, s (default 120).
        zone_horizontal_nm: protected zone's horizontal semi-axis R_h, nm (default 6.5).
        zone_vertical_ft: its vertical semi-axis R_v, ft (default 1800).
    """

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    # the scenario's own ranges (hasim.scenarios.limits), so that a study refuses a value
    # when it is planned, not run by run when each run builds its scenario
    lookahead_s: float | None = Field(
        None, ge=L.MIN_LOOKAHEAD_S, le=L.MAX_LOOKAHEAD_S, description="Look-ahead, s."
    )
    zone_horizontal_nm: float | None = Field(
        None, ge=L.MIN_ZONE_NM, le=L.MAX_ZONE_NM, description="R_h, nm."
    )
    zone_vertical_ft: float | None = Field(
        None, ge=L.MIN_ZONE_FT, le=L.MAX_ZONE_FT, description="R_v, ft."
    )


class AirspaceDaa(BaseModel):
    """``[daa]`` of an airspace run: the UAS's DO-365 alerting (the scenario's ``[daa]``,
    docs/scenarios.md; the run summary gains the ``daa_*`` figures, docs/daa.md)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    alerting: Literal["DO_365B_no_SUM", "DO_365B_no_SUM_Phase_II", "DO_365B_no_SUM_Non_Coop"] = (
        Field("DO_365B_no_SUM", description="Alerting preset.")
    )


class AirspaceRunConfig(BaseModel):
    """One crowded-airspace run (``hasim airspace --config FILE.toml``; docs/responsibility.md).

    Attributes:
        mode: responsibility mode, ``"manned"``, ``"shared"`` or ``"uas"``.
        resolver: UAS resolver (``fasano``/``saa1``, ``mujumdar``/``saa2``, ``mvp``).
        duration_s: simulated time, s (absent: auto, see the module docstring).
        record_every_s: trajectory snapshot period, s (when trajectories are written).
        pilots: ``"trained"`` (the shipped level-k policies) or ``"level0"``: every
            manned aircraft flies level-0 in place of levels 1 and 2 (a stand-in for
            when the policies are not available; the assignment is still drawn).
        levels: the level mix of the manned pilots (:class:`LevelMix`).
        traffic: the synthetic traffic generator's parameters (docs/traffic.md).
        saa: the UAS's SAA look-ahead and zone (:class:`AirspaceSaa`; absent: defaults).
        daa: the UAS's DO-365 alerting (:class:`AirspaceDaa`; absent: off).
        kernels: the engine's kernels, ``"numpy"`` or ``"compiled"`` (``[sim] kernels``;
            absent: automatic, compiled for the paper's runs; the same results,
            docs/benchmarks.md "Kernels").
    """

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    mode: Mode = Field("shared", description="Responsibility mode.")
    resolver: ResolverName = Field("fasano", description="UAS resolver.")
    duration_s: float | None = Field(None, gt=0, description="Simulated time, s (absent: auto).")
    record_every_s: float | None = Field(None, gt=0, description="Trajectory period, s.")
    pilots: Literal["trained", "level0"] = Field("trained", description="Pilot models.")
    levels: LevelMix = Field(default_factory=LevelMix, description="Level mix.")
    traffic: AirspaceParams = Field(default_factory=AirspaceParams, description="Traffic.")
    kernels: Literal["numpy", "compiled"] | None = Field(
        None, description='Engine kernels: "numpy" or "compiled" (absent: automatic).'
    )
    saa: AirspaceSaa | None = Field(None, description="UAS sense-and-avoid parameters.")
    daa: AirspaceDaa | None = Field(
        None, description="DO-365 alerting of the UAS (absent: off; docs/daa.md)."
    )


def parse_airspace_run(data: Mapping[str, Any], source: str = "<airspace>") -> AirspaceRunConfig:
    """Validate an airspace-run config given as a dict (a TOML file's tables).

    Raises:
        ScenarioError: ``<source>: <field>: <problem>`` for the first problem.
    """
    return validate_model(AirspaceRunConfig, data, source)


def load_airspace_run(
    path: Path | None, overrides: Mapping[str, Any] | None = None
) -> AirspaceRunConfig:
    """The run config of the TOML file ``path`` (None: the defaults), with the fields of
    ``overrides`` replacing the file's.

    Raises:
        ScenarioError: an unreadable or invalid file, or an invalid override.
    """
    data = {} if path is None else read_toml(path, "an airspace run config")
    data.update(overrides or {})
    return parse_airspace_run(data, "flags" if path is None else str(path))


def trained_pilots_available(horizon_nm: float = 10.0) -> bool:
    """True when the shipped level-1/2 policies load (``get_pilot("dynamic")`` works)."""
    from hasim.pilots.registry import PilotUnavailableError, get_pilot

    try:
        get_pilot("dynamic", horizon_nm=horizon_nm, base_level=1)
    except PilotUnavailableError:
        return False
    return True


def auto_duration_s(scenario: ScenarioConfig) -> float:
    """Auto duration of a scenario's run, s: 1.25 x the longest UAS plan time + 300 s, whole min.

    The plan time of a UAS is the 3D length of its polyline (start, then every
    waypoint) divided by its speed. A scenario without UAS gets 3600 s.
    """
    longest = 0.0
    for ac in scenario.aircraft:
        if ac.kind != "uas" or ac.speed_kt is None:
            continue
        xyz = []
        for x, y, z in [(ac.x_nm, ac.y_nm, ac.alt_ft)] + [
            (p.x_nm, p.y_nm, p.alt_ft) for p in ac.targets()
        ]:
            if x is None or y is None:
                raise ValueError(f"{ac.id}: auto duration needs x_nm/y_nm positions")
            xyz.append((nm_to_m(x), nm_to_m(y), ft_to_m(z)))
        length = float(np.linalg.norm(np.diff(np.asarray(xyz), axis=0), axis=1).sum())
        longest = max(longest, length / kt_to_mps(ac.speed_kt))
    if longest == 0.0:
        return 3600.0
    return 60.0 * math.ceil((AUTO_DURATION_FACTOR * longest + AUTO_DURATION_MARGIN_S) / 60.0)


@dataclass(frozen=True)
class Expanded:
    """The scenario of a run and what the expansion drew.

    Attributes:
        scenario: the full scenario (traffic, pilots of the mode, ``[saa]``, ``[sim]``).
        assigned_levels: (M,) the drawn level of each manned aircraft (file order).
        flown_levels: (M,) the (base) level each one flies (0 in ``uas`` mode and with
            the level-0 stand-in).
        duration_rule: ``"given"`` or ``"auto"``.
        engine_seed: seeds the engine's ``np.random.default_rng`` (also ``sim.seed``).
    """

    scenario: ScenarioConfig
    assigned_levels: Int8Array
    flown_levels: Int8Array
    duration_rule: str
    engine_seed: int


def expand(cfg: AirspaceRunConfig, seed: int) -> Expanded:
    """The scenario of the run (cfg, seed): traffic, level assignment, mode, duration."""
    traffic_ss, levels_ss, engine_ss = np.random.SeedSequence(seed).spawn(3)
    base = _generate(cfg.traffic, np.random.default_rng(traffic_ss))
    n_manned = sum(1 for a in base.aircraft if a.kind == "manned")
    assigned = assign_levels(n_manned, cfg.levels.shares, np.random.default_rng(levels_ss))
    stand_in = cfg.pilots == "level0"
    moded = apply_mode(base, cfg.mode, cfg.resolver, assigned, cfg.levels, level0_stand_in=stand_in)
    flown = np.zeros_like(assigned) if (cfg.mode == "uas" or stand_in) else assigned.copy()
    duration = cfg.duration_s if cfg.duration_s is not None else auto_duration_s(moded)
    engine_seed = int(engine_ss.generate_state(1, np.uint32)[0])
    data = moded.model_dump(mode="json", exclude_none=True)
    if cfg.saa is not None:
        data["saa"] = {**data.get("saa", {}), **cfg.saa.model_dump(exclude_none=True)}
    if cfg.daa is not None:
        data["daa"] = {"alerting": cfg.daa.alerting, "table": False}  # the figures only
    data["name"] = f"airspace_{cfg.mode}_{cfg.resolver}_seed{seed}"
    data["description"] = (
        f"{data.get('description', '')} | hasim airspace: mode {cfg.mode}, resolver "
        f"{cfg.resolver}, pilots {cfg.pilots}, seed {seed}"
    )
    data["sim"] = {**data["sim"], "duration_s": float(duration), "seed": engine_seed}
    if cfg.record_every_s is not None:
        data["sim"]["record_every_s"] = cfg.record_every_s
    if cfg.kernels is not None:
        data["sim"]["kernels"] = cfg.kernels
    scenario = parse_scenario(data, f"airspace run seed {seed}")
    rule = "given" if cfg.duration_s is not None else "auto"
    return Expanded(scenario, assigned, flown.astype(np.int8), rule, engine_seed)


def _generate(params: AirspaceParams, rng: np.random.Generator) -> ScenarioConfig:
    from hasim.scenarios.traffic import generate_airspace

    return generate_airspace(rng, params)


@dataclass(frozen=True)
class Snapshot:
    """Positions of every aircraft at one instant (for the plan view).

    Attributes:
        t_s: time, s.
        pos: (N, 3) positions, m. kind: (N,) MANNED/UAS. active: (N,) still flying.
    """

    t_s: float
    pos: FloatArray
    kind: Int8Array
    active: BoolArray


class _SnapshotRecorder:
    """A :class:`~hasim.sim.recorder.Recorder` that keeps world 0 at ``t_s`` (and forwards)."""

    def __init__(self, t_s: float, every_s: float, inner: Any | None = None) -> None:
        self.t_s = t_s
        self.every_s = every_s
        self.inner = inner
        self.snapshot: Snapshot | None = None

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        if self.inner is not None:
            self.inner.record(state, in_los)
        if self.snapshot is None and abs(state.t - self.t_s) < 1e-6 * max(1.0, self.t_s):
            self.snapshot = Snapshot(
                state.t, state.pos[0].copy(), state.kind[0].copy(), state.active[0].copy()
            )

    def close(self) -> None:
        if self.inner is not None:
            self.inner.close()

    def abort(self) -> None:
        if self.inner is not None:
            self.inner.abort()


@dataclass(frozen=True)
class AirspaceOutcome:
    """What :func:`simulate_airspace` returns.

    Attributes:
        summary: the JSON-ready summary (``summary.json``).
        expanded: the run's scenario and levels.
        built: the engine inputs (:class:`hasim.scenarios.build.Built`).
        snapshot: the state at the requested snapshot time (None when not asked for).
    """

    summary: dict[str, Any]
    expanded: Expanded
    built: Any
    snapshot: Snapshot | None


def simulate_airspace(
    cfg: AirspaceRunConfig,
    seed: int,
    *,
    trajectory_path: Path | None = None,
    snapshot_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    expanded: Expanded | None = None,
) -> AirspaceOutcome:
    """Expand and simulate one run; its summary (DESIGN 7 figures, levels, timings).

    Args:
        cfg: the run config.
        seed: the run's seed.
        trajectory_path: stream trajectories there (every ``record_every_s``, else dt).
        snapshot_s: also keep the state at this time (a multiple of the recording period).
        progress: callback ``(steps_done, n_steps)``.
        expanded: :func:`expand` of (cfg, seed), if already computed.

    Returns:
        The outcome; ``summary`` holds :func:`hasim.sim.summary.summarize`'s keys plus
        ``mode``, ``resolver``, ``seed``, ``pilots``, ``duration_s``, ``duration_rule``,
        ``mean_extra_path_nm_manned``/``_uas``, ``uas_completion``, the level counts
        ``n_level{k}_assigned``/``n_level{k}``, the manned-UAS ``encounters`` and their
        scalar figures (:mod:`hasim.studies.airspace.interaction`) and ``timings``
        (nested: wall times and simulated seconds per wall second; not a result).

    Raises:
        hasim.io.UserError: the trained pilots cannot be loaded (``pilots = "trained"``).
    """
    from hasim.scenarios.build import build_scenario
    from hasim.sim.engine import simulate
    from hasim.sim.recorder import FanOut, ParquetRecorder
    from hasim.studies.airspace.interaction import encounter_tracker

    t0 = time.perf_counter()
    exp = expanded or expand(cfg, seed)
    built = build_scenario(exp.scenario)
    t1 = time.perf_counter()
    dt = exp.scenario.sim.dt_s
    every = exp.scenario.sim.record_every_s or dt
    inner = (
        ParquetRecorder(trajectory_path, built.ids, every, frame_deg=built.frame_deg)
        if trajectory_path
        else None
    )
    recorder: _SnapshotRecorder | None = None
    snapshot: Snapshot | None = None
    if snapshot_s == 0.0:  # the initial state: no recorder needed for it
        s0 = built.state
        snapshot = Snapshot(0.0, s0.pos[0].copy(), s0.kind[0].copy(), s0.active[0].copy())
    if inner is not None:  # trajectories (and a later snapshot among their instants)
        recorder = _SnapshotRecorder(snapshot_s or -1.0, every, inner)
    elif snapshot_s is not None and snapshot_s > 0.0:  # a snapshot only
        recorder = _SnapshotRecorder(snapshot_s, snapshot_s)
    rng = np.random.default_rng(exp.engine_seed)
    duration = exp.scenario.sim.duration_s
    tracker = encounter_tracker(
        built.state, built.plan, built.params, cfg.levels.horizon_nm, [duration],
        [reference_key(cfg, seed)],
    )  # fmt: skip
    t_ref = time.perf_counter()
    both = FanOut([tracker] if recorder is None else [tracker, recorder], dt)
    try:
        result = simulate(built.state, built.plan, built.params, built.pilots, rng, both, progress)
    except BaseException:
        both.abort()
        raise
    both.close()
    if recorder is not None:
        snapshot = snapshot or recorder.snapshot
    t2 = time.perf_counter()
    timings = {
        "expand_build_s": round(t1 - t0, 6),
        "reference_s": round(t_ref - t1, 6),
        "simulate_s": round(t2 - t_ref, 6),
        "sim_s_per_wall_s": round(duration / (t2 - t_ref), 3) if t2 > t_ref else None,
        **{f"{k}_s": round(v, 6) for k, v in result.timings_s.items()},
    }
    out = run_summary(cfg, seed, exp, built.ids, result, tracker.world(0, built.ids), timings)
    return AirspaceOutcome(out, exp, built, snapshot)
