"""Scenario files: schema, unit conversion, building, overrides, TOML writer (DESIGN 1, 8, 11)."""

from __future__ import annotations

import copy
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hasim.dynamics.state import MANNED, UAS
from hasim.geometry.cpa import cpa
from hasim.scenarios import (
    ScenarioError,
    apply_overrides,
    dumps,
    example_names,
    example_path,
    load_scenario,
    parse_scenario,
    resolved_config_toml,
)
from hasim.scenarios import schema as sch
from hasim.scenarios.build import build_batch, build_scenario, sim_params
from hasim.sim.params import SimParams
from hasim.units import FPM, FT, KT, NM

DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
EXAMPLES = ("climbing", "crossing", "head_on", "overtaking")


def scenario(*aircraft: dict[str, Any], **tables: Any) -> dict[str, Any]:
    """A scenario dict with a [sim] table and the given aircraft."""
    d: dict[str, Any] = {"name": "t", "sim": {"duration_s": 100.0}, "aircraft": list(aircraft)}
    d.update(tables)
    return d


def uas(**kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {"id": "u", "kind": "uas", "x_nm": 0.0, "y_nm": 0.0, "alt_ft": 20000.0}
    d["waypoints"] = [{"x_nm": 10.0, "y_nm": 0.0, "alt_ft": 20000.0}]
    d.update(kw)
    return d


def manned(**kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {"id": "m", "kind": "manned", "x_nm": 10.0, "y_nm": 0.0}
    d |= {"alt_ft": 20000.0, "speed_kt": 300.0}
    d["destination"] = {"x_nm": -10.0, "y_nm": 0.0, "alt_ft": 20000.0}
    d.update(kw)
    return d


def test_examples_are_shipped() -> None:
    assert example_names() == EXAMPLES


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_loads_and_builds(name: str) -> None:
    cfg = load_scenario(example_path(name))
    assert cfg.name == name
    assert cfg.saa.resolver == "fasano" and cfg.sim.record_every_s == 1.0
    built = build_scenario(cfg)
    built.state.validate()
    assert built.state.pos.shape == (1, 2, 3)
    assert built.ids == ("uas1", "manned1")
    assert built.state.kind.tolist() == [[UAS, MANNED]]
    assert built.state.level.tolist() == [[-1, 0]]
    assert built.pilots.assignment.tolist() == [[-1, 0]]
    assert [p.name for p in built.pilots.policies] == ["level0"]
    assert built.state.active.all()


def test_units_are_converted() -> None:
    cfg = parse_scenario(scenario(uas(x_nm=10.0, y_nm=-2.5, alt_ft=20000.0), manned()))
    s = build_scenario(cfg).state
    assert s.pos[0, 0].tolist() == [18520.0, -4630.0, 6096.0]
    assert round(float(s.speed[0, 0]), 3) == 174.911  # 340 kt, the UAS default
    assert s.speed[0, 1] == pytest.approx(154.333333333333, rel=1e-14)  # 300 kt
    p = build_scenario(cfg).params
    got = (p.los_h_m, p.los_v_m, p.nmac_h_m, p.nmac_v_m)
    assert got == pytest.approx((9260.0, 304.8, 152.4, 30.48), rel=1e-15)
    assert p.saa.r_h_m == pytest.approx(12038.0) and p.saa.r_v_m == pytest.approx(548.64)
    assert p.dynamics.ceiling_m == pytest.approx(13716.0)


def test_schema_defaults_match_engine_defaults() -> None:
    """A config that states nothing gives the engine's own defaults (one source of truth)."""
    cfg = parse_scenario(scenario(uas()))
    assert sim_params(cfg) == SimParams(duration_s=100.0)


@pytest.mark.parametrize(("dx", "dy"), [(3.0, 4.0), (-5.0, 0.5), (0.0, -7.0), (-2.0, -2.0)])
def test_default_heading_points_to_target(dx: float, dy: float) -> None:
    wp = [{"x_nm": 1.0 + dx, "y_nm": 2.0 + dy, "alt_ft": 20000.0}]
    dest = {"x_nm": 1.0 + dx, "y_nm": 2.0 + dy, "alt_ft": 9000.0}
    a = uas(x_nm=1.0, y_nm=2.0, waypoints=wp)
    b = manned(x_nm=1.0, y_nm=2.0, destination=dest, vertical_rate_fpm=-500.0)
    s = build_scenario(parse_scenario(scenario(a, b))).state
    for k in range(2):
        assert float(s.psi[0, k]) == pytest.approx(math.atan2(dx, dy), abs=1e-12)
        v = s.vel[0, k, :2]
        cross = v[0] * dy - v[1] * dx
        assert abs(cross) < 1e-9 * np.linalg.norm(v) and v @ [dx, dy] > 0
    assert s.psi_cmd[0, 1] == s.psi[0, 1] and np.array_equal(s.vel_cmd, s.vel)


def test_explicit_heading() -> None:
    s = build_scenario(parse_scenario(scenario(uas(), manned(heading_deg=270.0)))).state
    assert float(s.psi[0, 1]) == pytest.approx(-math.pi / 2, abs=1e-15)
    np.testing.assert_allclose(s.vel[0, 1], [-300 * KT, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("vs_fpm", [2000.0, -1500.0, 1968.0])
def test_vertical_rate_sets_pitch(vs_fpm: float) -> None:
    cfg = parse_scenario(
        scenario(uas(vertical_rate_fpm=vs_fpm / 2), manned(vertical_rate_fpm=vs_fpm))
    )
    s = build_scenario(cfg).state
    for k, (vs, v) in enumerate([(vs_fpm / 2 * FPM, 340 * KT), (vs_fpm * FPM, 300 * KT)]):
        assert float(s.theta[0, k]) == pytest.approx(math.asin(vs / v), abs=1e-14)
        assert float(s.vel[0, k, 2]) == pytest.approx(vs, rel=1e-13)
        assert float(np.linalg.norm(s.vel[0, k])) == pytest.approx(v, rel=1e-14)
    assert s.theta_cmd[0, 1] == s.theta[0, 1]


def test_latlon_positions() -> None:
    from hasim.geometry.frames import latlon_to_local

    frame = {"lat0_deg": 39.5, "lon0_deg": -105.0}
    a = uas(x_nm=None, y_nm=None, lat_deg=40.0, lon_deg=-105.0)
    a = {k: v for k, v in a.items() if v is not None}
    a["waypoints"] = [{"lat_deg": 39.5, "lon_deg": -104.0, "alt_ft": 20000.0}]
    s_built = build_scenario(parse_scenario(scenario(a, manned(), frame=frame)))
    pos = s_built.state.pos[0, 0]
    assert pos[0] == pytest.approx(0.0, abs=1e-6)
    assert pos[1] == pytest.approx(6371008.8 * math.radians(0.5), rel=1e-12)  # due north
    x, y = latlon_to_local(39.5, -104.0, 39.5, -105.0)
    np.testing.assert_allclose(s_built.plan.waypoints[0, 0, 0], [float(x), float(y), 6096.0])
    assert float(s_built.state.psi[0, 0]) == pytest.approx(math.atan2(x - pos[0], y - pos[1]))
    with pytest.raises(ScenarioError, match=r"aircraft\[0\]\.lat_deg.*\[frame\]"):
        parse_scenario(scenario(a, manned()))
    box = {"width_km": 50.0, "length_km": 50.0}  # 0.5 deg north is 55.6 km: outside
    with pytest.raises(ScenarioError, match=r"aircraft\[0\]\.lat_deg: start is outside the box"):
        build_scenario(parse_scenario(scenario(a, manned(), frame=frame, box=box)))


def test_plan_and_padding_of_batch() -> None:
    wps = [
        {"x_nm": 5.0, "y_nm": 0.0, "alt_ft": 20000.0},
        {"x_nm": 9.0, "y_nm": 3.0, "alt_ft": 21000.0},
    ]
    two = parse_scenario(scenario(uas(waypoints=wps), manned()))
    three = parse_scenario(
        scenario(uas(), manned(), manned(id="m2", y_nm=4.0), sim={"duration_s": 100.0, "seed": 7})
    )
    b = build_batch([two, three])
    s, plan = b.state, b.plan
    assert s.pos.shape == (2, 3, 3) and plan.waypoints.shape == (2, 3, 2, 3)
    assert s.active.tolist() == [[True, True, False], [True, True, True]]
    assert b.world_ids == (("u", "m", "_pad2"), ("u", "m", "m2")) and b.ids == b.world_ids[0]
    assert b.pilots.assignment.tolist() == [[-1, 0, -1], [-1, 0, 0]]
    assert s.level.tolist() == [[-1, 0, -1], [-1, 0, 0]]
    assert plan.n_waypoints.tolist() == [[2, 1, 1], [1, 1, 1]]
    np.testing.assert_array_equal(plan.waypoints[0, 0, 1], [9 * NM, 3 * NM, 21000 * FT])
    np.testing.assert_array_equal(plan.waypoints[0, 1, 1], plan.waypoints[0, 1, 0])  # repeated
    np.testing.assert_array_equal(plan.start, s.pos)
    single = build_scenario(three)
    np.testing.assert_array_equal(s.vel[1], single.state.vel[0])
    assert s.pos[0, 2].tolist() == [0.0, 0.0, 0.0] and s.speed[0, 2] == 0.0
    other = parse_scenario(scenario(uas(), separation={"horizontal_nm": 3.0}))
    with pytest.raises(ScenarioError, match=r"batch\[1\].*differ"):
        build_batch([two, other])


def test_batch_simulates_like_single_worlds() -> None:
    """Padding is inert: each world of a batch evolves as the same scenario run alone."""
    from hasim.sim.engine import simulate

    far = manned(
        id="m2", x_nm=60.0, y_nm=60.0, destination={"x_nm": 90.0, "y_nm": 90.0, "alt_ft": 9e3}
    )
    crossing = load_scenario(example_path("crossing")).model_dump(exclude_none=True)
    three = parse_scenario({**crossing, "aircraft": [*crossing["aircraft"], far]})
    two = [load_scenario(example_path(name)) for name in ("crossing", "climbing")]
    # 120 s: the UAS is resolving (from t = 10 s and 31 s), before the CPAs (180 s).
    cfgs = [apply_overrides(c, {"sim.duration_s": 120.0}) for c in (*two, three)]
    batch = build_batch(cfgs)
    assert batch.state.n_aircraft == 3
    res = simulate(batch.state, batch.plan, batch.params, batch.pilots, np.random.default_rng(0))
    fin = res.final_state
    assert not fin.active[:2, 2].any() and np.isfinite(fin.pos).all()
    for w, cfg in enumerate(cfgs):
        one = build_scenario(cfg)
        alone = simulate(one.state, one.plan, one.params, one.pilots, np.random.default_rng(0))
        n = one.state.n_aircraft
        np.testing.assert_allclose(fin.pos[w, :n], alone.final_state.pos[0], rtol=0, atol=1e-6)
        np.testing.assert_array_equal(fin.active[w, :n], alone.final_state.active[0])
        assert (
            res.summary(batch.world_ids[w][:n], world=w)["pairs"][0]
            == alone.summary(one.ids)["pairs"][0]
        )


def test_overrides() -> None:
    cfg = load_scenario(example_path("head_on"))
    new = apply_overrides(
        cfg,
        {"saa.resolver": "mujumdar", "separation.horizontal_nm": 3, "aircraft[1].speed_kt": 250},
    )
    assert new.saa.resolver == "mujumdar" and cfg.saa.resolver == "fasano"
    assert build_scenario(new).params.los_h_m == pytest.approx(3 * NM)
    assert new.aircraft[1].speed_kt == 250.0 and new.aircraft[0] == cfg.aircraft[0]
    assert apply_overrides(cfg, {"aircraft.0.alt_ft": 21000}).aircraft[0].alt_ft == 21000.0
    framed = apply_overrides(cfg, {"frame.lat0_deg": 40.0, "frame.lon0_deg": -105.0})
    assert framed.frame is not None and framed.frame.lat0_deg == 40.0
    assert apply_overrides(cfg, {}) == cfg
    for bad, where in [
        ({"saa.resolverr": "x"}, "saa.resolverr: unknown field"),
        ({"nope.x": 1}, "nope.x: unknown field"),
        ({"aircraft[9].speed_kt": 300}, r"aircraft\[9\]\.speed_kt: no list entry"),
        ({"saa.resolver": "nope"}, "saa.resolver: unknown resolver 'nope'"),
        ({"aircraft[1].speed_kt": 900}, r"aircraft\[1\]\.speed_kt: 900.0 kt is outside"),
    ]:
        with pytest.raises(ScenarioError, match=where):
            apply_overrides(cfg, bad)


@pytest.mark.parametrize("name", EXAMPLES)
def test_toml_round_trip_of_examples(name: str, tmp_path: Path) -> None:
    cfg = load_scenario(example_path(name))
    d = cfg.model_dump(exclude_none=True)
    assert tomllib.loads(dumps(d)) == d
    text = resolved_config_toml(cfg)
    (tmp_path / "c.toml").write_text(text)
    again = load_scenario(tmp_path / "c.toml")
    assert again == cfg
    for field in ("lookahead_s", "uas_capture_radius_nm", "nmac_vertical_ft", "pilot", "dt_s"):
        assert re.search(rf"^{field} = ", text, re.M), field


_keys = st.text(min_size=1, max_size=8)
_scalars = (
    st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats(allow_nan=False)
    | st.text(max_size=12)
)
_inline = st.recursive(
    _scalars,
    lambda c: st.lists(c, max_size=3) | st.dictionaries(_keys, c, max_size=3),
    max_leaves=8,
)
_table = st.dictionaries(_keys, _inline, max_size=4)


@given(
    st.dictionaries(_keys, _scalars, max_size=3),
    st.dictionaries(_keys, _table, max_size=3),
    st.dictionaries(_keys, st.lists(_table, min_size=1, max_size=3), max_size=2),
)
def test_toml_writer_round_trips(
    top: dict[str, Any], tables: dict[str, Any], arrays: dict[str, Any]
) -> None:
    d = {**top, **tables, **arrays}
    assert tomllib.loads(dumps(d)) == d


def test_toml_writer_details() -> None:
    text = dumps({"a": 0.1 + 0.2, "s": 'q"\\\n\x01é', "t": {"w": [{"x": 1e-300}]}, "n": None})
    assert "a = 0.30000000000000004" in text and "n =" not in text
    assert "w = [{ x = 1e-300 }]" in text
    assert tomllib.loads(text) == {
        "a": 0.30000000000000004,
        "s": 'q"\\\n\x01é',
        "t": {"w": [{"x": 1e-300}]},
    }
    with pytest.raises(TypeError):
        dumps({"a": [1, None]})


def _relative_motion(name: str) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    cfg = load_scenario(example_path(name))
    s = build_scenario(cfg).state
    r = s.pos[0, 1] - s.pos[0, 0]
    v = s.vel[0, 1] - s.vel[0, 0]
    return (
        r,
        v,
        cfg.sim.duration_s,
        cfg.separation.horizontal_nm * NM,
        cfg.separation.vertical_ft * FT,
    )


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_are_conflicts_without_saa(name: str) -> None:
    """Flying their initial velocities, the pair loses separation (here: an NMAC) and has
    passed, separated and diverging, when the run ends."""
    r, v, duration, los_h, los_v = _relative_motion(name)
    t, d = cpa(r, v)
    m = r + v * float(t)
    assert 60.0 < float(t) < duration / 1.3
    assert math.hypot(m[0], m[1]) < 500 * FT and abs(m[2]) < 100 * FT  # NMAC at CPA
    end = r + v * duration
    assert math.hypot(end[0], end[1]) > los_h and float(end @ v) > 0
    assert float(d) < min(los_h, los_v)


def test_docs_list_every_field_and_example_is_resolved() -> None:
    text = DOCS.read_text()
    models = [
        sch.ScenarioConfig,
        sch.SimConfig,
        sch.SeparationConfig,
        sch.SaaConfig,
        sch.DynamicsConfig,
        sch.BoxConfig,
        sch.FrameConfig,
        sch.AircraftConfig,
        sch.PointConfig,
    ]
    for model in models:
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name} has no description"
            assert f"`{name}`" in text or name in (
                "sim",
                "separation",
                "saa",
                "dynamics",
                "box",
                "frame",
                "aircraft",
            ), name
    block = re.search(r"## Complete example.*?```toml\n(.*?)```", text, re.S)
    assert block is not None
    cfg = load_scenario(example_path("head_on"))
    assert tomllib.loads(block.group(1)) == cfg.model_dump(exclude_none=True)


def test_bad_values_are_named() -> None:
    """In-process checks of cross-field rules (the CLI path is in test_bad_input.py)."""
    base = scenario(uas(), manned())
    cases: list[tuple[str, Any, str]] = [
        (
            "aircraft.1.waypoints",
            [{"x_nm": 1.0, "y_nm": 1.0, "alt_ft": 1.0}],
            r"aircraft\[1\]\.waypoints: manned",
        ),
        ("aircraft.0.pilot", "level0", r"aircraft\[0\]\.pilot: a UAS has no pilot"),
        ("aircraft.1.pilot", "level7", r"aircraft\[1\]\.pilot: unknown pilot 'level7'"),
        ("aircraft.0.waypoints", [], r"aircraft\[0\]\.waypoints: missing"),
        (
            "aircraft.0.speed_kt",
            150.0,
            r"aircraft\[0\]\.speed_kt: 150.0 kt is outside the uas speed",
        ),
        ("aircraft.0.vertical_rate_fpm", 3500.0, r"aircraft\[0\]\.vertical_rate_fpm: .*UAS limits"),
        (
            "aircraft.1.vertical_rate_fpm",
            6000.0,
            r"aircraft\[1\]\.vertical_rate_fpm: .*pitch of 11.39",
        ),
        ("aircraft.1.destination.alt_ft", 46000.0, r"aircraft\[1\]\.destination\.alt_ft: 46000"),
        (
            "aircraft.1.destination",
            {"x_nm": 10.0, "y_nm": 0.0, "alt_ft": 3.0},
            r"aircraft\[1\]\.heading_deg: missing",
        ),
        ("aircraft.1.heading_deg", 400.0, r"aircraft\[1\]\.heading_deg: Input should be less"),
        ("sim.dt_s", 10.0, r"sim\.dt_s: 10.0 s is longer than decision_period_s"),
        ("sim.decision_period_s", 2.5, r"sim\.decision_period_s: 2.5 s is not a whole multiple"),
        ("sim.seed", -1, r"sim\.seed: Input should be greater than or equal to 0"),
        ("sim.seed", True, r"sim\.seed: Input should be a valid integer"),
        ("separation.nmac_horizontal_ft", 40000.0, r"separation\.nmac_horizontal_ft: .*wider"),
        ("box.floor_ft", 45000.0, r"box\.floor_ft: 45000.0 ft is not below"),
        ("box.width_km", 10.0, r"aircraft\[1\]\.x_nm: start \(10.0, 0.0\) nm is outside the box"),
        ("dynamics.uas_min_speed_kt", 400.0, r"dynamics\.uas_min_speed_kt: 400.0 kt is above"),
        ("aircraft.1.id", " ", r"aircraft\[1\]\.id: id ' ' is not 1-32 characters"),
        ("aircraft.1.kind", "glider", r"aircraft\[1\]\.kind: Input should be 'manned' or 'uas'"),
    ]
    for path, value, pattern in cases:
        d = copy.deepcopy(base)
        *head, last = path.split(".")
        node: Any = d
        for part in head:
            node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
        node[last] = value
        with pytest.raises(ScenarioError, match=pattern) as info:
            parse_scenario(d, "f.toml")
        assert "\n" not in str(info.value) and str(info.value).startswith("f.toml: ")
    half = uas()
    del half["y_nm"]
    with pytest.raises(ScenarioError, match=r"aircraft\[0\]\.y_nm: missing: x_nm is given"):
        parse_scenario(scenario(half))
    with pytest.raises(ScenarioError, match=r"aircraft\[0\]\.x_nm: give exactly one position"):
        parse_scenario(scenario(uas(lat_deg=1.0, lon_deg=1.0)))
