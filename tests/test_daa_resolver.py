"""The ``daa_bands`` resolver (issue 17 item 4): DO-365 direction guidance as a SAA logic.

Worked: a UAS 4 nm from a co-altitude head-on intruder (well inside DO-365's alerting
time) turns to the nearest clear direction of its bands, keeping speed and climb rate;
the turned velocity is clear of the corrective region, the next direction towards the
intruder is not; far away (no band) it keeps its velocity bit for bit. In a run (the
shipped head-on example with ``resolver = "daa_bands"``): no loss of DAA well clear,
the closest approach outside DTHR, a corrective alert raised, and less deviation than
SAA1. Selectable by name like the other resolvers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hasim.saa.alerting import DO_365B_NO_SUM
from hasim.saa.bands import DO_365B_BANDS
from hasim.saa.bands_regions import REGIONS, raw_bands
from hasim.saa.bands_resolution import piece_at
from hasim.saa.base import Resolver, SaaParams
from hasim.saa.daa_resolver import DaaBands
from hasim.saa.registry import get_resolver, resolver_from_params
from hasim.units import FT, NM
from test_daa_run import cli

EXAMPLE = Path(__file__).parents[1] / "src/hasim/scenarios/examples/head_on.toml"


def _region_of(v_own: np.ndarray, r: np.ndarray, v_int: np.ndarray, heading: float) -> str:
    rb = raw_bands("hdir", v_own, r[None], v_int[None], DO_365B_NO_SUM, DO_365B_BANDS)
    return REGIONS[rb.coloring[piece_at(rb.coloring, heading, True)][2]]


@pytest.mark.parametrize(("ahead_nm", "clear"), [(7.0, "NONE"), (4.0, "RECOVERY")])
def test_turns_to_the_nearest_clear_direction(ahead_nm: float, clear: str) -> None:
    """7 nm ahead (closing at 250 m/s: the corrective volume in 48 s, inside its 55 s
    alerting time): a MID band ahead, the command on its edge is NONE. 4 nm: every
    direction loses well clear; the command is the nearest RECOVERY direction."""
    v_own = np.array([0.0, 100.0, 1.5])  # north, climbing 1.5 m/s
    r = np.array([0.1 * NM, ahead_nm * NM, 0.0])  # a little to the right
    v_int = np.array([0.0, -150.0, 0.0])
    out = DaaBands().resolve(r[None], v_own[None], v_int[None], 1.0, np.array([100.0]))[0]
    assert np.hypot(out[0], out[1]) == pytest.approx(100.0) and out[2] == 1.5
    psi = float(np.arctan2(out[0], out[1]) % (2 * np.pi))
    assert _region_of(v_own, r, v_int, 0.0) in ("MID", "NEAR")  # straight on: a band
    assert _region_of(v_own, r, v_int, psi) == clear  # the command is its nearest edge
    assert psi > np.pi  # the intruder is to the right: the nearer clear side is the left
    inner = psi + np.radians(1.0)  # one step back towards the intruder's side
    assert _region_of(v_own, r, v_int, inner) in ("MID", "NEAR")


def test_keeps_its_velocity_without_a_corrective_conflict() -> None:
    res = DaaBands()
    v_own = np.array([[30.0, 100.0, -2.0], [0.0, 100.0, 0.0], [0.0, 100.0, 0.0]])
    r = np.array([
        [0.0, 40.0 * NM, 2000.0 * FT],  # far: no alert volume within its time
        [0.1 * NM, 7.0 * NM, 0.0],  # the corrective volume in 48 s (< 55 s)
        [0.1 * NM, 7.0 * NM, 600.0 * FT],  # the same 600 ft above: outside ZTHR 450 ft
    ])  # fmt: skip
    v_int = np.array([[0.0, -150.0, 0.0]] * 3)
    assert res.corrective(r, v_own, v_int).tolist() == [False, True, False]
    out = res.resolve(r, v_own, v_int, 1.0, np.ones(3))
    assert np.array_equal(out[[0, 2]], v_own[[0, 2]])  # bit for bit
    assert not np.array_equal(out[1], v_own[1])


def test_selectable_like_the_other_resolvers() -> None:
    r = get_resolver("DAA_bands")
    assert isinstance(r, Resolver) and isinstance(r, DaaBands) and r.name == "daa_bands"
    p = SaaParams(resolver="daa_bands")
    made = resolver_from_params(p)
    assert isinstance(made, DaaBands) and made.z_scale == pytest.approx(p.z_scale)
    with pytest.raises(ValueError, match="z_scale"):
        DaaBands(z_scale=0.0)


def test_head_on_run_keeps_daa_well_clear(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = EXAMPLE.read_text()
    summaries = {}
    for resolver in ("fasano", "daa_bands"):
        scen = tmp_path / f"{resolver}.toml"
        body = text.replace('resolver = "fasano"', f'resolver = "{resolver}"')
        scen.write_text(body + '\n[daa]\nalerting = "DO_365B_no_SUM"\n')
        out = tmp_path / resolver
        assert cli(["run", str(scen), "--out", str(out)], capsys)[0] == 0
        summaries[resolver] = json.loads((out / "summary.json").read_text())
    s = summaries["daa_bands"]
    (uas,) = s["daa"]["ownships"]
    assert uas["lowc_s"] == 0.0 and uas["max_alert"] >= 2  # alerted, kept well clear
    (pair,) = s["pairs"]
    assert pair["min_horizontal_nm"] >= 0.66  # outside DTHR at the closest approach
    assert s["mean_deviation_nm_uas"] < summaries["fasano"]["mean_deviation_nm_uas"]
    assert s["mean_vertical_deviation_ft_uas"] == 0.0  # it turns; it does not climb
