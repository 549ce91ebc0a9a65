"""Pilots in scenario files and ``hasim run`` (DESIGN 6, 11; issue 3 item 8).

Most tests replace the registry's loader of trained policies with rule-based stand-ins
(``_load`` and its cache are monkeypatched), so they run whether or not the trained
weights are shipped. The end-to-end runs with the real shipped policies skip while
``hasim.pilots.levelk`` / ``policy_store`` cannot load them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from hasim.cli.main import main
from hasim.dynamics.state import AircraftState
from hasim.pilots import registry
from hasim.pilots.actions import RIGHT, STRAIGHT, UP
from hasim.pilots.base import DecisionContext
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.level0 import Level0
from hasim.pilots.observation import Observation, ObservationParams
from hasim.pilots.registry import (
    KNOWN_HORIZONS_NM,
    PilotSpec,
    PilotUnavailableError,
    get_pilot,
    known_pilots,
    level_policy_for,
)
from hasim.scenarios import ScenarioError, apply_overrides, parse_scenario, resolved_config_toml
from hasim.scenarios.build import build_batch, build_scenario
from hasim.types import Int8Array
from hasim.units import nm_to_m


class Rule:
    """Stand-in trained policy for (level, horizon): a fixed action on a conflict."""

    def __init__(self, level: int, horizon_nm: float) -> None:
        self.level = level
        self.name = f"level{level}"
        self.obs_params = ObservationParams(horizon_m=nm_to_m(horizon_nm))
        self.on_conflict = (STRAIGHT, RIGHT, UP)[level]

    def act_from_obs(self, obs: Observation, *, per_world: bool = False) -> Int8Array:
        return np.where(obs.status == 1, self.on_conflict, STRAIGHT).astype(np.int8)

    def reset(self, state: AircraftState) -> None:
        """No memory."""

    def decide(self, ctx: DecisionContext) -> Int8Array:
        return self.act_from_obs(ctx.observation(self.obs_params))


@pytest.fixture
def stand_ins(monkeypatch: pytest.MonkeyPatch) -> list[tuple[int, float]]:
    """Route the registry to the stand-ins; returns the list of (level, horizon) loads."""
    loads: list[tuple[int, float]] = []

    def load(level: int, horizon_nm: float) -> Rule:
        loads.append((level, horizon_nm))
        return Rule(level, horizon_nm)

    monkeypatch.setattr(registry, "_load", load)
    monkeypatch.setattr(registry, "_cache", {})
    return loads


def _shipped() -> bool:
    try:
        level_policy_for(1, 10.0)
    except PilotUnavailableError:
        return False
    return True


NOT_SHIPPED = "trained level-k policies are not shipped yet (hasim.pilots.levelk/policy_store)"


def manned(i: int, x_nm: float, **kw: Any) -> dict[str, Any]:
    """A manned aircraft at (x_nm, 0) flying along x towards -x_nm at 20000 ft."""
    d: dict[str, Any] = {"id": f"m{i}", "kind": "manned", "x_nm": x_nm, "y_nm": 0.0}
    d |= {"alt_ft": 20000.0, "speed_kt": 300.0}
    d["destination"] = {"x_nm": -3 * x_nm, "y_nm": 0.0, "alt_ft": 20000.0}
    return d | kw


def uas(**kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {"id": "u", "kind": "uas", "x_nm": 0.0, "y_nm": 30.0, "alt_ft": 30000.0}
    return d | {"waypoints": [{"x_nm": 20.0, "y_nm": 30.0, "alt_ft": 30000.0}]} | kw


def scenario(*aircraft: dict[str, Any], duration_s: float = 100.0) -> dict[str, Any]:
    return {"name": "p", "sim": {"duration_s": duration_s}, "aircraft": list(aircraft)}


def test_registry_names_and_horizons() -> None:
    assert known_pilots() == ("level0", "level1", "level2", "dynamic")
    assert KNOWN_HORIZONS_NM == (5.0, 7.5, 10.0)
    assert isinstance(get_pilot("level0"), Level0)
    lv0 = Level0()
    assert get_pilot(lv0) is lv0
    with pytest.raises(ValueError, match="unknown pilot 'level3'"):
        get_pilot("level3")
    with pytest.raises(ValueError, match="unknown horizon 6"):
        get_pilot("level1", horizon_nm=6.0)
    with pytest.raises(ValueError, match="base level must be 1 or 2"):
        get_pilot("dynamic", base_level=0)
    with pytest.raises(ValueError, match="unknown dynamic variant"):
        get_pilot("dynamic", variant="eager")


def test_registry_shares_level_policies(stand_ins: list[tuple[int, float]]) -> None:
    a: object = get_pilot("level1", horizon_nm=7.5)
    same: list[object] = [get_pilot("level1", horizon_nm=7.5), level_policy_for(1, 7.5)]
    assert all(x is a for x in same)
    d1 = get_pilot("dynamic", 7.5, base_level=2, variant="literal")
    d2 = get_pilot("dynamic", 7.5)
    assert isinstance(d1, DynamicLevelK) and isinstance(d2, DynamicLevelK)
    assert d1 is not d2  # per-run memory: one object per group
    assert d1.base_level == 2 and d1.variant == "literal" and d2.variant == "belief"
    assert d1.policies[1] is a and d2.policies[2] is d1.policies[2]
    assert d1.obs_params.horizon_m == pytest.approx(nm_to_m(7.5))
    assert sorted(stand_ins) == [(0, 7.5), (1, 7.5), (2, 7.5)]  # each loaded once
    get_pilot("level2", horizon_nm=5)
    assert stand_ins[-1] == (2, 5.0)


@pytest.mark.skipif(_shipped(), reason="the trained policies are shipped")
def test_unshipped_policies_give_one_clear_error() -> None:
    for name in ("level1", "level2", "dynamic"):
        with pytest.raises(PilotUnavailableError, match=r"^trained policies are not shipped yet"):
            get_pilot(name)


def test_defaults_are_filled_and_round_trip() -> None:
    cfg = parse_scenario(
        scenario(
            manned(0, 10.0),
            manned(1, -10.0, pilot="level1"),
            manned(2, 12.0, pilot="dynamic"),
            manned(3, -12.0, pilot="dynamic", pilot_base_level=2, pilot_horizon_nm=5),
            uas(),
        )
    )
    got = [
        (a.pilot, a.pilot_horizon_nm, a.pilot_base_level, a.pilot_dynamic_variant)
        for a in cfg.aircraft
    ]
    assert got == [
        ("level0", None, None, None),
        ("level1", 10.0, None, None),
        ("dynamic", 10.0, 1, "belief"),
        ("dynamic", 5.0, 2, "belief"),
        (None, None, None, None),
    ]
    text = resolved_config_toml(cfg)
    assert 'pilot_dynamic_variant = "belief"' in text and "pilot_base_level = 2" in text
    import tomllib

    assert parse_scenario(tomllib.loads(text)) == cfg
    assert PilotSpec.of("level0", 5.0) == PilotSpec.of("level0")  # level-0 has no horizon


def test_build_groups_identical_specs(stand_ins: list[tuple[int, float]]) -> None:
    cfg = parse_scenario(
        scenario(
            uas(),
            manned(0, 10.0, pilot="dynamic", pilot_base_level=2, pilot_horizon_nm=7.5),
            manned(1, -10.0, pilot="level1", pilot_horizon_nm=7.5),
            manned(2, 12.0, pilot="dynamic", pilot_base_level=2, pilot_horizon_nm=7.5),
            manned(3, -12.0, pilot="dynamic", pilot_horizon_nm=7.5),  # base 1: another group
            manned(4, 14.0, pilot="dynamic", pilot_dynamic_variant="literal"),  # 10 nm
            manned(5, -14.0),
            manned(6, 16.0, pilot="level0", pilot_horizon_nm=5),  # same as level0: grouped
        )
    )
    built = build_scenario(cfg)
    assert built.pilots.assignment.tolist() == [[-1, 0, 1, 0, 2, 3, 4, 4]]
    assert built.state.level.tolist() == [[-1, 2, 1, 2, 1, 1, 0, 0]]
    pol = built.pilots.policies
    assert [p.name for p in pol] == ["dynamic", "level1", "dynamic", "dynamic", "level0"]
    assert isinstance(pol[0], DynamicLevelK) and isinstance(pol[2], DynamicLevelK)
    assert isinstance(pol[3], DynamicLevelK)
    assert (pol[0].base_level, pol[2].base_level, pol[3].variant) == (2, 1, "literal")
    shared: object = pol[1]
    assert pol[0].policies[1] is shared  # the level-1 policy is shared
    assert pol[3].obs_params.horizon_m == pytest.approx(nm_to_m(10.0))
    # A batch shares one policy per spec across worlds.
    other = apply_overrides(cfg, {"aircraft[2].pilot": "level2"})
    b = build_batch([cfg, other])
    assert b.pilots.assignment.tolist()[1] == [-1, 0, 5, 0, 2, 3, 4, 4]
    assert b.pilots.policies[5].name == "level2"


BAD: list[tuple[dict[str, Any], str]] = [
    ({"pilot": "level1", "pilot_base_level": 2}, r"aircraft\[0\]\.pilot_base_level: only a dyn"),
    ({"pilot_dynamic_variant": "literal"}, r"aircraft\[0\]\.pilot_dynamic_variant: only a dyn"),
    ({"pilot": "dynamic", "pilot_base_level": 3}, r"aircraft\[0\]\.pilot_base_level: 3 is not"),
    ({"pilot": "dynamic", "pilot_base_level": 0}, r"aircraft\[0\]\.pilot_base_level: 0 is not"),
    ({"pilot": "dynamic", "pilot_base_level": True}, r"pilot_base_level: Input should be a valid"),
    ({"pilot": "dynamic", "pilot_base_level": 1.0}, r"pilot_base_level: Input should be a valid"),
    ({"pilot": "level2", "pilot_horizon_nm": 6}, r"aircraft\[0\]\.pilot_horizon_nm: unknown hor"),
    ({"pilot_horizon_nm": "10"}, r"aircraft\[0\]\.pilot_horizon_nm: Input should be a valid num"),
    ({"pilot": "dynamic", "pilot_dynamic_variant": "x"}, r"pilot_dynamic_variant: Input should"),
    ({"pilot": "level9"}, r"aircraft\[0\]\.pilot: unknown pilot 'level9'"),
]


@pytest.mark.parametrize(("change", "pattern"), BAD)
def test_bad_pilot_fields_are_named(change: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ScenarioError, match=pattern) as info:
        parse_scenario(scenario(manned(0, 10.0) | change), "f.toml")
    assert "\n" not in str(info.value) and str(info.value).startswith("f.toml: ")


@pytest.mark.parametrize(
    "field", ["pilot_base_level", "pilot_horizon_nm", "pilot_dynamic_variant", "pilot"]
)
def test_uas_has_no_pilot_fields(field: str) -> None:
    value = {"pilot_base_level": 1, "pilot_horizon_nm": 10.0}.get(field, "belief")
    value = "level1" if field == "pilot" else value
    with pytest.raises(ScenarioError, match=rf"aircraft\[1\]\.{field}: a UAS has no pilot"):
        parse_scenario(scenario(manned(0, 10.0), uas(**{field: value})))


def test_override_from_dynamic_needs_the_dynamic_fields_cleared() -> None:
    cfg = parse_scenario(scenario(manned(0, 10.0, pilot="dynamic")))
    with pytest.raises(ScenarioError, match=r"aircraft\[0\]\.pilot_base_level: only a dynamic"):
        apply_overrides(cfg, {"aircraft[0].pilot": "level1"})
    clear = {"aircraft[0].pilot_base_level": None, "aircraft[0].pilot_dynamic_variant": None}
    out = apply_overrides(cfg, {"aircraft[0].pilot": "level1", **clear})
    assert out.aircraft[0].pilot == "level1" and out.aircraft[0].pilot_horizon_nm == 10.0


HEAD_ON = """\
name = "pilots"

[sim]
duration_s = 240.0
seed = 3

[[aircraft]]
id = "a"
kind = "manned"
x_nm = -20.0
y_nm = 0.0
alt_ft = 20000.0
speed_kt = 300.0
destination = {{ x_nm = 60.0, y_nm = 0.0, alt_ft = 20000.0 }}
pilot = "{pilot}"

[[aircraft]]
id = "b"
kind = "manned"
x_nm = 20.0
y_nm = 0.0
alt_ft = 20000.0
speed_kt = 300.0
destination = {{ x_nm = -60.0, y_nm = 0.0, alt_ft = 20000.0 }}
pilot = "level1"
"""


def _run_in_process(
    path: Path, out: Path, capsys: pytest.CaptureFixture[str]
) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(["run", str(path), "--out", str(out), "--json"])
    o, e = capsys.readouterr()
    return (0 if info.value.code is None else int(info.value.code)), o, e


def _check_run(out: Path, pilot: str) -> dict[str, Any]:
    summary: dict[str, Any] = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "pilots"
    table = pq.read_table(out / "trajectories.parquet").to_pydict()
    levels = {
        i: {lv for j, lv in zip(table["id"], table["level"], strict=True) if j == i}
        for i in ("a", "b")
    }
    assert levels["b"] == {1}
    assert levels["a"] <= ({1, 2} if pilot == "dynamic" else {int(pilot[-1])})
    resolved = (out / "config.toml").read_text()
    assert "pilot_horizon_nm = 10.0" in resolved
    return summary


@pytest.mark.parametrize("pilot", ["level1", "level2", "dynamic"])
def test_hasim_run_with_stand_in_policies(
    pilot: str,
    stand_ins: list[tuple[int, float]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD_ON.format(pilot=pilot))
    code, out, err = _run_in_process(path, tmp_path / "out", capsys)
    assert code == 0, err
    assert json.loads(out)["scenario"] == "pilots"
    _check_run(tmp_path / "out", pilot)


@pytest.fixture
def random_policy_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Real LevelKPolicy files (random networks) in a temporary "shipped" directory.

    Exercises the real chain registry -> policy_store.level_policy without
    trained weights; the policy store's per-process cache is cleared on both sides.
    """
    ps = pytest.importorskip("hasim.pilots.policy_store")
    from hasim.pilots.levelk import LevelKPolicy, obs_params_for
    from hasim.pilots.mlp import MLP, QFunction, Scaling

    d = tmp_path / "policies"
    d.mkdir()
    for level in (1, 2):
        q = QFunction(MLP(rng=np.random.default_rng(level)), Scaling.identity(15))
        pol = LevelKPolicy(q, level, obs_params_for(10.0))
        ps.save_policy(pol, d / ps.policy_filename(level, 10.0), {"note": "random test net"})
    clear = getattr(getattr(ps, "_load_shipped", None), "cache_clear", lambda: None)
    monkeypatch.setattr(ps, "policies_dir", lambda: d)
    monkeypatch.setattr(registry, "_cache", {})
    clear()
    yield d
    clear()


@pytest.mark.parametrize("pilot", ["level1", "dynamic"])
def test_hasim_run_through_the_real_policy_store(
    pilot: str, random_policy_files: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD_ON.format(pilot=pilot))
    code, _, err = _run_in_process(path, tmp_path / "out", capsys)
    assert code == 0, err
    _check_run(tmp_path / "out", pilot)
    dyn = get_pilot("dynamic")
    assert isinstance(dyn, DynamicLevelK)
    names = [type(p).__name__ for p in dyn.policies]
    assert names == ["Level0Policy", "LevelKPolicy", "LevelKPolicy"]
    with pytest.raises(PilotUnavailableError, match=r"not shipped yet \(no level-1 .* 5 nm"):
        get_pilot("level1", horizon_nm=5.0)


def _run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hasim.cli.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            'pilot = "level1"\n',
            'pilot = "level1"\npilot_base_level = 2\n',
            "aircraft[1].pilot_base_level: only a dynamic pilot has it",
        ),
        (
            'pilot = "level1"\n',
            'pilot = "dynamic"\npilot_horizon_nm = 8\n',
            "aircraft[1].pilot_horizon_nm: unknown horizon 8.0 nm",
        ),
    ],
)
def test_cli_bad_pilot_fields_exit_2(old: str, new: str, expected: str, tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD_ON.format(pilot="level0").replace(old, new))
    proc = _run_cli("run", str(path), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: {expected}"), proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(_shipped(), reason="the trained policies are shipped")
def test_cli_without_shipped_policies_says_so(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD_ON.format(pilot="level0"))
    proc = _run_cli("run", str(path), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: pilots: aircraft[1].pilot: trained policies are not shipped")
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not _shipped(), reason=NOT_SHIPPED)
@pytest.mark.parametrize("pilot", ["level1", "dynamic"])
def test_hasim_run_with_shipped_policies(pilot: str, tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD_ON.format(pilot=pilot))
    proc = _run_cli("run", str(path), "--out", str(tmp_path / "out"), "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = _check_run(tmp_path / "out", pilot)
    assert json.loads(proc.stdout) == summary
