"""The responsibility study: {manned, shared, uas} x resolvers x seeds (DESIGN 9.3; paper IV-B).

Who resolves conflicts among 188 manned aircraft and 3 UAS: the modes and the pilot
level mix are :mod:`hasim.studies.airspace.levels`, one run of the crowded airspace is
:mod:`hasim.studies.airspace.run`. The study (:func:`run_responsibility_study`) runs
every (resolver, mode, seed) through the study runner (run kind ``"airspace"``,
resumable), then writes the four figures of paper Figs. 18-21, ``summary.json`` and
``responsibility_table.md``, which checks the paper's four qualitative claims on our
numbers (:mod:`hasim.studies.responsibility.claims`,
:mod:`hasim.studies.responsibility.report`). Reference: ``docs/responsibility.md``.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hasim.io import UserError
from hasim.runner.runs import make_kind_run
from hasim.runner.study import StudyPlan
from hasim.runner.sweep import StudySummary, SweepError, SweepObserver, run_plan
from hasim.scenarios.fields import known_resolver_names
from hasim.scenarios.loader import split_path
from hasim.scenarios.tomlw import dumps
from hasim.studies.airspace.levels import MODES
from hasim.studies.responsibility.claims import ClaimResult
from hasim.studies.responsibility.report import SUMMARY_FILE, TABLE_FILE, analyse_study

__all__ = [
    "DEFAULT_RESOLVERS",
    "DEFAULT_SEEDS",
    "PRESETS",
    "QUICK_DURATION_S",
    "QUICK_SEEDS",
    "QUICK_TRAFFIC",
    "ResponsibilityStudy",
    "oat_combos",
    "plan_responsibility",
    "preset_config",
    "run_responsibility_study",
    "study_base_config",
]

DEFAULT_RESOLVERS: tuple[str, ...] = ("fasano", "mujumdar", "mvp")
"""Resolvers of the study: SAA1, SAA2 (paper) and MVP (beyond the paper)."""
DEFAULT_SEEDS: tuple[int, ...] = tuple(range(30))
"""Seeds of the full study (30 per mode x resolver)."""
QUICK_TRAFFIC: dict[str, Any] = {
    "n_manned": 40,
    "box_width_km": 300.0,
    "box_length_km": 150.0,
    "uas": {"waypoints_min": 1, "waypoints_max": 2, "leg_min_km": 15.0, "leg_max_km": 20.0},
}
"""``--quick`` traffic: 40 manned aircraft (0.89 per 1000 km^2, the paper's is 1.04) and
short UAS plans (at most 40 km, so they finish within the quick duration)."""
QUICK_SEEDS: tuple[int, ...] = (0, 1)
QUICK_DURATION_S: float = 300.0
_KIND = "airspace"


def _names(flag: str, values: Sequence[str], known: Sequence[str]) -> list[str]:
    out = [str(v).strip() for v in values]
    if not out:
        raise SweepError(f"{flag}: no values")
    for v in out:
        if v not in known:
            raise SweepError(f"{flag}: unknown {v!r}; known: {', '.join(known)}")
    if len(set(out)) != len(out):
        raise SweepError(f"{flag}: a value is given twice")
    return out


PRESETS: tuple[str, ...] = ("paper", "interaction")
"""Shipped base configs (``presets/<name>.toml``; docs/responsibility.md, "Presets")."""


def preset_config(name: str) -> dict[str, Any]:
    """The base run config of a shipped preset (a TOML under the package).

    Raises:
        SweepError: no such preset.
    """
    import tomllib
    from importlib import resources

    if name not in PRESETS:
        raise SweepError(f"--preset {name!r}: unknown; known: {', '.join(PRESETS)}")
    text = resources.files("hasim.studies.responsibility").joinpath(f"presets/{name}.toml")
    data: dict[str, Any] = tomllib.loads(text.read_text(encoding="utf-8"))
    return data


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` on ``base``, table by table."""
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        out[k] = (
            _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
        )
    return out


def study_base_config(
    base: Mapping[str, Any] | None = None,
    *,
    quick: bool = False,
    duration_s: float | None = None,
    pilots: str | None = None,
    preset: str | None = None,
) -> dict[str, Any]:
    """The resolved base run config of a study (an ``AirspaceRunConfig`` without mode, resolver).

    Args:
        base: fields of :class:`hasim.studies.airspace.run.AirspaceRunConfig` (a TOML
            file's tables); ``mode`` and ``resolver`` are ignored (they are swept).
        quick: fill unset traffic fields from :data:`QUICK_TRAFFIC` and an unset
            duration with :data:`QUICK_DURATION_S`.
        duration_s: overrides ``duration_s``. pilots: overrides ``pilots``.
        preset: a shipped base config (:data:`PRESETS`) that ``base`` then overrides.

    Raises:
        hasim.io.UserError: the config does not validate, or an unknown preset.
    """
    from hasim.runner.runs import get_run_kind

    data = _merge(preset_config(preset) if preset else {}, base or {})
    for key in ("mode", "resolver"):
        data.pop(key, None)
    if quick:
        traffic = data.setdefault("traffic", {})
        for key, value in QUICK_TRAFFIC.items():
            if isinstance(value, dict):
                sub = traffic.setdefault(key, {})
                for k, v in value.items():
                    sub.setdefault(k, v)
            else:
                traffic.setdefault(key, value)
        data.setdefault("duration_s", QUICK_DURATION_S)
    if duration_s is not None:
        data["duration_s"] = duration_s
    if pilots is not None:
        data["pilots"] = pilots
    resolved = get_run_kind(_KIND).validate(data, "study config")
    for key in ("mode", "resolver"):
        resolved.pop(key, None)
    return resolved


def _set_path(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """``data`` with the table field at dotted ``path`` set to ``value`` (a copy)."""
    out = copy.deepcopy(data)
    node = out
    parts = [str(x) for x in split_path(path)]
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise SweepError(f"--set {path}: {part!r} is not a table of the run config")
    node[parts[-1]] = value
    return out


def plan_responsibility(
    base: Mapping[str, Any],
    seeds: Sequence[int],
    modes: Sequence[str] = MODES,
    resolvers: Sequence[str] = DEFAULT_RESOLVERS,
    *,
    sets: Mapping[str, Sequence[Any]] | None = None,
    one_at_a_time: bool = False,
    trajectories: bool = False,
    details: bool = True,
) -> StudyPlan:
    """The runs of a study: [configurations x] resolvers x modes x seeds (seeds
    innermost), kind ``"airspace"``.

    Args:
        base: the resolved base run config.
        seeds, modes, resolvers: what is swept for every configuration.
        sets: run-config field path (``saa.lookahead_s``, ``traffic.uas.count``) ->
            values: the sensitivity configurations (outermost); their values label the
            rows (columns named by the path).
        one_at_a_time: the configurations are the base config, then each path's values
            with every other path at its base value (:func:`oat_combos`), instead of the
            cartesian product of the values. The base configuration comes first, so the
            study's figures and main table are those of the base config.

    Raises:
        SweepError: no or unknown or repeated modes, resolvers or seeds; a swept path
            that is ``mode``, ``resolver`` or ``seed``, given twice or without values;
            a value its field refuses (one line naming it); two values that give the
            same runs.
    """
    from hasim.runner.runs import get_run_kind, normalize_path

    modes = _names("--modes", modes, MODES)
    resolvers = _names("--resolvers", resolvers, known_resolver_names())
    seeds = sorted({int(s) for s in seeds})
    if not seeds:
        raise SweepError("--seeds: no seeds")
    names: list[str] = []
    for raw in sets or {}:
        name = normalize_path(raw)
        if name in ("mode", "resolver", "seed") or name in names:
            raise SweepError(f"--set {name}: not a sweepable field here (or given twice)")
        if not list((sets or {})[raw]):
            raise SweepError(f"--set {name}: no values")
        names.append(name)
    value_lists = [list(v) for v in (sets or {}).values()]
    if one_at_a_time:
        combos = oat_combos(base, names, value_lists)
    else:
        combos = list(itertools.product(*value_lists))
    kind = get_run_kind(_KIND)
    runs = []
    for combo in combos:
        labels = dict(zip(names, combo, strict=True))
        cfg = dict(base)
        for name, value in labels.items():
            cfg = _set_path(cfg, name, value)
        try:
            kind.validate({**cfg, "mode": modes[0], "resolver": resolvers[0]}, "--set")
        except UserError as exc:
            raise SweepError(f"--set {', '.join(f'{k}={v!r}' for k, v in labels.items())}: "
                             f"{exc}") from None  # fmt: skip
        for r in resolvers:
            for m in modes:
                params = {**labels, "mode": m, "resolver": r}
                for seed in seeds:
                    runs.append(
                        make_kind_run(_KIND, {**cfg, "mode": m, "resolver": r}, seed, params)
                    )
    if len({r.run_id for r in runs}) < len(runs):
        raise SweepError(f"--set {', '.join(names)}: two values give the same runs (duplicates)")
    values = {name: [c[i] for c in combos] for i, name in enumerate(names)}
    return StudyPlan(
        base_config=dict(base),
        sets={
            **{n: list(dict.fromkeys(v)) for n, v in values.items()},
            "mode": list(modes),
            "resolver": list(resolvers),
        },
        seeds=tuple(seeds),
        runs=tuple(runs),
        trajectories=trajectories,
        details=details,
        kind=_KIND,
    )


def oat_combos(
    base: Mapping[str, Any], names: Sequence[str], values: Sequence[Sequence[Any]]
) -> list[tuple[Any, ...]]:
    """One-at-a-time configurations: the base values of ``names`` (read from ``base``),
    then, path by path, each of its ``values`` that differs from the base with every
    other path at its base value. A value equal to the base one is not repeated.

    Raises:
        SweepError: a path that ``base`` does not hold (no base value to vary around).
    """
    from hasim.runner.runs import get_path

    centre: list[Any] = []
    for name in names:
        value = get_path(base, name)
        if value is None:
            raise SweepError(
                f"--set {name}: the base config has no value there to vary around "
                "(one at a time needs one: set it in --config)"
            )
        centre.append(value)
    combos = [tuple(centre)]
    for i, vals in enumerate(values):
        for v in vals:
            if v == centre[i]:
                continue
            combo = list(centre)
            combo[i] = v
            if tuple(combo) not in combos:
                combos.append(tuple(combo))
    return combos


@dataclass(frozen=True)
class ResponsibilityStudy:
    """What :func:`run_responsibility_study` did and wrote.

    Attributes:
        run: the runner's counts (:class:`hasim.runner.sweep.StudySummary`).
        report: the content of ``summary.json``.
        figures: figure -> PNG path (paper Figs. 18-21).
        summary_path: ``summary.json``. table_path: ``responsibility_table.md``.
        claims: the verdicts.
    """

    run: StudySummary
    report: dict[str, Any]
    figures: dict[str, Path]
    summary_path: Path
    table_path: Path
    claims: tuple[ClaimResult, ...]


def run_responsibility_study(
    out_dir: str | Path,
    *,
    seeds: Sequence[int] | None = None,
    modes: Sequence[str] = MODES,
    resolvers: Sequence[str] = DEFAULT_RESOLVERS,
    base: Mapping[str, Any] | None = None,
    quick: bool = False,
    duration_s: float | None = None,
    pilots: str | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    n_jobs: int | None = None,
    trajectories: bool = False,
    force: bool = False,
    observer: SweepObserver | None = None,
    batch: int | None = None,
    preset: str | None = None,
    sets: Mapping[str, Sequence[Any]] | None = None,
    one_at_a_time: bool = False,
) -> ResponsibilityStudy:
    """{manned, shared, uas} x resolvers x seeds through the study runner, then the report.

    Resumable: a rerun into ``out_dir`` skips complete runs (``hasim.runner.study``).
    After the runs: the four figures
    (:data:`~hasim.studies.responsibility.claims.FIGURES`), ``summary.json`` and
    ``responsibility_table.md`` (:func:`analyse_study`), written atomically.

    Args:
        out_dir: the study directory.
        seeds: default :data:`DEFAULT_SEEDS` (``quick``: :data:`QUICK_SEEDS`).
        modes, resolvers: the swept modes and resolvers.
        base: base run config (see :func:`study_base_config`).
        quick: the small version (:data:`QUICK_TRAFFIC`, 300 s, 2 seeds) for tests and CI.
        duration_s, pilots: override the base config.
        backend, scheduler, n_jobs, force, observer, batch: as for
            :func:`hasim.runner.run_sweep` (``batch``: seeds per engine call; the same
            results for every value).
        trajectories: also write each run's trajectories.
        preset: a shipped base config (:data:`PRESETS`), which ``base`` overrides.
        sets: sensitivity configurations (run-config path -> values; see
            :func:`plan_responsibility`); the claims are judged per configuration
            (``sensitivity_table.md``, :mod:`hasim.studies.responsibility.sensitivity`).
        one_at_a_time: vary each ``sets`` path alone around the base config instead of
            the cartesian product (:func:`oat_combos`).

    Raises:
        hasim.io.UserError: a bad config or spec, trained pilots requested but not
            available, an unusable backend or directory; nothing is written then.
        hasim.runner.sweep.SweepAborted: the backend stopped part-way (rerun to resume).
    """
    cfg = study_base_config(base, quick=quick, duration_s=duration_s, pilots=pilots, preset=preset)
    if seeds is None:
        seeds = QUICK_SEEDS if quick else DEFAULT_SEEDS
    plan = plan_responsibility(
        cfg,
        seeds,
        modes,
        resolvers,
        sets=sets,
        one_at_a_time=one_at_a_time,
        trajectories=trajectories,
    )
    if cfg["pilots"] == "trained":
        from hasim.studies.airspace.run import trained_pilots_available

        if not trained_pilots_available(cfg["levels"]["horizon_nm"]):
            raise SweepError(
                "the trained level-k policies are not available (hasim.pilots.registry); "
                "use --pilots level0 for the level-0 stand-in"
            )
    header = (
        "Resolved base config of a responsibility study (hasim.studies.airspace.run."
        "AirspaceRunConfig);\nmode and resolver are swept (study.json). duration_s absent: auto."
    )
    summary = run_plan(
        plan,
        out_dir,
        dumps(cfg, header=header),
        backend,
        scheduler=scheduler,
        n_jobs=n_jobs,
        force=force,
        observer=observer,
        batch=batch,
    )
    report, figures, claims = analyse_study(out_dir)
    root = Path(out_dir)
    return ResponsibilityStudy(
        summary, report, figures, root / SUMMARY_FILE, root / TABLE_FILE, tuple(claims)
    )
