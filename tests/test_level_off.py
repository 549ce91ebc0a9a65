"""The altitude capture (hasim.sim.level_off; issue 16 item 4): ``level_off_ft``.

A manned aircraft climbs or descends at its initial vertical rate and levels off at its
``level_off_ft`` within ``|vz| dt / 2`` (12.5 ft at 1500 ft/min, dt = 1 s), as
BlueSky's ALT does (benchmarks/bluesky_scn_semantics.py: EZY1 at 20000 ft, BAW9 and
DLH4 at 25000 ft at 600 s); without the field the level-0 pilot holds its pitch.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.scenarios import parse_scenario
from hasim.scenarios.build import build_scenario
from hasim.scenarios.loader import ScenarioError
from hasim.sim.engine import simulate
from hasim.units import FPM, FT


def scenario(
    alt_ft: float, rate_fpm: float, level_off_ft: float | None, duration_s: float = 600.0
) -> dict[str, Any]:
    ac: dict[str, Any] = {
        "id": "A",
        "kind": "manned",
        "x_nm": 0.0,
        "y_nm": 0.0,
        "alt_ft": alt_ft,
        "speed_kt": 250.0,
        "vertical_rate_fpm": rate_fpm,
        "destination": {"x_nm": 0.0, "y_nm": 200.0, "alt_ft": level_off_ft or alt_ft},
    }
    if level_off_ft is not None:
        ac["level_off_ft"] = level_off_ft
    return {"name": "lo", "sim": {"duration_s": duration_s}, "aircraft": [ac]}


def fly(data: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Altitude (m) and vertical speed (m/s) at the end of the run."""
    built = build_scenario(parse_scenario(data))
    res = simulate(built.state, built.plan, built.params, built.pilots, np.random.default_rng(0))
    return res.final_state.pos[0, :, 2], res.final_state.vel[0, :, 2]


def test_climb_at_the_rate_then_level_at_the_target() -> None:
    z60, vz60 = fly(scenario(18000.0, 1500.0, 20000.0, duration_s=60.0))
    assert vz60[0] == pytest.approx(1500.0 * FPM, rel=1e-12)  # still climbing at its rate
    assert z60[0] == pytest.approx((18000.0 + 1500.0) * FT, abs=1e-6)
    z, vz = fly(scenario(18000.0, 1500.0, 20000.0))
    assert abs(z[0] - 20000.0 * FT) <= 0.5 * 1500.0 * FPM * 1.0 + 0.01  # 12.5 ft
    assert abs(vz[0]) < 1e-6
    down, vdown = fly(scenario(30000.0, -1000.0, 25000.0))
    assert abs(down[0] - 25000.0 * FT) <= 0.5 * 1000.0 * FPM + 0.01 and abs(vdown[0]) < 1e-6
    held, vheld = fly(scenario(18000.0, 1500.0, None))  # no target: holds the pitch
    assert held[0] == pytest.approx((18000.0 + 15000.0) * FT, abs=1e-3)
    assert vheld[0] == pytest.approx(1500.0 * FPM, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    rate=st.floats(300.0, 4000.0),
    offset=st.floats(300.0, 8000.0),
    sign=st.sampled_from([-1.0, 1.0]),
)
def test_levels_within_half_a_step_of_climb(rate: float, offset: float, sign: float) -> None:
    """Whenever the target is farther than the pitch lag climbs (|vz| (tau + dt)); a
    nearer one is captured at once and overshot by at most |vz| tau - offset."""
    start = 20000.0
    lag_ft = rate / 60.0 * 10.0
    if offset < rate / 60.0 * 11.0:
        z, _ = fly(scenario(start, sign * rate, start + sign * offset, duration_s=300.0))
        assert sign * (z[0] / FT - start - sign * offset) <= max(1.01 * lag_ft - offset, 0.0) + 0.5
        return
    target = start + sign * offset
    duration = 60.0 * (offset / rate) + 200.0
    z, vz = fly(scenario(start, sign * rate, target, duration_s=round(duration)))
    assert abs(z[0] - target * FT) <= 0.5 * rate * FPM + 0.05
    assert abs(vz[0]) < 1e-3  # settled (tau 10 s; at least 200 s after the capture)


@pytest.mark.parametrize(
    ("change", "field", "problem"),
    [
        ({"kind": "uas", "waypoints": [{"x_nm": 0, "y_nm": 9, "alt_ft": 20000}]}, "level_off_ft",
         "a UAS flies to its waypoints"),
        ({"vertical_rate_fpm": -1500.0}, "level_off_ft", "is not where vertical_rate_fpm"),
        ({"level_off_ft": 70000.0}, "level_off_ft", "outside the altitude box"),
    ],
)  # fmt: skip
def test_bad_level_off_is_named(change: dict[str, Any], field: str, problem: str) -> None:
    data = scenario(18000.0, 1500.0, 20000.0)
    ac = data["aircraft"][0]
    if change.get("kind") == "uas":
        ac.pop("destination")
    ac.update(change)
    with pytest.raises(ScenarioError, match=field) as info:
        parse_scenario(data)
    assert problem in str(info.value) and "\n" not in str(info.value)
