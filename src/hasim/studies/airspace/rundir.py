"""One crowded-airspace run written as a directory (``hasim airspace``; DESIGN 7, 8.3, 11).

:func:`run_airspace` simulates :func:`hasim.studies.airspace.run.simulate_airspace`
and writes, atomically and only when the run finished:

* ``DIR/config.toml``: the resolved scenario of the run (traffic, pilots, ``[saa]``,
  ``[sim]`` with the engine seed), runnable by ``hasim run`` and read by ``hasim replay``;
* ``DIR/airspace.toml``: the resolved run config (and the seed, as a comment);
* ``DIR/summary.json``: the DESIGN 7 metrics, level counts and timings;
* ``DIR/trajectories.parquet``: when ``record_every_s`` is set;
* ``DIR/airspace.png``: the plan view (paper Fig. 1) at ``snapshot_s`` (default 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hasim.io import UserError
from hasim.io.atomic import atomic_dir
from hasim.runner.rundir import (
    CONFIG_FILE,
    SUMMARY_FILE,
    TRAJECTORIES_FILE,
    check_out_dir,
    summary_json,
)
from hasim.scenarios.tomlw import dumps, resolved_config_toml
from hasim.studies.airspace.run import (
    AirspaceRunConfig,
    expand,
    simulate_airspace,
    trained_pilots_available,
)

__all__ = ["PLOT_FILE", "run_airspace"]

PLOT_FILE = "airspace.png"
"""The plan view of the run (paper Fig. 1)."""


def _check_snapshot(t: float, duration: float, period: float) -> None:
    k = t / period
    if not (math.isfinite(t) and 0.0 <= t <= duration + 1e-9) or abs(k - round(k)) > 1e-9:
        raise UserError(
            f"--snapshot-s {t:g}: must lie in [0, {duration:g}] s and be a whole multiple "
            f"of {period:g} s (the recording period, else dt_s)"
        )


def run_airspace(
    cfg: AirspaceRunConfig,
    seed: int,
    out: Path,
    *,
    snapshot_s: float = 0.0,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Simulate one crowded-airspace run and write its directory (module docstring).

    Raises:
        UserError: a bad seed, snapshot time or output directory, or trained pilots
            that cannot be loaded; nothing is written then.
    """
    from hasim.scenarios.build import build_scenario
    from hasim.viz.airspace_plot import plot_airspace

    if seed < 0:
        raise UserError(f"--seed {seed}: must be >= 0")
    if cfg.pilots == "trained" and not trained_pilots_available(cfg.levels.horizon_nm):
        raise UserError(
            "the trained level-k policies are not available (hasim.pilots.registry); "
            "use --pilots level0 for the level-0 stand-in"
        )
    exp = expand(cfg, seed)
    sim = exp.scenario.sim
    _check_snapshot(snapshot_s, sim.duration_s, sim.record_every_s or sim.dt_s)
    build_scenario(exp.scenario)  # loads the pilots: fails here, before anything is written
    out = Path(out)
    check_out_dir(out, force)
    record = sim.record_every_s is not None
    try:
        with atomic_dir(out, overwrite=force) as tmp:
            res = simulate_airspace(
                cfg,
                seed,
                trajectory_path=tmp / TRAJECTORIES_FILE if record else None,
                snapshot_s=snapshot_s,
                progress=progress,
                expanded=exp,
            )
            (tmp / CONFIG_FILE).write_text(resolved_config_toml(exp.scenario), "utf-8")
            head = f"Resolved hasim airspace run config; seed {seed} (docs/responsibility.md)."
            run_doc = cfg.model_dump(mode="json", exclude_none=True)
            (tmp / "airspace.toml").write_text(dumps(run_doc, header=head), "utf-8")
            (tmp / SUMMARY_FILE).write_text(summary_json(res.summary), "utf-8")
            snap, b = res.snapshot, res.built
            assert snap is not None  # asked for with snapshot_s
            plot_airspace(
                tmp / PLOT_FILE, snap.pos, snap.kind, snap.active, b.plan.start[0],
                b.plan.waypoints[0], b.plan.n_waypoints[0],
                (b.params.box.x_max_m, b.params.box.y_max_m), t_s=snap.t_s,
                title=f"{exp.scenario.name}: plan view at t = {snap.t_s:g} s (synthetic traffic)",
                ids=b.ids,
            )  # fmt: skip
    except (FileExistsError, NotADirectoryError, PermissionError) as exc:
        raise UserError(f"--out {out}: {exc.strerror or exc}") from None
    return res.summary
