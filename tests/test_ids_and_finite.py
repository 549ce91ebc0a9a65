"""Ids are data, not syntax; accepted inputs give finite outputs (issue 15, items 1, 3, 6).

* Hostile ids are refused at every entry (scenario TOML, BlueSky .scn, OpenSky CSV) with
  one line naming the field or line, and the .scn writer refuses them even from a config
  that skipped validation; ids of the whole grammar survive TOML -> .scn -> TOML.
* Property: every scenario the schema accepts (hypothesis draws them inside the limits
  of docs/scenarios.md) runs to a summary whose numbers are all finite, written as
  strict JSON.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hasim.io import UserError, json_text
from hasim.scenarios.bluesky_scn import export_scn, parse_scn
from hasim.scenarios.limits import ID_PATTERN, check_id
from hasim.scenarios.loader import ScenarioError, parse_scenario
from hasim.scenarios.tomlw import dumps
from hostile import GOOD

HOSTILE_IDS = [
    "",
    " ",
    "a b",
    "a,b",
    "m1\n00:00:00.00>DEL uas1",
    "x" * 33,
    "caf\u00e9",
    "<b>",
    '"q"',
    "a;b",
    "a\tb",
    "../x",
    "a.b",
    "a\x00b",
    "KLM#1",
    "\u0661\u0662",
    "a\u200bb",
]
GOOD_IDS = ["A", "a-b_9", "Z" * 32, "0", "-", "_x", "KLM102", "uas-7"]


def _with_id(ident: str) -> dict[str, Any]:
    doc = copy.deepcopy(GOOD)
    doc["aircraft"][0]["id"] = ident
    return doc


@pytest.mark.parametrize("ident", HOSTILE_IDS, ids=repr)
def test_hostile_id_is_refused_by_the_schema(ident: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_with_id(ident), "s.toml")
    msg = str(err.value)
    assert msg.startswith("s.toml: aircraft[0].id: ") and "\n" not in msg
    assert ident == "" or not ID_PATTERN.fullmatch(ident)


@pytest.mark.parametrize("ident", HOSTILE_IDS, ids=repr)
def test_hostile_id_is_refused_by_the_scn_reader(ident: str) -> None:
    if "\n" in ident or "," in ident or ident.strip() != ident or not ident:
        pytest.skip("splits the CRE line itself (its arguments are then wrong)")
    line = f"00:00:00.00>CRE {ident},A320,46.5,8.0,90,FL200,250\n"
    # refused as an id, or (whitespace inside) because it splits the line's arguments
    with pytest.raises(UserError, match=r"^a\.scn: line 1: CRE( acid: id | : needs acid)"):
        parse_scn(line, "a.scn")


@pytest.mark.parametrize("ident", HOSTILE_IDS[1:], ids=repr)
def test_hostile_callsign_is_refused_by_the_opensky_reader(ident: str, tmp_path: Path) -> None:
    from hasim.scenarios.statevectors import read_state_vectors

    cs = '"' + ident.replace('"', '""') + '"'
    if ident.strip() == "":
        pytest.skip("a blank callsign is a missing one (the id falls back to icao24)")
    p = tmp_path / "a.csv"
    p.write_text(
        "time,icao24,callsign,lat,lon,baroaltitude,velocity,heading,vertrate,onground\n"
        f"1533123640,342398,{cs},46.83,8.33,10363.2,246.7,323.9,0.0,False\n",
        encoding="utf-8",
    )
    # the line where the record ends (a quoted newline makes it line 3)
    with pytest.raises(UserError, match=r"a\.csv: line [23]: column callsign: id "):
        read_state_vectors(p)


@pytest.mark.parametrize("ident", [i for i in HOSTILE_IDS if i], ids=repr)
def test_the_scn_writer_refuses_an_unvalidated_id(ident: str) -> None:
    """A config built without validation (model_construct) cannot inject a command."""
    cfg = parse_scenario(GOOD, "s.toml")
    bad = cfg.aircraft[0].model_construct(**{**cfg.aircraft[0].__dict__, "id": ident})
    forged = cfg.model_construct(**{**cfg.__dict__, "aircraft": [bad, cfg.aircraft[1]]})
    with pytest.raises(UserError, match=r"aircraft\[0\]\.id: id .* \(refused in \.scn\)"):
        export_scn(forged)


@pytest.mark.parametrize("ident", GOOD_IDS)
def test_grammar_ids_round_trip_through_toml_and_scn(ident: str, tmp_path: Path) -> None:
    assert check_id(ident) == ident
    cfg = parse_scenario(_with_id(ident), "s.toml")
    text = export_scn(cfg)
    cre = [ln for ln in text.splitlines() if ">CRE " in ln]
    assert len(cre) == 2 and cre[0].split("CRE ", 1)[1].split(",")[0] == ident  # as written
    assert len(text.splitlines()) == 3 + 2 + 2  # header, CRE, ADDWPT: no line added
    parsed = parse_scn(text, "a.scn")
    # read as BlueSky reads it: upper case
    assert [a.ident for a in parsed.aircraft.values()] == [ident.upper(), "MANNED1"]
    again = parse_scenario(json.loads(json.dumps(cfg.model_dump(exclude_none=True))), "x")
    assert again.aircraft[0].id == ident
    import tomllib

    assert tomllib.loads(dumps(cfg.model_dump(exclude_none=True)))["aircraft"][0]["id"] == ident


# ------------------------------------------------------------------ finite outputs


def _finite(doc: Any, path: str = "") -> list[str]:
    """Paths of every non-finite float (NaN, inf) in a JSON-like document."""
    bad: list[str] = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            bad += _finite(v, f"{path}.{k}")
    elif isinstance(doc, list):
        for k, v in enumerate(doc):
            bad += _finite(v, f"{path}[{k}]")
    elif isinstance(doc, float) and not math.isfinite(doc):
        bad.append(path)
    return bad


_aircraft = st.fixed_dictionaries(
    {
        "kind": st.sampled_from(["manned", "uas"]),
        "x_nm": st.floats(-30, 30),
        "y_nm": st.floats(-30, 30),
        "alt_ft": st.floats(1000, 44000),
        "heading_deg": st.floats(-360, 360),
        "dx_nm": st.floats(-60, 60),
        "dy_nm": st.floats(-60, 60),
        "dalt_ft": st.floats(1000, 44000),
        "speed": st.floats(0, 1),
    }
)


@st.composite
def _scenario(draw: Any) -> dict[str, Any]:
    acs = draw(st.lists(_aircraft, min_size=1, max_size=4))
    out = []
    for k, a in enumerate(acs):
        target = {"x_nm": a["dx_nm"], "y_nm": a["dy_nm"], "alt_ft": a["dalt_ft"]}
        entry: dict[str, Any] = {
            "id": f"a{k}",
            "kind": a["kind"],
            "x_nm": a["x_nm"],
            "y_nm": a["y_nm"],
            "alt_ft": a["alt_ft"],
            "heading_deg": a["heading_deg"],
        }
        if a["kind"] == "manned":
            entry["speed_kt"] = 150.0 + 400.0 * a["speed"]
            entry["destination"] = target
            entry["pilot"] = draw(st.sampled_from(["level0", "level1", "dynamic"]))
        else:
            entry["speed_kt"] = 200.0 + 160.0 * a["speed"]
            entry["waypoints"] = [target]
        out.append(entry)
    return {
        "name": "prop",
        "sim": {"duration_s": draw(st.sampled_from([10.0, 40.0, 90.0])), "seed": 3},
        "separation": {
            "horizontal_nm": draw(st.floats(0.01, 50)),
            "vertical_ft": draw(st.floats(1000, 10000)),
        },
        "saa": {
            "resolver": draw(st.sampled_from(["fasano", "mujumdar", "mvp"])),
            "lookahead_s": draw(st.floats(1, 3600)),
            "zone_horizontal_nm": draw(st.floats(0.1, 50)),
            "zone_vertical_ft": draw(st.floats(50, 20000)),
            "equipped": draw(st.sampled_from(["uas", "all", "none"])),
        },
        "aircraft": out,
    }


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_scenario())
def test_every_accepted_scenario_gives_finite_outputs(doc: dict[str, Any]) -> None:
    from hasim.runner.rundir import summary_json

    try:
        cfg = parse_scenario(doc, "prop")
    except ScenarioError:
        return  # refused with a message: not an accepted input
    import numpy as np

    from hasim.scenarios.build import build_scenario
    from hasim.sim.engine import simulate

    built = build_scenario(cfg)
    result = simulate(built.state, built.plan, built.params, built.pilots,
                      np.random.default_rng(cfg.sim.seed))  # fmt: skip
    summary = result.summary(built.ids)
    assert _finite(summary) == []
    text = summary_json(summary)
    json.loads(text)  # strict JSON: no NaN or Infinity tokens
    assert "NaN" not in text and "Infinity" not in text
    assert json_text(summary)
    # and what run accepts, export-scn writes and import scn reads back
    scn = export_scn(cfg)
    assert [a.ident for a in parse_scn(scn, "x.scn").aircraft.values()] == [
        a.id.upper() for a in cfg.aircraft
    ]
