"""The paper's two scripted encounters (paper IV-A, Figs. 6-17; DESIGN 8.2, 9.2; issue 5).

Two manned aircraft, A (slot 0, the first-named pilot of a case) and B (slot 1), fly
head-on along the x axis (A eastbound from x = -d/2, B westbound from x = +d/2), with
destinations on their initial (3D, straight) tracks ``dest_past_nm`` = 30 nm past the
midpoint, where the horizontal CPA of straight flight lies. Pilots' distance horizon
10 nm; cases L1 vs L0, L2 vs L1, L1 vs L1, dynamic (base 1, belief variant) vs L1 and
the literal dynamic pilot (base 1) vs L1.

* **Scenario 1** (paper: head-on, 21.3 nm and 1000 ft apart): both level at 300 kt, A at
  20000 ft, B above. The paper's LoS rule is strict ("less than 1000 ft"), and so is
  ours: at exactly 1000 ft two level aircraft are separated, no pilot detects a predicted
  LoS and every case flies straight. We start B **999 ft** above A (1000 ft to the
  paper's precision, 1 ft inside the minimum) so that straight flight loses separation
  and the pilots have a conflict to resolve, as in the paper's figures.
* **Scenario 2** (paper: 21 nm and 1000 ft apart, one level, the other climbing at
  1968 ft/min): A level at 25000 ft, B 1000 ft below climbing at 1968 ft/min, both at
  **500 kt**. The climber crosses A's altitude band during the first 61 s (1000 ft each
  way at 1968 ft/min), so straight flight loses separation only if the aircraft are
  within 5 nm by then: a closure above 16 nm / 61 s = 944 kt. 500 + 500 kt is the
  lowest round speed that does it (LoS from 57.6 s to 61.0 s); at 300 kt each the pair
  would pass 2150 ft apart vertically and no pilot would react.

Each run gets the layout of ``hasim run`` (``config.toml`` -- a valid scenario file --,
``summary.json``, ``trajectories.parquet``; written by the functions of
:mod:`hasim.runner.rundir` and :func:`hasim.io.atomic.atomic_dir`), so ``hasim replay`` works
on it. The recorder stores the level each pilot *flew* at each snapshot
(:func:`hasim.pilots.dynamic.with_current_levels`), so a dynamic pilot's level over time
is in the ``level`` column whether or not the engine copies it into the state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from hasim import __version__
from hasim.dynamics.state import AircraftState
from hasim.geometry.cylinder import LOS_H_M, LOS_V_M
from hasim.io.atomic import atomic_dir, atomic_write_text
from hasim.pilots.base import PilotPolicy, PilotSet
from hasim.pilots.dynamic import with_current_levels
from hasim.pilots.registry import PilotSpec
from hasim.runner.rundir import CONFIG_FILE, SUMMARY_FILE, TRAJECTORIES_FILE, summary_json
from hasim.scenarios.build import build_scenario
from hasim.scenarios.loader import apply_overrides, parse_scenario
from hasim.scenarios.schema import ScenarioConfig
from hasim.scenarios.tomlw import resolved_config_toml
from hasim.sim.engine import simulate
from hasim.sim.recorder import ParquetRecorder
from hasim.studies.encounters.difficult import REASON_NAMES, SearchParams, label_difficult
from hasim.studies.encounters.study import pilot_source
from hasim.types import BoolArray
from hasim.units import fpm_to_mps, kt_to_mps, m_to_ft, m_to_nm, nm_to_m

__all__ = [
    "CASES",
    "HORIZON_NM",
    "SCENARIOS",
    "ScriptedCase",
    "ScriptedScenario",
    "run_scripted",
    "scripted_config",
]

HORIZON_NM: float = 10.0
"""Pilots' distance horizon in the scripted encounters (paper IV-A)."""


@dataclass(frozen=True)
class ScriptedScenario:
    """One scripted geometry (A eastbound from x = -d/2, B westbound from x = +d/2).

    Attributes:
        key: directory prefix (``s1``, ``s2``).
        title: what the paper says.
        horizontal_nm: initial horizontal distance d, nm.
        alt_a_ft: A's start altitude, ft.
        dz_ft: B's start altitude minus A's, ft.
        speed_kt: (A, B) airspeeds, kt.
        vrate_fpm: (A, B) vertical rates, ft/min.
        dest_past_nm: destinations' horizontal distance past the midpoint, nm.
        post_cpa_s: simulated time after the straight-flight CPA, s.
    """

    key: str
    title: str
    horizontal_nm: float
    alt_a_ft: float
    dz_ft: float
    speed_kt: tuple[float, float]
    vrate_fpm: tuple[float, float]
    dest_past_nm: float = 30.0
    post_cpa_s: float = 60.0

    @property
    def t_cpa_s(self) -> float:
        """Time of the straight-flight horizontal CPA (the midpoint crossing), s."""
        vh = [
            math.sqrt(kt_to_mps(v) ** 2 - fpm_to_mps(r) ** 2)
            for v, r in zip(self.speed_kt, self.vrate_fpm, strict=True)
        ]
        return nm_to_m(self.horizontal_nm) / sum(vh)

    @property
    def duration_s(self) -> float:
        """Simulated time: ``ceil(t_cpa + post_cpa_s)``, s."""
        return float(math.ceil(self.t_cpa_s + self.post_cpa_s))


SCENARIOS: tuple[ScriptedScenario, ...] = (
    ScriptedScenario(
        "s1", "head-on, 21.3 nm and 1000 ft apart", 21.3, 20000.0, 999.0, (300.0, 300.0),
        (0.0, 0.0),
    ),
    ScriptedScenario(
        "s2", "21 nm and 1000 ft apart, one level, one climbing at 1968 ft/min", 21.0,
        25000.0, -1000.0, (500.0, 500.0), (0.0, 1968.0),
    ),
)  # fmt: skip
"""The paper's scenarios 1 and 2 (module docstring: the speeds and the 999 ft)."""


@dataclass(frozen=True)
class ScriptedCase:
    """Pilots of A and B (``name``, ``base_level`` for a dynamic pilot; A's dynamic
    variant, :mod:`hasim.pilots.dynamic`)."""

    key: str
    label: str
    a: tuple[str, int]
    b: tuple[str, int]
    variant: str = "belief"


CASES: tuple[ScriptedCase, ...] = (
    ScriptedCase("L1vL0", "level-1 vs level-0", ("level1", 1), ("level0", 0)),
    ScriptedCase("L2vL1", "level-2 vs level-1", ("level2", 2), ("level1", 1)),
    ScriptedCase("L1vL1", "level-1 vs level-1", ("level1", 1), ("level1", 1)),
    ScriptedCase("D1vL1", "dynamic level-1 vs level-1", ("dynamic", 1), ("level1", 1)),
    ScriptedCase(
        "D1litvL1", "dynamic (literal) level-1 vs level-1", ("dynamic", 1), ("level1", 1),
        "literal",
    ),
)  # fmt: skip
"""The four cases of paper IV-A, and the dynamic pilot of the paper's Fig. 9 read
literally (one level up on a detected conflict) beside the default belief variant."""


def _aircraft(
    sc: ScriptedScenario, k: int, pilot: tuple[str, int], variant: str = "belief"
) -> dict[str, Any]:
    """Scenario-file entry of A (k = 0) or B (k = 1)."""
    sign = -1.0 if k == 0 else 1.0  # A starts west, flies east
    x0 = sign * sc.horizontal_nm / 2.0
    alt = sc.alt_a_ft + (sc.dz_ft if k == 1 else 0.0)
    v, vz = kt_to_mps(sc.speed_kt[k]), fpm_to_mps(sc.vrate_fpm[k])
    run_nm = sc.horizontal_nm / 2.0 + sc.dest_past_nm  # horizontal leg to the destination
    climb_ft = m_to_ft(nm_to_m(run_nm) * vz / math.sqrt(v * v - vz * vz))
    entry: dict[str, Any] = {
        "id": "A" if k == 0 else "B",
        "kind": "manned",
        "x_nm": x0,
        "y_nm": 0.0,
        "alt_ft": alt,
        "heading_deg": 90.0 if k == 0 else 270.0,
        "speed_kt": sc.speed_kt[k],
        "vertical_rate_fpm": sc.vrate_fpm[k],
        "destination": {"x_nm": -sign * sc.dest_past_nm, "y_nm": 0.0, "alt_ft": alt + climb_ft},
        "pilot": pilot[0],
    }
    if pilot[0] != "level0":
        entry["pilot_horizon_nm"] = HORIZON_NM
    if pilot[0] == "dynamic":
        entry |= {"pilot_base_level": pilot[1], "pilot_dynamic_variant": variant}
    return entry


def scripted_config(sc: ScriptedScenario, case: ScriptedCase) -> ScenarioConfig:
    """The validated scenario of one (scenario, case) run (nobody equipped with SAA)."""
    data = {
        "name": f"{sc.key}_{case.key}",
        "description": f"paper IV-A scenario {sc.key[1:]} ({sc.title}): {case.label}",
        "sim": {"duration_s": sc.duration_s, "seed": 0, "record_every_s": 1.0},
        "saa": {"equipped": "none"},
        "aircraft": [_aircraft(sc, 0, case.a, case.variant), _aircraft(sc, 1, case.b)],
    }
    return parse_scenario(data, f"scripted {sc.key} {case.key}")


PilotFactory = Callable[[PilotSpec], PilotPolicy]


class _LevelRecorder:
    """A ParquetRecorder whose ``level`` column holds the level each pilot flew."""

    def __init__(self, inner: ParquetRecorder, pilots: PilotSet) -> None:
        self.inner, self.pilots, self.every_s = inner, pilots, inner.every_s

    def record(self, state: AircraftState, in_los: BoolArray) -> None:
        self.inner.record(with_current_levels(state, self.pilots), in_los)

    def close(self) -> None:
        self.inner.close()


def _specs(cfg: ScenarioConfig) -> list[PilotSpec]:
    return [
        PilotSpec.of(a.pilot or "level0", a.pilot_horizon_nm, a.pilot_base_level,
                     a.pilot_dynamic_variant)
        for a in cfg.aircraft
    ]  # fmt: skip


def _run_one(cfg: ScenarioConfig, run_dir: Path, factory: PilotFactory | None) -> dict[str, Any]:
    """Simulate one run into ``run_dir`` in the layout of ``hasim run``; its summary."""
    specs = _specs(cfg)
    if factory is None:
        built = build_scenario(cfg)
        pilots, state = built.pilots, built.state
    else:  # stand-in policies: build the geometry with level-0 pilots, then swap them in
        plain = apply_overrides(
            cfg,
            {f"aircraft[{i}].{f}": v for i in range(len(specs))
             for f, v in (("pilot", "level0"), ("pilot_base_level", None),
                          ("pilot_dynamic_variant", None))},
        )  # fmt: skip
        built = build_scenario(plain)
        uniq = list(dict.fromkeys(specs))
        pilots = PilotSet(
            tuple(factory(s) for s in uniq),
            np.array([[uniq.index(s) for s in specs]], np.int64),
        )
        state = built.state.replace(level=np.array([[s.level for s in specs]], np.int8))
    with atomic_dir(run_dir, overwrite=True) as tmp:
        (tmp / CONFIG_FILE).write_text(resolved_config_toml(cfg), encoding="utf-8")
        rec = _LevelRecorder(
            ParquetRecorder(tmp / TRAJECTORIES_FILE, built.ids, 1.0, frame_deg=built.frame_deg),
            pilots,
        )
        try:
            result = simulate(
                state, built.plan, built.params, pilots, np.random.default_rng(0), rec
            )
        except BaseException:
            rec.inner.abort()
            raise
        rec.close()
        summary = {"scenario": cfg.name, "seed": cfg.sim.seed, "hasim_version": __version__}
        summary |= result.summary(built.ids)
        (tmp / SUMMARY_FILE).write_text(summary_json(summary), encoding="utf-8")
    return summary


def _tracks(run_dir: Path) -> dict[str, np.ndarray]:
    """(T, 2) arrays of a run's trajectories: t, x, y, z, level, active."""
    tab = pq.read_table(run_dir / TRAJECTORIES_FILE).to_pydict()
    t = np.asarray(tab["t_s"]).reshape(-1, 2)
    out = {"t": t[:, 0]}
    for col in ("x_m", "y_m", "z_m", "level", "active"):
        out[col] = np.asarray(tab[col]).reshape(-1, 2)
    return out


def _geometry(sc: ScriptedScenario) -> dict[str, Any]:
    cfg = scripted_config(sc, CASES[0])
    built = build_scenario(apply_overrides(cfg, {"aircraft[0].pilot": "level0"}))
    p = built.state.pos[0]
    return {
        "title": sc.title,
        "initial_horizontal_nm": round(m_to_nm(float(np.hypot(*(p[1, :2] - p[0, :2])))), 6),
        "initial_vertical_ft": round(m_to_ft(float(p[1, 2] - p[0, 2])), 6),
        "speed_kt": list(sc.speed_kt),
        "vertical_rate_fpm": list(sc.vrate_fpm),
        "duration_s": sc.duration_s,
        "straight_flight_t_cpa_s": round(sc.t_cpa_s, 3),
        **_oracle(built.state, built.plan, sc.duration_s),
    }


def _oracle(state: AircraftState, plan: Any, duration_s: float) -> dict[str, Any]:
    """The difficult oracle on the scripted geometry at the pilots' horizon."""
    lab = label_difficult(state, plan, HORIZON_NM, search=SearchParams(t_end_s=duration_s))
    t = float(lab.t_detect_s[0])
    return {
        "difficult": bool(lab.difficult[0]),
        "difficult_reason": REASON_NAMES[int(lab.reason[0])],
        "first_detection_s": t if math.isfinite(t) else None,
    }


def run_scripted(
    out: Path,
    pilot_factory: PilotFactory | None = None,
    scenarios: Sequence[ScriptedScenario] = SCENARIOS,
    cases: Sequence[ScriptedCase] = CASES,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run every (scenario, case) into ``out/<scenario>_<case>/`` and draw the figures.

    Writes ``out/summary.json`` (per scenario: the geometry, the oracle's label at
    10 nm, and per case the minimum horizontal / vertical separation, LoS and NMAC
    events and the levels flown) and the PNGs ``<s>_<case>_plan.png``,
    ``<s>_horizontal.png``, ``<s>_vertical.png``. Returns the summary.

    Raises:
        hasim.pilots.registry.PilotUnavailableError: no factory and no trained policies.
    """
    from hasim.viz.encounter_plots import distance_figure, save_png, trajectory_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {
        "study": "scripted",
        "hasim_version": __version__,
        "horizon_nm": HORIZON_NM,
        "pilots": pilot_source(pilot_factory),
        "scenarios": {},
    }
    total, done = len(scenarios) * len(cases), 0
    for sc in scenarios:
        entry = {**_geometry(sc), "cases": {}}
        hor: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        ver: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for case in cases:
            cfg = scripted_config(sc, case)
            run_dir = out / f"{sc.key}_{case.key}"
            s = _run_one(cfg, run_dir, pilot_factory)
            tr = _tracks(run_dir)
            both = tr["active"].all(axis=1)
            dx = tr["x_m"][:, 1] - tr["x_m"][:, 0]
            dy = tr["y_m"][:, 1] - tr["y_m"][:, 0]
            hor[case.label] = (tr["t"][both], m_to_nm(np.hypot(dx, dy)[both]))
            ver[case.label] = (
                tr["t"][both],
                m_to_ft(np.abs(tr["z_m"][:, 1] - tr["z_m"][:, 0])[both]),
            )
            pair = s["pairs"][0]
            levels = {
                ident: sorted({int(v) for v in tr["level"][tr["active"][:, k], k]})
                for k, ident in enumerate(("A", "B"))
            }
            entry["cases"][case.key] = {
                "label": case.label,
                "min_horizontal_nm": pair["min_horizontal_nm"],
                "min_vertical_ft": pair["min_vertical_ft"],
                "los": s["los_events"] > 0,
                "los_events": s["los_events"],
                "nmac_events": s["nmac_events"],
                "levels_flown": levels,
                "run_dir": run_dir.name,
            }
            dest = np.array([[a.destination.x_nm, a.destination.y_nm] for a in cfg.aircraft
                             if a.destination is not None])  # fmt: skip
            names = [f"A: {case.a[0]}", f"B: {case.b[0]}"]
            fig = trajectory_figure(
                tr["t"], m_to_nm(tr["x_m"]), m_to_nm(tr["y_m"]), tr["level"], tr["active"],
                names, dest, f"Scenario {sc.key[1:]}: {case.label} (squares every 20 s "
                "and at each change of level)",
            )  # fmt: skip
            save_png(fig, out / f"{sc.key}_{case.key}_plan.png")
            done += 1
            if progress is not None:
                progress(done, total)
        lim_h, lim_v = m_to_nm(LOS_H_M), m_to_ft(LOS_V_M)
        t1 = f"Scenario {sc.key[1:]}: horizontal distance"
        save_png(distance_figure(hor, lim_h, "horizontal distance (nm)", t1),
                 out / f"{sc.key}_horizontal.png")  # fmt: skip
        t2 = f"Scenario {sc.key[1:]}: vertical distance"
        save_png(distance_figure(ver, lim_v, "vertical distance (ft)", t2),
                 out / f"{sc.key}_vertical.png")  # fmt: skip
        doc["scenarios"][sc.key] = entry
    atomic_write_text(out / "summary.json", summary_json(doc))
    return doc
