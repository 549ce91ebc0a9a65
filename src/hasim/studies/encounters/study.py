"""The single-encounter study of paper Fig. 5 (paper IV-A; DESIGN 8.1, 9.1; issue 5).

For each distance horizon d_h and each pairing (``L1vL0``: a level-1 ownship against a
level-0 intruder; ``D1vL1``: a dynamic level-k pilot of base level 1 against a level-1
pilot; ...) the same ``n`` random encounters (:func:`hasim.scenarios.encounters.
generate_encounters`, drawn once from ``default_rng(seed)``) fly as ONE batched
simulation (W = n worlds of 2 aircraft). Sharing the encounters makes the differences
between pairings paired comparisons. Each encounter is also labelled "difficult to
resolve" for its horizon (:func:`hasim.studies.encounters.difficult.label_difficult`) with
the study's end time, so the label is exactly what the simulation can count: once with
the joint label and once per set of responding pilots of the pairings (the per-pairing
label).

Duration: every world is simulated until the last encounter of the set is
``post_cpa_s`` (60 s) past its closest point of approach, ``ceil(max t_cpa +
post_cpa_s)`` seconds, so both aircraft of every encounter have passed the CPA (paper:
"until both passed"). The run is a pure function of the configuration: same seed, same
per-encounter outcomes (the simulation generator is seeded from the seed, the pairing
name and the horizon, so it does not depend on the order of the pairings).

The study's files (``summary.json``, ``encounters.parquet``, ``fig5.png``,
``timings.json``) are :mod:`hasim.studies.encounters.summary`.
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hasim.geometry.track import track_offsets
from hasim.kernels import auto_kernels
from hasim.pilots.base import PilotPolicy, PilotSet
from hasim.pilots.registry import PilotSpec
from hasim.saa.daa import DaaParams
from hasim.scenarios.encounters import EncounterParams, EncounterSet, generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.studies.encounters.difficult import DifficultResult, SearchParams, label_difficult
from hasim.studies.encounters.pairings import RESPONDERS, Pairing, parse_pairing, responders_key
from hasim.types import BoolArray, FloatArray, IntArray

__all__ = [
    "DEFAULT_HORIZONS_NM",
    "DEFAULT_PAIRINGS",
    "DEFAULT_POST_CPA_S",
    "RESPONDERS",
    "CaseOutcome",
    "EncounterStudyConfig",
    "EncounterStudyResult",
    "Pairing",
    "PilotFactory",
    "Progress",
    "default_pilot_factory",
    "parse_pairing",
    "pilot_source",
    "responders_key",
    "run_case",
    "run_encounter_study",
    "sim_seed",
    "study_duration_s",
]

DEFAULT_HORIZONS_NM: tuple[float, ...] = (5.0, 7.5, 10.0)
"""Distance horizons of paper Fig. 5, nm."""
DEFAULT_PAIRINGS: tuple[str, ...] = (
    "L1vL0",
    "L2vL1",
    "L1vL1",
    "L2vL2",
    "D1vL1",
    "D2vL2",
    "L0vL0",
)
"""Pairings of paper Fig. 5 (and issue 5): level-k vs level-(k-1), level-k vs level-k, the
dynamic variants against the level-k pilot they meet, and the no-avoidance baseline."""

PilotFactory = Callable[[PilotSpec], PilotPolicy]
"""Makes the policy of a pilot spec (default :func:`default_pilot_factory`)."""
Progress = Callable[[str, int, int], None]
"""``progress(stage, done, total)``; stages ``"difficult"``, ``"cases"``, ``"steps"``."""


def default_pilot_factory(spec: PilotSpec) -> PilotPolicy:
    """The registry's policy for ``spec`` (:func:`hasim.pilots.registry.get_pilot`)."""
    return spec.build()


DEFAULT_POST_CPA_S: float = 60.0
"""Simulated time after the latest CPA of an encounter set, s."""


@dataclass(frozen=True)
class EncounterStudyConfig:
    """What the study runs (DESIGN 9.1).

    Attributes:
        n: encounters (worlds) per horizon and pairing (paper: 5000).
        horizons_nm: distance horizons, nm.
        pairings: pairing names (:func:`parse_pairing`).
        seed: seed of the encounter generator (and of the simulations).
        post_cpa_s: simulated time after the latest CPA of the set, s.
        workers: parallel processes over the difficult labels and the (horizon, pairing)
            cases, one pool of tasks (joblib/loky); 1 runs in this process. The result
            does not depend on it (tested).
        encounter_params: distributions of the encounters (DESIGN 8.1 defaults).
        well_clear: also measure loss of DO-365 DAA well clear between the two aircraft
            (``[daa] ownships = "all"``, the corrective level's volume, docs/daa.md): each
            case gains ``lowc_rate`` beside its LoS rate (beyond the paper).
    """

    n: int = 5000
    horizons_nm: tuple[float, ...] = DEFAULT_HORIZONS_NM
    pairings: tuple[str, ...] = DEFAULT_PAIRINGS
    seed: int = 0
    post_cpa_s: float = DEFAULT_POST_CPA_S
    workers: int = 1
    encounter_params: EncounterParams = field(default_factory=EncounterParams)
    well_clear: bool = False

    def __post_init__(self) -> None:
        if self.n < 1:
            raise ValueError(f"encounters: n must be >= 1, got {self.n}")
        if not self.horizons_nm or not self.pairings:
            raise ValueError("encounters: need at least one horizon and one pairing")
        if any(not (math.isfinite(h) and h > 0) for h in self.horizons_nm):
            raise ValueError(f"encounters: horizons must be > 0 nm, got {self.horizons_nm}")
        if len(set(self.horizons_nm)) != len(self.horizons_nm):
            raise ValueError(f"encounters: repeated horizon in {self.horizons_nm}")
        if len(set(self.pairings)) != len(self.pairings):
            raise ValueError(f"encounters: repeated pairing in {self.pairings}")
        for p in self.pairings:
            parse_pairing(p)
        if self.seed < 0 or self.workers < 1 or not self.post_cpa_s >= 0:
            raise ValueError("encounters: need seed >= 0, workers >= 1, post_cpa_s >= 0")


@dataclass(frozen=True)
class CaseOutcome:
    """Per-encounter outcome of one (horizon, pairing) batch; arrays (W,).

    Attributes:
        horizon_nm: distance horizon, nm.
        pairing: pairing name.
        los: at least one LoS event.
        los_events: LoS events (a pair entering LoS counts once until it leaves).
        nmac: at least one NMAC event.
        time_in_los_s: seconds in LoS.
        min_h_m: minimum horizontal separation over the run, m.
        min_v_m: minimum vertical separation over the run, m.
        final_alt_offset_m: the own aircraft's (slot 0) height above its planned track
            at the end of the run, m.
        final_cross_offset_m: its signed cross-track offset at the end, m.
        wall_s: wall time of the batch (policy loading included), s.
        sim_timings_s: the engine's time split, s.
        lowc: loss of DO-365 DAA well clear between the two aircraft at some instant
            (None: not measured, ``well_clear`` off).
    """

    horizon_nm: float
    pairing: str
    los: BoolArray
    los_events: IntArray
    nmac: BoolArray
    time_in_los_s: FloatArray
    min_h_m: FloatArray
    min_v_m: FloatArray
    final_alt_offset_m: FloatArray
    final_cross_offset_m: FloatArray
    wall_s: float
    sim_timings_s: dict[str, float] = field(compare=False)
    lowc: BoolArray | None = None


@dataclass(frozen=True)
class EncounterStudyResult:
    """Everything the study computed.

    Attributes:
        config: the configuration.
        encounters: the shared encounter set.
        duration_s: simulated time of every batch, s.
        labels: horizon (nm) -> the joint difficult label (every responding pilot may
            act from the first detection by either; :func:`label_difficult`).
        pairing_labels: (horizon, responders key) -> the per-pairing label: only the
            pilots who respond act, each from its own first detection.
        cases: (horizon, pairing) -> outcome, in configuration order.
        timings_s: wall time per stage, s (``generate``, ``difficult_<h>``,
            ``simulate_<h>_<pairing>``, ``total``).
        pilots: where the policies came from (for the summary).
    """

    config: EncounterStudyConfig
    encounters: EncounterSet
    duration_s: float
    labels: dict[float, DifficultResult]
    pairing_labels: dict[tuple[float, str], DifficultResult]
    cases: dict[tuple[float, str], CaseOutcome]
    timings_s: dict[str, float]
    pilots: str = "trained policies (hasim.pilots.registry)"

    def label_for(self, h: float, pairing: str) -> DifficultResult:
        """The per-pairing difficult label of ``pairing`` at horizon ``h`` (nm)."""
        return self.pairing_labels[(h, parse_pairing(pairing).responders_key)]


def study_duration_s(
    enc: EncounterSet, post_cpa_s: float = DEFAULT_POST_CPA_S, dt_s: float = 1.0
) -> float:
    """Simulated time: the latest CPA plus ``post_cpa_s``, rounded up to whole steps, s."""
    t = float(np.max(enc.t_cpa_s, initial=0.0)) + post_cpa_s
    return max(dt_s, math.ceil(t / dt_s) * dt_s)


def sim_seed(seed: int, pairing: str, horizon_nm: float) -> list[int]:
    """Seed of a batch's simulation generator: independent of the order of the cases."""
    return [seed, zlib.crc32(pairing.encode()), round(horizon_nm * 1000)]


def _pilot_set(
    pairing: Pairing, horizon_nm: float, w: int, factory: PilotFactory
) -> tuple[PilotSet, tuple[int, int]]:
    """The batch's PilotSet (one shared policy when both specs are equal) and levels."""
    own, intr = pairing.specs(horizon_nm)
    if own == intr:
        return PilotSet((factory(own),), np.zeros((w, 2), np.int64)), (own.level, own.level)
    assignment = np.tile(np.array([[0, 1]], np.int64), (w, 1))
    return PilotSet((factory(own), factory(intr)), assignment), (own.level, intr.level)


def run_case(
    enc: EncounterSet,
    horizon_nm: float,
    pairing: str,
    duration_s: float,
    seed: int,
    factory: PilotFactory | None = None,
    progress: Callable[[int, int], None] | None = None,
    well_clear: bool = False,
) -> CaseOutcome:
    """One (horizon, pairing) batch: every encounter of ``enc`` in one simulation.

    Args:
        enc: the encounters (W worlds of 2 manned aircraft).
        horizon_nm: distance horizon of the pilots, nm.
        pairing: pairing name (:func:`parse_pairing`).
        duration_s: simulated time, s.
        seed: the study seed (the batch's generator: :func:`sim_seed`).
        factory: pilot factory (default: the registry).
        progress: the engine's ``(steps_done, n_steps)`` callback.
        well_clear: also measure loss of DAA well clear (:class:`EncounterStudyConfig`).
    """
    t0 = time.perf_counter()
    w = enc.state.n_worlds
    pilots, levels = _pilot_set(
        parse_pairing(pairing), horizon_nm, w, factory or default_pilot_factory
    )
    state = enc.state.replace(level=np.tile(np.array([levels], np.int8), (w, 1)))
    steps = round(duration_s / SimParams().dt_s)
    kernels = auto_kernels(w * enc.state.n_aircraft * steps)  # the same bits either way
    daa = DaaParams(ownships="all", table=False) if well_clear else None
    params = SimParams(duration_s=duration_s, saa_equipped="none", kernels=kernels, daa=daa)
    rng = np.random.default_rng(sim_seed(seed, pairing, horizon_nm))
    res = simulate(state, enc.plan, params, pilots, rng, progress=progress)
    m = res.metrics
    min_h, min_v = np.full(w, np.nan), np.full(w, np.nan)
    min_h[m.pair_w], min_v[m.pair_w] = m.pair_min_h_m, m.pair_min_v_m
    trk = track_offsets(res.final_state.pos[:, 0], enc.plan.polyline()[:, 0])
    return CaseOutcome(
        horizon_nm=float(horizon_nm),
        pairing=pairing,
        los=m.los_events.sum(axis=1) > 0,
        los_events=m.los_events.sum(axis=1),
        nmac=m.nmac_events.sum(axis=1) > 0,
        time_in_los_s=m.time_in_los_s.sum(axis=1),
        min_h_m=min_h,
        min_v_m=min_v,
        final_alt_offset_m=trk.height,
        final_cross_offset_m=trk.cross,
        wall_s=time.perf_counter() - t0,
        sim_timings_s=dict(res.timings_s),
        lowc=None if res.daa is None else res.daa.lowc_events[:, 0] > 0,
    )


def _encounters(cfg: EncounterStudyConfig) -> EncounterSet:
    return generate_encounters(cfg.n, np.random.default_rng(cfg.seed), cfg.encounter_params)


def _label(enc: EncounterSet, h: float, key: str | None, search: SearchParams) -> DifficultResult:
    """The joint difficult label at horizon ``h`` (``key`` None) or the per-pairing one
    of the responders ``key``, each from its own first detection."""
    if key is None:
        return label_difficult(enc.state, enc.plan, h, search=search)
    return label_difficult(
        enc.state, enc.plan, h, search=search, responders=RESPONDERS[key], own_detection=True
    )


@dataclass(frozen=True)
class _Task:
    """One task of a parallel study: a difficult label (``name``: the responders key,
    None for the joint label) or a case (``name``: the pairing)."""

    what: str
    cfg: EncounterStudyConfig
    horizon_nm: float
    name: str | None
    search: SearchParams
    duration_s: float
    factory: PilotFactory | None


def _study_task(task: _Task) -> tuple[_Task, DifficultResult | CaseOutcome, float]:
    """Worker entry point of a parallel study: the task's result from the regenerated
    (bit-identical) encounters, and its wall time, s."""
    t0 = time.perf_counter()
    cfg, h, enc = task.cfg, task.horizon_nm, _encounters(task.cfg)
    res: DifficultResult | CaseOutcome
    if task.what == "label":
        res = _label(enc, h, task.name, task.search)
    else:
        assert task.name is not None
        res = run_case(
            enc, h, task.name, task.duration_s, cfg.seed, task.factory, well_clear=cfg.well_clear
        )
    return task, res, time.perf_counter() - t0


def run_encounter_study(
    cfg: EncounterStudyConfig,
    pilot_factory: PilotFactory | None = None,
    progress: Progress | None = None,
) -> EncounterStudyResult:
    """Run the study (see the module docstring).

    Args:
        cfg: the configuration.
        pilot_factory: policy of each pilot spec (default: the registry, which needs
            the trained policies). With ``cfg.workers > 1`` it must be picklable (a
            module-level function); workers regenerate the encounters from the seed.
        progress: optional ``(stage, done, total)`` callback.

    Returns:
        The :class:`EncounterStudyResult`.

    Raises:
        ValueError: a bad configuration.
        hasim.pilots.registry.PilotUnavailableError: trained policies missing.
    """
    tick = progress or (lambda stage, done, total: None)
    make = pilot_factory or default_pilot_factory
    for h in cfg.horizons_nm:  # fail fast (e.g. policies not shipped) before any work
        for p in cfg.pairings:
            for spec in parse_pairing(p).specs(h):
                make(spec)
    timings: dict[str, float] = {}
    t_start = time.perf_counter()
    enc = _encounters(cfg)
    timings["generate"] = time.perf_counter() - t_start
    duration = study_duration_s(enc, cfg.post_cpa_s)
    search = SearchParams(t_end_s=enc.state.t + duration)
    labels: dict[float, DifficultResult] = {}
    pairing_labels: dict[tuple[float, str], DifficultResult] = {}
    keys = sorted({parse_pairing(p).responders_key for p in cfg.pairings})
    todo = [(float(h), p) for h in cfg.horizons_nm for p in cfg.pairings]
    cases: dict[tuple[float, str], CaseOutcome] = {}
    if cfg.workers > 1 and len(todo) > 1:
        # the labels and the cases are independent tasks of one pool (labels first: the
        # longest); each worker regenerates the encounters, the same bits
        from hasim.runner.backends import parallel_map

        def task(what: str, h: float, name: str | None) -> _Task:
            return _Task(what, cfg, h, name, search, duration, pilot_factory)

        items = [task("label", float(h), k) for h in cfg.horizons_nm for k in (None, *keys)]
        items += [task("case", h, p) for h, p in todo]
        timings.update({f"difficult_{h:g}": 0.0 for h in cfg.horizons_nm})
        tick("cases", 0, len(todo))
        for t, res, wall in parallel_map(_study_task, items, backend="loky", n_jobs=cfg.workers):
            if isinstance(res, CaseOutcome):
                cases[(t.horizon_nm, res.pairing)] = res
                tick("cases", len(cases), len(todo))
                continue
            if t.name is None:
                labels[t.horizon_nm] = res
            else:
                pairing_labels[(t.horizon_nm, t.name)] = res
            timings[f"difficult_{t.horizon_nm:g}"] += wall  # its labels' task times
        labels = {float(h): labels[float(h)] for h in cfg.horizons_nm}  # the serial order
        pairing_labels = {
            (float(h), k): pairing_labels[(float(h), k)] for h in cfg.horizons_nm for k in keys
        }
    else:
        for k, h in enumerate(cfg.horizons_nm):
            tick("difficult", k, len(cfg.horizons_nm))
            t0 = time.perf_counter()
            labels[float(h)] = _label(enc, float(h), None, search)
            for key in keys:
                pairing_labels[(float(h), key)] = _label(enc, float(h), key, search)
            timings[f"difficult_{h:g}"] = time.perf_counter() - t0
        tick("difficult", len(cfg.horizons_nm), len(cfg.horizons_nm))
        tick("cases", 0, len(todo))
        for h, p in todo:
            steps = (lambda d, t: tick("steps", d, t)) if progress is not None else None
            cases[(h, p)] = run_case(
                enc, h, p, duration, cfg.seed, pilot_factory, steps, cfg.well_clear
            )
            tick("cases", len(cases), len(todo))
    ordered = {key: cases[key] for key in todo}
    for (h, p), out in ordered.items():
        timings[f"simulate_{h:g}_{p}"] = out.wall_s
    timings["total"] = time.perf_counter() - t_start
    return EncounterStudyResult(
        cfg, enc, duration, labels, pairing_labels, ordered, timings, pilot_source(pilot_factory)
    )


def pilot_source(factory: Callable[..., Any] | None) -> str:
    """A summary's ``pilots`` entry: the registry's trained policies or the factory's name."""
    if factory is None or factory is default_pilot_factory:
        return "trained policies (hasim.pilots.registry)"
    name = getattr(factory, "__qualname__", type(factory).__qualname__)
    return f"stand-in policies ({getattr(factory, '__module__', '?')}.{name})"
