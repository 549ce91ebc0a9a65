"""Training jobs: one (level, horizon) policy to files, or all six (DESIGN 6, ``hasim train``).

:func:`shipped_config` is the configuration the shipped policies were trained with
(docs/pilots.md, "Training"); :func:`train_and_save` trains one policy and writes
its ``.npz`` and JSON sidecar (:func:`hasim.pilots.policy_store.save_policy`);
:func:`train_all` trains the six: the three level-1 policies in parallel, then the
three level-2 policies, each against the freshly trained level-1 policy of its
horizon. Workers are joblib (loky) processes with BLAS pinned to one thread (the
networks are tiny, so threads only add overhead), and report their rounds through a
queue so that the caller can draw progress bars.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hasim.pilots.base import PilotPolicy
from hasim.pilots.encoding import OBSERVATION_SPEC_VERSION
from hasim.pilots.levelk import Level0Policy, LevelKPolicy, obs_params_for
from hasim.pilots.mlp import read_sidecar
from hasim.pilots.policy_store import (
    POLICY_FORMAT,
    SHIPPED_HORIZONS_NM,
    load_policy,
    load_policy_file,
    policies_dir,
    policy_filename,
    save_policy,
)
from hasim.pilots.training.trainer import (
    DEFAULT_STABLE_WINDOW,
    RoundStats,
    TrainingConfig,
    TrainingResult,
    stable_round,
    train_level,
)
from hasim.provenance import code_version
from hasim.stats import wilson_interval

__all__ = [
    "Progress",
    "policy_meta",
    "shipped_config",
    "train_all",
    "train_and_save",
    "validation_history",
]

Progress = Callable[[str, RoundStats], None]
"""``progress(task, stats)``: one finished round of the task named ``task``."""


def shipped_config(
    level: int, horizon_nm: float, seed: int = 0, **overrides: Any
) -> TrainingConfig:
    """The training configuration of the shipped policies (plus ``overrides``)."""
    base = TrainingConfig(level=level, horizon_nm=float(horizon_nm), seed=seed)
    return dataclasses.replace(base, **overrides)


def _rate_json(rate: float, n: int) -> dict[str, Any]:
    if not math.isfinite(rate):
        return {"los": None, "n": n, "rate": None, "ci95": None}
    k = round(rate * n)
    return {"los": k, "n": n, "rate": k / n, "ci95": list(wilson_interval(k, n))}


def policy_meta(
    result: TrainingResult, config: TrainingConfig, opponent: dict[str, Any]
) -> dict[str, Any]:
    """The sidecar metadata of a trained policy (DESIGN 6, "Shipped policies")."""
    best = result.history[result.best_round].checkpoint
    n = config.validation_n
    return {
        "spec_version": OBSERVATION_SPEC_VERSION,
        "code_version": code_version(),
        "seed": config.seed,
        "training_config": config.to_json(),
        "opponent": opponent,
        "best_round": result.best_round,
        "train_time_s": round(result.train_time_s, 3),
        "validation": {
            "encounters": n,
            "seed": config.validation_seed,
            "los_vs_prev": _rate_json(best.los_vs_prev, n),
            "los_vs_self": _rate_json(best.los_vs_self, n),
            "own_deviation_nm": best.deviation_nm,
        },
        "history": [
            {
                "round": s.round,
                "mean_return": s.mean_return,
                "transitions": s.n_transitions,
                "patterns": s.n_patterns,
                "explore": s.explore,
                "los_vs_prev": s.checkpoint.los_vs_prev,
                "los_vs_self": s.checkpoint.los_vs_self
                if math.isfinite(s.checkpoint.los_vs_self)
                else None,
                "deviation_nm": s.checkpoint.deviation_nm,
            }
            for s in result.history
        ],
        "convergence": {
            "rule": "validation LoS vs level k-1 of the last `window` rounds all inside the "
            "95% Wilson interval of their mean",
            "window": config.stable_window,
            "stable_from_round": stable_round(
                [s.checkpoint.los_vs_prev for s in result.history],
                n,
                config.stable_window,
            ),
            "rounds_run": len(result.history),
        },
    }


def _opponent_info(policy: PilotPolicy) -> dict[str, Any]:
    if isinstance(policy, LevelKPolicy):
        params = policy.meta.get("training_config", {})
        return {"level": policy.level, "seed": params.get("seed"), "sha256": _sha(policy)}
    return {"level": 0}


def _sha(policy: LevelKPolicy) -> str:
    import hashlib

    return hashlib.sha256(policy.q.mlp.params.tobytes()).hexdigest()


def train_and_save(
    config: TrainingConfig,
    out_dir: str | Path,
    opponent: PilotPolicy | None = None,
    progress: Progress | None = None,
) -> Path:
    """Train ``config`` and write ``out_dir/level{k}_h{d}nm.npz`` (+ ``.json``) atomically.

    Level k > 1 without an ``opponent`` plays against the level-(k-1) policy of the
    same horizon in ``out_dir`` if there is one, else the shipped one (level 3: the
    shipped level 2).
    """
    out = Path(out_dir)
    if opponent is None:
        if config.level == 1:
            opponent = Level0Policy(obs_params_for(config.horizon_nm))
        else:
            prev = config.level - 1
            own = out / policy_filename(prev, config.horizon_nm)
            opponent = (
                load_policy_file(own, prev, config.horizon_nm)
                if own.is_file()
                else load_policy(prev, config.horizon_nm)
            )
    task = f"L{config.level} {config.horizon_nm:g} nm"
    cb = None if progress is None else functools.partial(progress, task)
    result = train_level(config, opponent, callback=cb)
    out.mkdir(parents=True, exist_ok=True)
    path = out / policy_filename(config.level, config.horizon_nm)
    save_policy(result.policy, path, policy_meta(result, config, _opponent_info(opponent)))
    return path


def _worker(config: TrainingConfig, out_dir: str, queue: Any, opponent_path: str | None) -> str:
    """One training job in a worker process (BLAS pinned, progress through ``queue``)."""
    from hasim.pilots.training.blas import limit_blas_threads

    limit_blas_threads(1)
    opp = None
    if opponent_path is not None:
        opp = load_policy_file(opponent_path, 1, config.horizon_nm)

    def report(task: str, stats: RoundStats) -> None:
        if queue is not None:
            queue.put((task, stats))

    return str(train_and_save(config, out_dir, opp, report))


def train_all(
    out_dir: str | Path,
    seed: int = 0,
    horizons_nm: Sequence[float] = SHIPPED_HORIZONS_NM,
    jobs: int = 3,
    progress: Progress | None = None,
    **overrides: Any,
) -> list[Path]:
    """Train level 1 then level 2 at every horizon (level 2 against the new level 1).

    Args:
        out_dir: where the files go (the package's policies directory regenerates the
            shipped policies).
        seed: training seed of every job.
        horizons_nm: distance horizons, nm.
        jobs: parallel worker processes (1: in this process).
        progress: called in this process with every finished round of every job.
        overrides: :class:`TrainingConfig` fields changed from :func:`shipped_config`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    if jobs <= 1:
        for level in (1, 2):
            for h in horizons_nm:
                cfg = shipped_config(level, h, seed, **overrides)
                cb = None if progress is None else progress
                paths.append(train_and_save(cfg, out, None, cb))
        return paths
    import multiprocessing
    import threading

    from joblib import Parallel, delayed, parallel_config

    manager = multiprocessing.Manager()
    queue = manager.Queue()
    stop = threading.Event()

    def pump() -> None:
        while not stop.is_set() or not queue.empty():
            try:
                task, stats = queue.get(timeout=0.2)
            except Exception:  # queue.Empty from the manager proxy
                continue
            if progress is not None:
                progress(task, stats)

    thread = threading.Thread(target=pump, daemon=True)
    thread.start()
    try:
        with parallel_config(backend="loky", inner_max_num_threads=1):
            for level in (1, 2):
                calls = [
                    delayed(_worker)(
                        shipped_config(level, h, seed, **overrides),
                        str(out),
                        queue,
                        None if level == 1 else str(out / policy_filename(1, h)),
                    )
                    for h in horizons_nm
                ]
                paths += [Path(p) for p in Parallel(n_jobs=min(jobs, len(calls)))(calls)]
    finally:
        stop.set()
        thread.join(timeout=5)
        manager.shutdown()
    return paths


def validation_history(out_dir: str | Path | None = None) -> dict[tuple[int, float], Any]:
    """Per (level, horizon): the validation curve of every policy in ``out_dir``
    (default: the shipped ones), read from the sidecars.

    Returns:
        (level, horizon_nm) -> ``{"rate", "low", "high"}`` (per round, fractions, with
        95% Wilson bounds), ``"best"`` (the kept round), ``"stable"`` (the first
        stable round the sidecar stores, :func:`~hasim.pilots.training.trainer.stable_round`;
        recomputed with the default window for sidecars written before it was stored)
        and ``"n"`` (validation encounters).

    Raises:
        ValueError: a corrupt or foreign sidecar (one line naming the file).
    """
    src = policies_dir() if out_dir is None else Path(out_dir)
    out: dict[tuple[int, float], Any] = {}
    for npz in sorted(Path(str(src)).glob("*.npz")):
        meta = read_sidecar(npz)["meta"]
        if meta.get("policy_format") != POLICY_FORMAT:
            continue
        try:
            level, h = int(meta["level"]), float(meta["horizon_nm"])
            n = int(meta["validation"]["encounters"])
            rates = [float(r["los_vs_prev"]) for r in meta["history"]]
            best = int(meta["best_round"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{npz.with_suffix('.json')}: no validation history ({exc})") from None
        conv = meta.get("convergence")
        stable = (
            conv["stable_from_round"]
            if isinstance(conv, dict) and "stable_from_round" in conv
            else stable_round(rates, n, DEFAULT_STABLE_WINDOW)
        )
        bounds = [wilson_interval(round(r * n), n) for r in rates]
        out[(level, h)] = {
            "rate": rates,
            "low": [lo for lo, _ in bounds],
            "high": [hi for _, hi in bounds],
            "best": best,
            "stable": stable,
            "n": n,
        }
    return out
