"""``hasim paper``: every study of the paper, from the shipped policies, into one report.

Stages, each in its own subdirectory of the output directory (DESIGN 9, 11; issue 7):

1. ``encounters/``: the single-encounter study (paper Fig. 5;
   :mod:`hasim.studies.encounters.study`), 5000 encounters per horizon and pairing.
2. ``scripted/``: the two scripted encounters (paper Figs. 6-17;
   :mod:`hasim.studies.scripted.study`), ten run directories (the paper's four cases and
   the dynamic pilot read literally).
3. ``airspace/``: one crowded-airspace run (paper Fig. 1; 188 manned aircraft + 3 UAS,
   shared responsibility, SAA1) with trajectories.
4. ``responsibility/``: {manned, shared, uas} x {SAA1, SAA2, MVP} x 30 seeds through the
   study runner (paper Figs. 18-21; :mod:`hasim.studies.responsibility.study`). Resumable.
5. ``interaction/``: the same study on the interaction preset (30 UAS looking 7 s ahead,
   so that pilots and UAS act in the same encounters; issue 14), 30 held-out seeds.
6. ``sensitivity/``: the claims per SAA and traffic configuration around the interaction
   preset, one parameter at a time (UAS look-ahead, zone radius, UAS count; SAA1 and
   SAA2, 10 seeds; :mod:`hasim.studies.responsibility.sensitivity`).
7. ``daa/``: beyond the paper, the interaction preset with 3 UAS and DO-365B alerting of
   the UAS (``daa.alerting``; SAA1 and the ``daa_bands`` resolver, 10 held-out seeds):
   loss of DAA well clear and alerts per mode
   (:mod:`hasim.studies.responsibility.daa_table`; docs/daa.md).
8. ``replays/``: an interactive replay page (:mod:`hasim.viz.replay`) of the airspace
   run and of every scripted run.
9. ``report.html`` (:mod:`hasim.studies.paper.report`) and ``paper.json``: the plan, the code
   version, the wall time of each stage and where each output is.

``--quick`` (:func:`paper_plan` with ``quick=True``) runs the same stages reduced (fewer
encounters, the quick responsibility study of 2 seeds, a 40-aircraft airspace of 300 s)
for CI; the report says it is the quick version. The results of every stage are pure
functions of the plan (same plan, same bits); only the timings differ between runs.

The output directory must be new, empty, or a previous ``hasim paper`` directory (it
holds ``paper.json``): a rerun refreshes every stage and resumes the responsibility
study where it stopped.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

from hasim.io import UserError, json_text
from hasim.io.atomic import atomic_write_text
from hasim.studies.paper.report import REPORT_FILE, write_report

__all__ = [
    "MANIFEST_FILE",
    "REPORT_FILE",
    "STAGES",
    "PaperPlan",
    "PaperProgress",
    "check_paper_dir",
    "describe_stage",
    "paper_plan",
    "replay_targets",
    "run_paper",
]

MANIFEST_FILE = "paper.json"
STAGES: tuple[str, ...] = (
    "encounters",
    "scripted",
    "airspace",
    "responsibility",
    "interaction",
    "sensitivity",
    "daa",
    "replays",
)
"""The stages, in the order they run (the report follows the paper's order instead)."""
_FULL_RESOLVERS = ("fasano", "mujumdar", "mvp")
_SENSITIVITY: dict[str, tuple[float | int, ...]] = {
    "saa.lookahead_s": (5.0, 10.0, 120.0),
    "saa.zone_horizontal_nm": (5.5, 8.0),
    "traffic.uas.count": (3, 10),
}
"""The sensitivity sweep, each path varied alone around the interaction preset (7 s,
6.5 nm, 30 UAS): the look-ahead on either side of 7 s and the paper's 120 s, the zone
on either side of the paper's 6.5 nm, the issue's 3/10/30 UAS."""


@dataclass(frozen=True)
class PaperPlan:
    """What ``hasim paper`` runs.

    Attributes:
        quick: the reduced version (for CI).
        encounters_n: encounters per horizon and pairing (paper: 5000).
        horizons_nm: distance horizons of the encounter study, nm.
        encounters_seed: seed of the encounter study: 1216, a seed no development run
            used (the pilots' design was tuned on seeds 0, 11, 12 and the training's
            evaluation seed 2000003), so the report's figures are held-out ones.
        responsibility_seeds: seeds per (mode, resolver) of the responsibility study.
        resolvers: UAS resolvers of the responsibility study (SAA1, SAA2, MVP).
        airspace_seed: seed of the Fig. 1 airspace run.
        airspace: the Fig. 1 run's :class:`~hasim.studies.airspace.run.AirspaceRunConfig`
            fields.
        interaction_seeds: seeds of the interaction-preset study: 3000-3029, held out
            (the preset was chosen on seeds 0-9; 1000-1029 and 2000-2029 had been seen
            with earlier versions of it).
        sensitivity_seeds, sensitivity_resolvers: of the sensitivity study.
        sensitivity: swept path -> values, each varied alone around the interaction
            preset.
        daa_seeds, daa_resolvers: of the DO-365 extension study (held out).
        replay_max_frames: frames embedded per replay page.
        n_jobs: local workers of the responsibility study (None: all cores).
        encounter_workers: processes over the encounter study's (horizon, pairing) cases.
    """

    quick: bool = False
    encounters_n: int = 5000
    horizons_nm: tuple[float, ...] = (5.0, 7.5, 10.0)
    encounters_seed: int = 1216
    responsibility_seeds: tuple[int, ...] = tuple(range(30))
    resolvers: tuple[str, ...] = _FULL_RESOLVERS
    airspace_seed: int = 0
    airspace: dict[str, Any] = field(
        default_factory=lambda: {"mode": "shared", "resolver": "fasano", "record_every_s": 10.0}
    )
    interaction_seeds: tuple[int, ...] = tuple(range(3000, 3030))
    sensitivity_seeds: tuple[int, ...] = tuple(range(1000, 1010))
    sensitivity_resolvers: tuple[str, ...] = ("fasano", "mujumdar")
    sensitivity: dict[str, tuple[float | int, ...]] = field(
        default_factory=lambda: dict(_SENSITIVITY)
    )
    daa_seeds: tuple[int, ...] = tuple(range(1000, 1010))
    daa_resolvers: tuple[str, ...] = ("fasano", "daa_bands")
    replay_max_frames: int = 1800
    n_jobs: int | None = None
    encounter_workers: int = 1


def paper_plan(
    quick: bool = False, n_jobs: int | None = None, seeds: int | None = None
) -> PaperPlan:
    """The paper-scale plan, or with ``quick`` the reduced one (module docstring).

    ``seeds``: the number of seeds of the responsibility study (0, 1, ...) and of the
    interaction study (3000, 3001, ...), instead of 30 (2 with ``quick``).
    """
    plan = _plan(quick, n_jobs)
    if seeds is None:
        return plan
    if seeds < 2:
        raise ValueError(f"paper: seeds must be >= 2 (paired intervals), got {seeds}")
    return replace(
        plan,
        responsibility_seeds=tuple(range(seeds)),
        interaction_seeds=tuple(range(3000, 3000 + seeds)),
    )


def _plan(quick: bool, n_jobs: int | None) -> PaperPlan:
    if not quick:
        return PaperPlan(n_jobs=n_jobs, encounter_workers=n_jobs or os.cpu_count() or 1)
    from hasim.studies.responsibility.study import QUICK_DURATION_S, QUICK_SEEDS, QUICK_TRAFFIC

    return PaperPlan(
        quick=True,
        encounters_n=60,
        responsibility_seeds=QUICK_SEEDS,
        interaction_seeds=QUICK_SEEDS,
        sensitivity_seeds=QUICK_SEEDS,
        sensitivity_resolvers=("fasano",),
        daa_seeds=QUICK_SEEDS,
        sensitivity={"saa.lookahead_s": (120.0,), "traffic.uas.count": (6,)},
        airspace={
            "mode": "shared",
            "resolver": "fasano",
            "record_every_s": 10.0,
            "duration_s": QUICK_DURATION_S,
            "traffic": QUICK_TRAFFIC,
        },
        replay_max_frames=120,
        n_jobs=n_jobs,
    )


class PaperProgress(Protocol):
    """What :func:`run_paper` reports while it runs (the CLI draws it)."""

    def stage(self, name: str, index: int, total: int) -> None:
        """Stage ``name`` (1-based ``index`` of ``total``) starts."""

    def update(self, done: int, total: int | None, label: str = "") -> None:
        """Progress within the current stage."""

    def finished(self, name: str, seconds: float, message: str) -> None:
        """Stage ``name`` ended after ``seconds`` of wall time; ``message`` says what it did."""


class _Quiet:
    def stage(self, name: str, index: int, total: int) -> None:
        pass

    def update(self, done: int, total: int | None, label: str = "") -> None:
        pass

    def finished(self, name: str, seconds: float, message: str) -> None:
        pass


class _SweepAdapter:
    """A :class:`hasim.runner.sweep.SweepObserver` that forwards to a PaperProgress."""

    def __init__(self, progress: PaperProgress) -> None:
        self.progress, self.total, self.done = progress, 0, 0

    def start(self, total: int, skipped: int) -> None:
        self.total, self.done = total, 0
        label = f"runs ({skipped} already complete)" if skipped else "runs"
        self.progress.update(0, total, label)

    def advance(self, outcome: Any) -> None:
        self.done += 1
        self.progress.update(self.done, self.total, "runs")


def check_paper_dir(out: Path) -> None:
    """Refuse a file, or a non-empty directory that is not a ``hasim paper`` directory.

    Raises:
        UserError: with the reason (nothing is written).
    """
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / MANIFEST_FILE).is_file():
        raise UserError(
            f"--out {out}: directory is not empty and holds no {MANIFEST_FILE} "
            "(not a hasim paper directory); give a new or empty directory"
        )
    from hasim.io.atomic import check_can_create

    check_can_create(out)


def _environment() -> dict[str, Any]:
    import numpy as np

    from hasim.provenance import code_version

    return {
        "code_version": code_version(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
    }


def _stage_encounters(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    from hasim.studies.encounters.study import EncounterStudyConfig, run_encounter_study
    from hasim.studies.encounters.summary import write_encounter_study

    cfg = EncounterStudyConfig(
        n=plan.encounters_n,
        horizons_nm=plan.horizons_nm,
        seed=plan.encounters_seed,
        workers=plan.encounter_workers,
    )

    def tick(stage: str, done: int, total: int) -> None:
        if stage != "steps":
            progress.update(done, total, "difficult labels" if stage == "difficult" else "cases")

    res = run_encounter_study(cfg, progress=tick)
    write_encounter_study(res, out)
    return {"n": cfg.n, "cases": len(cfg.horizons_nm) * len(cfg.pairings)}


def _stage_scripted(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    from hasim.studies.scripted.study import run_scripted

    doc = run_scripted(out, progress=lambda d, t: progress.update(d, t, "runs"))
    runs = [c["run_dir"] for s in doc["scenarios"].values() for c in s["cases"].values()]
    return {"runs": len(runs)}


def _stage_airspace(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    from hasim.studies.airspace.run import parse_airspace_run
    from hasim.studies.airspace.rundir import run_airspace

    cfg = parse_airspace_run(plan.airspace, "paper plan: airspace")
    summary = run_airspace(
        cfg,
        plan.airspace_seed,
        out,
        force=True,
        progress=lambda d, t: progress.update(d, t, "steps"),
    )
    return {"duration_s": summary["duration_s"], "n_aircraft": summary.get("n_aircraft")}


def _study(plan: PaperPlan, out: Path, progress: PaperProgress, **kw: Any) -> dict[str, Any]:
    """One responsibility study of the plan (``kw``: its seeds, resolvers, preset, sets)."""
    from hasim.studies.responsibility.study import run_responsibility_study

    res = run_responsibility_study(
        out,
        quick=plan.quick,
        n_jobs=plan.n_jobs,
        force=True,
        observer=_SweepAdapter(progress),
        **kw,
    )
    info = {"runs": res.run.n_runs, "skipped": res.run.n_skipped, "failed": res.run.n_failed}
    if "sets" in kw:
        info["configurations"] = len(res.report.get("sensitivity", []))
    return info


def _stage_responsibility(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    return _study(plan, out, progress, seeds=plan.responsibility_seeds, resolvers=plan.resolvers)


def _stage_interaction(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    return _study(
        plan,
        out,
        progress,
        seeds=plan.interaction_seeds,
        resolvers=plan.resolvers,
        preset="interaction",
    )


def _stage_sensitivity(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    return _study(
        plan,
        out,
        progress,
        seeds=plan.sensitivity_seeds,
        resolvers=plan.sensitivity_resolvers,
        preset="interaction",
        sets={k: list(v) for k, v in plan.sensitivity.items()},
        one_at_a_time=True,
    )


DAA_BASE: dict[str, Any] = {"daa": {"alerting": "DO_365B_no_SUM"}, "traffic": {"uas": {"count": 3}}}
"""The DO-365 stage's base config over the interaction preset: DO-365B alerting, and the
paper's 3 UAS (with the preset's 30 the DAA monitor of every UAS against every aircraft
costs about 36 s per 3600 s run, four times the run itself)."""


def _stage_daa(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    return _study(
        plan,
        out,
        progress,
        seeds=plan.daa_seeds,
        resolvers=plan.daa_resolvers,
        preset="interaction",
        base=DAA_BASE,
    )


def replay_targets(root: Path) -> dict[str, Path]:
    """Replay page name -> run directory: the airspace run and every scripted run."""
    targets: dict[str, Path] = {}
    if (root / "airspace" / "trajectories.parquet").is_file():
        targets["airspace"] = root / "airspace"
    for run in sorted((root / "scripted").glob("s*_*/trajectories.parquet")):
        targets[run.parent.name] = run.parent
    return targets


def _stage_replays(plan: PaperPlan, out: Path, progress: PaperProgress) -> dict[str, Any]:
    from hasim.viz.replay import build_replay

    targets = replay_targets(out.parent)
    pages: dict[str, str] = {}
    for k, (name, run_dir) in enumerate(targets.items()):
        build_replay(run_dir, out / f"{name}.html", max_frames=plan.replay_max_frames)
        pages[name] = f"{out.name}/{name}.html"
        progress.update(k + 1, len(targets), "pages")
    return {"pages": pages}


_STAGE_FUNCS: dict[str, Callable[[PaperPlan, Path, PaperProgress], dict[str, Any]]] = {
    "encounters": _stage_encounters,
    "scripted": _stage_scripted,
    "airspace": _stage_airspace,
    "responsibility": _stage_responsibility,
    "interaction": _stage_interaction,
    "sensitivity": _stage_sensitivity,
    "daa": _stage_daa,
    "replays": _stage_replays,
}


def describe_stage(name: str, info: dict[str, Any]) -> str:
    """One line on what stage ``name`` did (from the info it returned)."""
    if name == "encounters":
        return f"{info['n']} encounters x {info['cases']} (horizon, pairing) cases"
    if name == "scripted":
        return f"{info['runs']} runs"
    if name == "airspace":
        return f"{info['n_aircraft']} aircraft, {info['duration_s']:g} s simulated"
    if name in ("responsibility", "interaction", "sensitivity", "daa"):
        n_cfg = info.get("configurations")
        configs = f" over {n_cfg} configurations" if n_cfg is not None else ""
        return (
            f"{info['runs']} runs{configs} ({info['skipped']} already complete, "
            f"{info['failed']} failed)"
        )
    return f"{len(info.get('pages', {}))} pages"


def _write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    atomic_write_text(out / MANIFEST_FILE, json_text(manifest))


def run_paper(
    out: str | Path,
    plan: PaperPlan,
    progress: PaperProgress | None = None,
    command: str = "hasim paper",
) -> Path:
    """Run every stage into ``out`` and write the report (module docstring).

    ``paper.json`` is rewritten after each stage, so an interrupted run shows what it
    finished; at the end it lists the figures the report could not find
    (``report_missing_figures``, normally empty). Returns the path of ``report.html``.

    Raises:
        UserError: a bad output directory or missing trained policies (before any stage
            runs); a stage's own user errors.
    """
    from hasim.studies.airspace.run import trained_pilots_available
    from hasim.studies.paper.warmup import start_warmup, stop_warmup, warmup_configs

    root = Path(out)
    check_paper_dir(root)
    if not all(trained_pilots_available(h) for h in plan.horizons_nm):
        raise UserError("the trained level-k policies are not available (hasim.pilots.registry)")
    progress = progress or _Quiet()
    root.mkdir(parents=True, exist_ok=True)
    manifest: dict[str, Any] = {
        "format": "hasim-paper/1",
        "command": command,
        "plan": asdict(plan),
        "environment": _environment(),
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "stages": {},
    }
    _write_manifest(root, manifest)
    t_all = time.perf_counter()
    workers = plan.n_jobs or os.cpu_count() or 1
    # numba compiles the later stages' kernels on an idle core (hasim.studies.paper.warmup)
    warm = None
    if not plan.quick and workers > 1:
        warm = start_warmup(warmup_configs(plan.airspace, plan.resolvers))
    try:
        for k, name in enumerate(STAGES):
            progress.stage(name, k + 1, len(STAGES))
            t0 = time.perf_counter()
            info = _STAGE_FUNCS[name](plan, root / name, progress)
            wall = time.perf_counter() - t0
            manifest["stages"][name] = {"dir": name, "wall_s": round(wall, 3), **info}
            _write_manifest(root, manifest)
            progress.finished(name, wall, describe_stage(name, info))
    finally:
        stop_warmup(warm)
    manifest["total_wall_s"] = round(time.perf_counter() - t_all, 3)
    _write_manifest(root, manifest)
    report, missing = write_report(root, manifest)
    manifest["report_missing_figures"] = missing
    _write_manifest(root, manifest)
    return report
