"""Bad-input corpus, part 1: hostile scenario files through every command that reads one
(issue 15, items 1, 2 and 6).

Each mutation of a valid scenario (:data:`GOOD`) goes through ``hasim run``,
``hasim export-scn`` and ``hasim sweep``; each must exit 2 with one line naming the
field (``sim.dt_s``, ``aircraft[0].id`` ...) and write nothing
(:func:`hostile.check_user_error`). Values are the physically meaningless ones a
fuzzer finds: zero, negative, 1e308, 1e-300, 5e-324, NaN, infinity, a string, a
bool, an integer beyond uint64, and the ranges of docs/scenarios.md ("Limits").
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from hasim.scenarios.tomlw import dumps
from hostile import GOOD, Case, check_user_error

HUGE, TINY, DENORMAL = 1e308, 1e-300, 5e-324
NAN, INF = float("nan"), float("inf")

# (field path, bad value, fragment of the message; default: the path)
MUTATIONS: list[tuple[str, Any, str | None]] = [
    ("sim.duration_s", 0.0, None),
    ("sim.duration_s", -60.0, None),
    ("sim.duration_s", 1e12, None),
    ("sim.duration_s", NAN, None),
    ("sim.duration_s", INF, None),
    ("sim.duration_s", "60", None),
    ("sim.duration_s", True, None),
    ("sim.dt_s", DENORMAL, None),
    ("sim.dt_s", 1e-9, None),
    ("sim.dt_s", 0.0, None),
    ("sim.dt_s", -1.0, None),
    ("sim.dt_s", 7.0, None),
    ("sim.decision_period_s", 1e9, None),
    ("sim.decision_period_s", 2.5, None),
    ("sim.seed", -1, None),
    ("sim.seed", 2**64, None),
    ("sim.seed", 1.5, None),
    ("sim.record_every_s", 0.5, None),
    ("sim.record_every_s", 1e300, None),
    ("sim.kernels", "gpu", None),
    ("separation.horizontal_nm", 0.0, None),
    ("separation.horizontal_nm", HUGE, None),
    ("separation.horizontal_nm", -5.0, None),
    ("separation.vertical_ft", HUGE, None),
    ("separation.vertical_ft", TINY, None),
    ("separation.nmac_horizontal_ft", HUGE, None),
    ("separation.nmac_horizontal_ft", TINY, None),
    ("separation.nmac_vertical_ft", 0.0, None),
    ("saa.lookahead_s", 0.0, None),
    ("saa.lookahead_s", HUGE, None),
    ("saa.lookahead_s", TINY, None),
    ("saa.zone_horizontal_nm", HUGE, None),
    ("saa.zone_horizontal_nm", TINY, None),
    ("saa.zone_horizontal_nm", 0.0, None),
    ("saa.zone_vertical_ft", TINY, None),
    ("saa.zone_vertical_ft", HUGE, None),
    ("saa.clear_margin", 1.0, None),
    ("saa.clear_margin", -0.1, None),
    ("saa.resolver", "tcas", None),
    ("saa.equipped", "some", None),
    ("dynamics.manned_tau_s", 0.0, None),
    ("dynamics.manned_tau_s", HUGE, None),
    ("dynamics.manned_tau_s", TINY, None),
    ("dynamics.uas_tau_s", HUGE, None),
    ("dynamics.manned_max_speed_kt", HUGE, None),
    ("dynamics.manned_min_speed_kt", TINY, None),
    ("dynamics.uas_max_speed_kt", HUGE, None),
    ("dynamics.uas_max_climb_fpm", HUGE, None),
    ("dynamics.uas_max_descent_fpm", TINY, None),
    ("dynamics.uas_capture_radius_nm", HUGE, None),
    ("dynamics.uas_capture_radius_nm", 0.0, None),
    ("dynamics.manned_max_pitch_deg", 91.0, None),
    ("box.ceiling_ft", HUGE, None),
    ("box.ceiling_ft", 500000.0, None),
    ("box.floor_ft", -100.0, None),
    ("box.width_km", HUGE, None),
    ("box.width_km", 0.0, None),
    ("box.length_km", TINY, None),
    ("frame.lat0_deg", 95.0, None),
    ("aircraft[0].x_nm", HUGE, None),
    ("aircraft[0].y_nm", -HUGE, None),
    ("aircraft[0].x_nm", NAN, None),
    ("aircraft[0].alt_ft", 400000.0, None),
    ("aircraft[0].alt_ft", -1.0, None),
    ("aircraft[0].speed_kt", HUGE, None),
    ("aircraft[1].speed_kt", 1e300, None),
    ("aircraft[1].speed_kt", 0.0, None),
    ("aircraft[0].heading_deg", 1000.0, None),
    ("aircraft[1].vertical_rate_fpm", HUGE, None),
    ("aircraft[1].vertical_rate_fpm", NAN, None),
    ("aircraft[0].id", "", None),
    ("aircraft[0].id", "a b", None),
    ("aircraft[0].id", "a,b", None),
    ("aircraft[0].id", "m1\n00:00:00.00>DEL uas1", None),
    ("aircraft[0].id", "x" * 100, None),
    ("aircraft[0].id", "ü", None),
    ("aircraft[0].id", "<script>", None),
    ("aircraft[0].id", 7, None),
    ("aircraft[1].destination.x_nm", HUGE, None),
    ("aircraft[1].destination.alt_ft", INF, None),
    ("aircraft[0].waypoints[0].y_nm", NAN, None),
    ("aircraft[0].waypoints[0].x_nm", -HUGE, None),
    ("aircraft[1].pilot", "level9", None),
    ("aircraft[1].pilot_horizon_nm", 6.0, None),
    ("aircraft[0].kind", "glider", None),
    ("aircraft", [], None),
    ("name", "", None),
]


def _set(doc: dict[str, Any], path: str, value: Any) -> None:
    node: Any = doc
    parts = path.replace("]", "").replace("[", ".").split(".")
    for part in parts[:-1]:
        node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
    last = parts[-1]
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value


def _scenario(path: str, value: Any) -> str:
    doc = copy.deepcopy(GOOD)
    if path.startswith("frame."):
        doc["frame"] = {"lat0_deg": 40.0, "lon0_deg": 8.0}
    if path.startswith("box.") and path != "box.ceiling_ft":
        doc["box"] = {"width_km": 600.0, "length_km": 300.0}
    if path == "box.ceiling_ft":  # an aircraft up there, so that only the ceiling is wrong
        doc["box"] = {}
    if path == "aircraft[0].alt_ft" and value > 45000:
        doc["box"] = {"ceiling_ft": 500000.0}
    _set(doc, path, value)
    return dumps(doc)


def _argv(command: str) -> tuple[str, ...]:
    if command == "run":
        return ("run", "s.toml", "--out", "out")
    if command == "export-scn":
        return ("export-scn", "s.toml", "--out", "out.scn")
    return ("sweep", "s.toml", "--out", "out", "--seeds", "0", "--n-jobs", "1")


def _expect(path: str, value: Any, fragment: str | None) -> str:
    if fragment is not None:
        return fragment
    if path == "aircraft[0].alt_ft" and isinstance(value, float) and value > 45000:
        return "box.ceiling_ft"
    return path


CASES = [
    Case(
        f"{command}-{path}={value!r}"[:90],
        _argv(command),
        _expect(path, value, frag),
        {"s.toml": _scenario(path, value)},
    )
    for command in ("run", "export-scn", "sweep")
    for path, value, frag in MUTATIONS
]

_DEEP = "a = " + "[" * 5000 + "]" * 5000 + "\n"
_DEEP_TABLES = "a = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n"
FILE_CASES = [
    Case(f"{command}-{name}", _argv(command), expect, {"s.toml": text})
    for command in ("run", "export-scn", "sweep")
    for name, text, expect in [
        ("deep_arrays", _DEEP, "s.toml"),
        ("deep_tables", _DEEP_TABLES, "s.toml"),
        ("binary", b"\x00\xff\xfe garbage \x89PNG", "s.toml"),
        ("latin1", "name = 'caf\xe9'\n".encode("latin-1"), "s.toml"),
        ("huge", "# " + "x" * (20 * 2**20) + "\n", "s.toml"),
        ("empty", "", "s.toml"),
        ("not_toml", "[sim\nduration_s = 60\n", "line 1"),
        ("array_root", "aircraft = 3\n[sim]\nduration_s = 60.0\n", "aircraft"),
    ]
]


@pytest.mark.parametrize("case", CASES + FILE_CASES, ids=lambda c: c.id)
def test_hostile_scenario_is_a_one_line_user_error(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    check_user_error(case, tmp_path, monkeypatch, capsys)


def test_the_template_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every case fails because of its one change: the template itself is accepted."""
    from hostile import run_case

    case = Case("good", _argv("run"), "", {"s.toml": dumps(GOOD)})
    code, root = run_case(case, tmp_path, monkeypatch)
    assert code == 0 and (root / "out" / "summary.json").is_file()
