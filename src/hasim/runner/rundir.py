"""A run directory: one scenario file simulated into ``DIR`` (DESIGN 11; ``hasim run``).

:func:`run_scenario` writes ``DIR/config.toml`` (the resolved config, every default filled),
``DIR/summary.json`` (the run's summary with the scenario name, seed and hasim
version) and ``DIR/trajectories.parquet``; a scenario with ``[daa]`` also writes
``DIR/daa.parquet`` (the DO-365 alerting table, :mod:`hasim.runner.daa_out`; with
``bands = true`` also ``DIR/daa_bands.parquet``, the guidance bands) and a
``daa`` block in the summary. Everything is validated before anything
is written; the files are produced in a temporary sibling directory and moved into
place only when the run has finished (:func:`hasim.io.atomic.atomic_dir`), so a
failed run leaves nothing behind.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hasim import __version__
from hasim.io import UserError, json_text
from hasim.io.atomic import atomic_dir
from hasim.scenarios.loader import ScenarioError, apply_overrides, load_scenario
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.tomlw import resolved_config_toml

__all__ = [
    "CONFIG_FILE",
    "DAA_BANDS_FILE",
    "DAA_FILE",
    "SUMMARY_FILE",
    "TRAJECTORIES_FILE",
    "check_out_dir",
    "run_scenario",
    "summary_json",
]

CONFIG_FILE = "config.toml"
SUMMARY_FILE = "summary.json"
TRAJECTORIES_FILE = "trajectories.parquet"
DAA_FILE = "daa.parquet"
DAA_BANDS_FILE = "daa_bands.parquet"


def summary_json(summary: dict[str, Any]) -> str:
    """The summary as JSON text (what ``summary.json`` holds and ``--json`` prints)."""
    return json_text(summary)


def _resolve(scenario: Path, seed: int | None, record_every_s: float | None) -> ScenarioConfig:
    """Load the file and apply the command-line overrides (then validated as the file is)."""
    cfg = load_scenario(scenario)
    overrides: dict[str, Any] = {}
    if seed is not None:
        overrides["sim.seed"] = seed
    if record_every_s is not None:
        overrides["sim.record_every_s"] = record_every_s
    elif cfg.sim.record_every_s is None:
        overrides["sim.record_every_s"] = cfg.sim.dt_s  # the CLI always records
    try:
        return apply_overrides(cfg, overrides)
    except ScenarioError as exc:
        flag = {"sim.seed": "--seed", "sim.record_every_s": "--record-every-s"}.get(exc.field)
        if flag is None:
            raise
        raise ScenarioError(f"{scenario} with {flag}", exc.field, exc.problem) from None


def check_out_dir(out: Path, force: bool) -> None:
    """Refuse an output directory that cannot take a new run directory.

    Raises:
        UserError: ``out`` is a file, a non-empty directory (unless ``force``), or its
            nearest existing ancestor is not a writable directory.
    """
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise UserError(
            f"--out {out}: directory exists and is not empty (use --force to overwrite)"
        )
    ancestor = next((p for p in (out.absolute(), *out.absolute().parents) if p.exists()), None)
    if ancestor is None or not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise UserError(f"--out {out}: cannot create or write it (check the parent directory)")


def run_scenario(
    scenario: Path,
    out: Path,
    *,
    seed: int | None = None,
    record_every_s: float | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Simulate a scenario file and write its results into ``out`` atomically.

    Args:
        scenario: the TOML scenario file.
        out: the result directory (created; must be absent or empty unless ``force``).
        seed: overrides ``[sim] seed``.
        record_every_s: overrides ``[sim] record_every_s`` (default: the file's, else dt_s).
        force: write into an existing non-empty ``out``, replacing the three result files.
        progress: optional callback ``(steps_done, n_steps)``.

    Returns:
        The summary written to ``summary.json``.

    Raises:
        UserError: a bad scenario, override or output directory; nothing is written.
    """
    cfg = _resolve(Path(scenario), seed, record_every_s)
    out = Path(out)
    from hasim.scenarios.build import build_scenario  # the engine loads only for valid input

    built = build_scenario(cfg)
    from hasim.runner.batching import check_fits

    check_fits(built.state.n_aircraft, built.state.n_worlds, str(scenario))
    check_out_dir(out, force)
    from hasim.sim.engine import simulate
    from hasim.sim.recorder import ParquetRecorder

    every_s = cfg.sim.record_every_s
    assert every_s is not None  # filled by _resolve
    try:
        with atomic_dir(out, overwrite=force) as tmp:
            (tmp / CONFIG_FILE).write_text(resolved_config_toml(cfg), encoding="utf-8")
            daa = built.params.daa is not None
            recorder = ParquetRecorder(
                tmp / TRAJECTORIES_FILE, built.ids, every_s, frame_deg=built.frame_deg, alert=daa
            )
            try:
                result = simulate(
                    built.state,
                    built.plan,
                    built.params,
                    built.pilots,
                    np.random.default_rng(cfg.sim.seed),
                    recorder=recorder,
                    progress=progress,
                )
            except BaseException:
                recorder.abort()
                raise
            recorder.close()
            summary: dict[str, Any] = {
                "scenario": cfg.name,
                "seed": cfg.sim.seed,
                "hasim_version": __version__,
                **result.summary(built.ids),
            }
            if result.daa is not None:
                from hasim.runner.daa_out import daa_summary, write_bands_table, write_daa_table

                summary["daa"] = daa_summary(result.daa, built.ids, result.daa_world)
                if result.daa.params.table:
                    write_daa_table(result.daa, built.ids, tmp / DAA_FILE)
                if result.daa.bands is not None:
                    write_bands_table(result.daa.bands, built.ids, tmp / DAA_BANDS_FILE)
            (tmp / SUMMARY_FILE).write_text(summary_json(summary), encoding="utf-8")
    except (FileExistsError, NotADirectoryError, PermissionError) as exc:
        raise UserError(f"--out {out}: {exc.strerror or exc}") from None
    return summary
