"""The paper's two scripted encounters (issue 5; hasim.studies.scripted.study, paper IV-A).

Geometry against the paper's numbers, the reasons for our two choices (999 ft, 500 kt)
as properties of straight flight, and the full run with stand-in pilots: summary, run
directories in the layout of ``hasim run`` (replayable), the recorded level of a
dynamic pilot, and the figures' pixel sizes.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from matplotlib.image import imread

from hasim.dynamics.state import AircraftState
from hasim.pilots.actions import STRAIGHT
from hasim.pilots.base import DecisionContext, PilotPolicy, PilotSet
from hasim.pilots.level0 import Level0
from hasim.pilots.observation import ObservationParams, observe
from hasim.pilots.registry import PilotSpec
from hasim.pilots.rules import VerticalRule
from hasim.scenarios.build import build_scenario
from hasim.scenarios.loader import apply_overrides, load_scenario
from hasim.sim.engine import simulate
from hasim.studies.scripted.docs import scripted_markdown, write_scripted_docs
from hasim.studies.scripted.study import CASES, SCENARIOS, run_scripted, scripted_config
from hasim.types import Int8Array
from hasim.units import FPM, FT, NM, nm_to_m
from hasim.viz.replay import build_replay

S1, S2 = SCENARIOS


class SwitchingRule(VerticalRule):
    """Stand-in dynamic pilot: exposes ``current_level`` (base 1, 2 while in conflict)."""

    name = "switching-rule"

    def reset(self, state: AircraftState) -> None:
        """Base level everywhere."""
        self.current_level = np.ones(state.active.shape, np.int8)

    def decide(self, ctx: DecisionContext) -> Int8Array:
        """As the vertical rule; level 2 while a conflict is detected."""
        o = ctx.observation(self.obs)
        self.current_level = np.where(o.status == 1, 2, 1).astype(np.int8)
        return super().decide(ctx)


def stand_in(spec: PilotSpec) -> PilotPolicy:
    if spec.name == "level0":
        return Level0()
    if spec.name == "dynamic":
        return SwitchingRule(spec.horizon_nm or 10.0)
    return VerticalRule(spec.horizon_nm or 10.0)


def _level0(sc: Any) -> Any:
    cfg = scripted_config(sc, CASES[0])
    return build_scenario(apply_overrides(cfg, {"aircraft[0].pilot": "level0"}))


def test_geometry() -> None:
    for sc, d_nm, dz_ft in ((S1, 21.3, 999.0), (S2, 21.0, -1000.0)):
        b = _level0(sc)
        p, v = b.state.pos[0], b.state.vel[0]
        assert np.hypot(*(p[1, :2] - p[0, :2])) == pytest.approx(d_nm * NM, abs=1e-6)
        # Paper: 1000 ft. Scenario 1 is 1 ft inside (docstring); both within 1 ft of it.
        assert p[1, 2] - p[0, 2] == pytest.approx(dz_ft * FT, abs=1e-6)
        assert abs(abs(p[1, 2] - p[0, 2]) - 1000.0 * FT) <= 1.0 * FT
        assert v[0, 0] > 0 and v[1, 0] < 0 and v[0, 1] == pytest.approx(0.0, abs=1e-9)
        assert v[0, 2] == 0.0  # A level in both scenarios
        dest = b.plan.final_target()[0]
        for k in range(2):  # destinations on the initial 3D tracks, ahead
            leg = dest[k] - p[k]
            assert np.linalg.norm(np.cross(leg, v[k])) <= 1e-6 * np.linalg.norm(leg) * 300
            assert leg @ v[k] > 0
    v2 = _level0(S2).state.vel[0]
    assert v2[1, 2] == pytest.approx(1968.0 * FPM, abs=1e-12)  # B climbs at 1968 ft/min
    assert S1.speed_kt == (300.0, 300.0) and S2.speed_kt == (500.0, 500.0)


def _straight(sc: Any, **changes: float) -> tuple[bool, bool]:
    """(LoS under straight flight, any detection at 10 nm) for a (modified) scenario."""
    b = _level0(dataclasses.replace(sc, **changes))
    ps = PilotSet((Level0(),), np.zeros((1, 2), np.int64))
    res = simulate(b.state, b.plan, b.params, ps, np.random.default_rng(0))
    seen, state = False, b.state
    obs = ObservationParams(horizon_m=nm_to_m(10.0))
    for t in np.arange(0.0, sc.duration_s, 5.0):  # straight flight: positions are linear
        s = state.replace(pos=state.pos + state.vel * t, t=t)
        seen |= bool(np.any(observe(s, b.plan, obs, np.full((1, 2), STRAIGHT, np.int8)).status))
    return bool(res.metrics.los_events.sum() > 0), seen


def test_scenarios_are_conflicts_and_why() -> None:
    assert _straight(S1) == (True, True)
    assert _straight(S2) == (True, True)
    # Exactly 1000 ft apart and level: separated under the strict rule, nobody detects.
    assert _straight(S1, dz_ft=1000.0) == (False, False)
    # Scenario 2 at 300 kt each: the climber is far above by the time they are 5 nm apart.
    assert _straight(S2, speed_kt=(300.0, 300.0)) == (False, False)


@pytest.fixture(scope="module")
def scripted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("scripted")
    return out, run_scripted(out, stand_in)


def test_summary_has_every_case(scripted: tuple[Path, dict[str, Any]]) -> None:
    out, doc = scripted
    assert json.loads((out / "summary.json").read_text()) == doc
    assert set(doc["scenarios"]) == {"s1", "s2"}
    for sc in doc["scenarios"].values():
        assert list(sc["cases"]) == ["L1vL0", "L2vL1", "L1vL1", "D1vL1", "D1litvL1"]
        assert sc["first_detection_s"] is not None and not sc["difficult"]
        for c in sc["cases"].values():
            assert c["min_horizontal_nm"] >= 0 and c["min_vertical_ft"] >= 0
            los_possible = c["min_horizontal_nm"] < 5 and c["min_vertical_ft"] < 1000
            assert c["los"] == (c["los_events"] > 0)
            assert los_possible or not c["los"]  # a LoS needs both minima inside
    s1 = doc["scenarios"]["s1"]
    assert s1["initial_horizontal_nm"] == pytest.approx(21.3)
    assert s1["initial_vertical_ft"] == pytest.approx(999.0)


def test_run_dirs_are_replayable(scripted: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    out, _ = scripted
    for sc in SCENARIOS:
        for case in CASES:
            run = out / f"{sc.key}_{case.key}"
            assert {p.name for p in run.iterdir()} == {
                "config.toml",
                "summary.json",
                "trajectories.parquet",
            }
            assert load_scenario(run / "config.toml") == scripted_config(sc, case)
    page = build_replay(out / "s1_D1vL1", tmp_path / "replay.html")
    assert page.stat().st_size > 10_000


def test_dynamic_level_is_recorded(scripted: tuple[Path, dict[str, Any]]) -> None:
    out, doc = scripted
    tab = pq.read_table(out / "s1_D1vL1" / "trajectories.parquet").to_pydict()
    lv = np.asarray(tab["level"]).reshape(-1, 2)
    assert set(lv[:, 0]) == {1, 2}  # the switching stand-in goes to 2 during the conflict
    assert set(lv[:, 1]) == {1}
    assert doc["scenarios"]["s1"]["cases"]["D1vL1"]["levels_flown"]["A"] == [1, 2]
    literal = doc["scenarios"]["s1"]["cases"]["D1litvL1"]
    assert literal["levels_flown"]["A"] == [1, 2]  # one level up on the detected conflict
    cfg = load_scenario(out / "s1_D1litvL1" / "config.toml")
    assert cfg.aircraft[0].pilot_dynamic_variant == "literal"


def test_figures(scripted: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    out, doc = scripted
    sizes = {"plan": (400, 1000), "horizontal": (500, 700), "vertical": (500, 700)}
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) == 2 * len(CASES) + 2 * 2
    for png in pngs:
        img = imread(png)
        assert img.shape[:2] == sizes[png.stem.rsplit("_", 1)[1]]
        assert np.ptp(img[..., :3]) > 0.5  # drawn, not blank
    path = write_scripted_docs(doc, out, tmp_path / "docs")
    text = path.read_text()
    assert text.count("figures/scripted_s") == len(pngs)
    assert "<!-- BEGIN scripted -->" in text
    assert text == (tmp_path / "docs" / "results.md").read_text()
    md = scripted_markdown(doc, {})
    assert md.count("| 1 |") == len(CASES) and md.count("| 2 |") == len(CASES)


def test_plan_figures_show_every_level_flown(scripted: tuple[Path, dict[str, Any]]) -> None:
    """A level flown for a decision period or two shows on the plan figure (a square at
    each change of level, the track coloured by level): level-2 green appears where the
    dynamic pilot switched and nowhere in the cases that never fly level 2."""
    out, doc = scripted

    def green_pixels(case: str) -> int:
        img = imread(out / f"s1_{case}_plan.png")[..., :3]
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        return int(np.sum((r < 0.2) & (g > 0.35) & (g < 0.65) & (b < 0.2)))

    legend_only = green_pixels("L1vL0")  # levels 1 and 0: the legend's level-2 square only
    for case, entry in doc["scenarios"]["s1"]["cases"].items():
        flew_2 = 2 in entry["levels_flown"]["A"] + entry["levels_flown"]["B"]
        assert (green_pixels(case) > legend_only) == flew_2, case
