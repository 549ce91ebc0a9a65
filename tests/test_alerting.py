"""DO-365B alerting (hasim.saa.alerting, hasim.saa.daidalus_conf; issue 17 item 2).

* Every second of H1: hasim's alert level is DAIDALUS v2.0.4's (``Alert Level`` of
  ``DaidalusqAlerting-no_sum.csv``, from ``DO_365B_no_SUM.conf``): 0 until 111 s, 2
  (corrective) from 112 s, 3 (warning) from 142 s to 205 s, 0 from 206 s.
* The shipped presets are what the DAIDALUS configuration file says.
* M of N, early alerting time, persistence and the hysteresis restart on worked cases.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.io import UserError
from hasim.saa.alerting import (
    DO_365B_NO_SUM,
    DWC_NON_COOP,
    DWC_PHASE_II,
    AlertHysteresis,
    AlertingParams,
    alert_series,
    raw_alert_levels,
    raw_levels,
)
from hasim.saa.daidalus_conf import load_daidalus_conf, parse_daidalus_conf
from hasim.units import KT, NM
from test_daidalus_oracle import H1
from test_wellclear import csv_column


@pytest.fixture
def oracle(shared_dir: Path) -> Path:
    return shared_dir / "oracles" / "daidalus"


def test_h1_alert_level_every_second_is_daidalus(oracle: Path) -> None:
    h1 = H1(oracle)
    r, v = h1.relative()
    ours = alert_series(r[:, None], v[:, None], h1.t)[:, 0]
    gold = csv_column(oracle, "Alert Level").astype(np.int64)
    assert len(gold) == 230 and np.array_equal(ours, gold)
    t = h1.t
    assert set(ours[t < 112]) == {0} and set(ours[(t >= 112) & (t < 142)]) == {2}
    assert set(ours[(t >= 142) & (t < 206)]) == {3} and set(ours[t >= 206]) == {0}
    # without M of N (m = 1) the alert comes one second earlier, as the raw level does
    raw = alert_series(r[:, None], v[:, None], t, AlertingParams(m=1, n=1))[:, 0]
    assert np.flatnonzero(raw == 2)[0] == 111 and np.flatnonzero(raw == 3)[0] == 141


def test_presets_are_the_daidalus_configuration(oracle: Path) -> None:
    conf = oracle / "DO_365B_no_SUM.conf"
    assert load_daidalus_conf(conf) == DO_365B_NO_SUM
    assert load_daidalus_conf(conf, "DWC_Phase_II").alerter == DWC_PHASE_II
    assert load_daidalus_conf(conf, 3).alerter == DWC_NON_COOP


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("lookahead_time = 180.0 [s]", "lookahead_time = 180.0 [fortnight]"), "unknown unit"),
        (("alerting_m = 2", "alerting_m = two"), "alerting_m: not a number"),
        (("alerting_m = 2", "alerting_m = 9"), "need 1 <= m <= n"),
        (("lookahead_time = 180.0 [s]", "lookahead_time = nan [s]"), "not a finite number"),
        (("DWC_Phase_I_det_2_WCV_DTHR = 0.66 [nmi]", "DWC_Phase_I_det_2_WCV_DTHR = -1 [nmi]"),
         "DWC_Phase_I_alert_2: well clear"),
        (("gov.nasa.larcfm.ACCoRD.WCV_TAUMOD", "gov.nasa.larcfm.ACCoRD.CDCylinder"),
         "only WCV_TAUMOD"),
        (("hysteresis_time = 5.0 [s]", "hysteresis_time 5.0"), ":45: not a 'key = value"),
        (("persistence_time = 4.0 [s]\\n", ""), "missing key persistence_time"),
    ],
)  # fmt: skip
def test_bad_conf_lines_are_named(oracle: Path, edit: tuple[str, str], message: str) -> None:
    text = (oracle / "DO_365B_no_SUM.conf").read_text()
    old, new = edit[0].replace("\\n", "\n"), edit[1]
    assert old in text
    with pytest.raises(UserError, match=message) as info:
        parse_daidalus_conf(text.replace(old, new, 1), source="x.conf")
    assert "\n" not in str(info.value)
    with pytest.raises(UserError, match="unknown alerter 'X'"):
        parse_daidalus_conf(text, "X")


def test_m_of_n_persistence_and_restart() -> None:
    p = AlertingParams(m=2, n=4, hysteresis_time_s=5.0, persistence_time_s=4.0)
    h = AlertHysteresis(1, p)
    seq = [0, 2, 0, 0, 0, 2, 2, 3, 3, 0, 0, 0, 0, 0, 0]
    out = [int(h.update(np.array([r]), float(t))[0]) for t, r in enumerate(seq)]
    # a single 2 is not raised (1 of 4); two 2s raise it; 3 twice raises 3 (at 8 s); after
    # the raw level drops, 3 is kept while seen twice in the last 4 (9, 10 s), then by
    # persistence until 4 s after it was raised (11 s)
    assert out == [0, 0, 0, 0, 0, 0, 2, 2, 3, 3, 3, 3, 0, 0, 0]
    # ... and persistence keeps a level for 4 s after it was raised even when M of N drops
    h2 = AlertHysteresis(1, AlertingParams(m=1, n=1, persistence_time_s=4.0))
    out2 = [int(h2.update(np.array([r]), float(t))[0]) for t, r in enumerate([0, 3, 0, 0, 0, 0, 0])]
    assert out2 == [0, 3, 3, 3, 3, 0, 0]
    # a gap longer than the hysteresis time restarts the window with the current level
    # counted m times: raised at once
    h3 = AlertHysteresis(1, p)
    h3.update(np.array([0]), 0.0)
    assert int(h3.update(np.array([2]), 10.0)[0]) == 2


def test_early_alerting_time_holds_an_alert() -> None:
    """A head-on at 800 kt, 40 s from the volume (tau_mod = 35 s at the range r_in of
    test_worked_head_on): level 3 (alerting time 25 s, early 55 s) is not raised, but an
    alert already at 3 is held by the early time; level 2 (55 s) is."""
    w, d = 800.0 * KT, 0.66 * NM
    r_in = 0.5 * (35.0 * w + np.sqrt((35.0 * w) ** 2 + 4 * d * d))
    s = np.array([[-(r_in + 40.0 * w), 0.0, 0.0]])
    v = np.array([[w, 0.0, 0.0]])
    assert int(raw_alert_levels(s, v, DO_365B_NO_SUM)[0]) == 2  # within 55 s, not 25 s
    assert int(raw_alert_levels(s, v, DO_365B_NO_SUM, np.array([3]))[0]) == 3  # early: 55 s


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m_n=st.sampled_from([(1, 1), (2, 4), (3, 5), (2, 2)]),
    persistence_s=st.sampled_from([0.0, 2.0, 4.0]),
)
def test_compiled_alert_step_is_the_reference(
    seed: int, m_n: tuple[int, int], persistence_s: float
) -> None:
    """``AlertHysteresis.step_compiled`` against ``raw_levels`` + ``update`` + the
    ownships' ``np.maximum.at``, bit for bit: random intervals (empty, NaN, either
    side of the alerting and early times), pairs switching on and off, and instants
    with repeats, steps back, gaps of exactly and beyond the hysteresis time."""
    rng = np.random.default_rng(seed)
    p = AlertingParams(m=m_n[0], n=m_n[1], persistence_time_s=persistence_s)
    n_l, n_p, w_n, n_ac = len(p.alerter.levels), 40, 3, 6
    w, i = rng.integers(0, w_n, n_p), rng.integers(0, n_ac, n_p)
    ref, fast = AlertHysteresis(n_p, p), AlertHysteresis(n_p, p)
    last_ref = last_fast = np.full(n_p, -1, np.int64)
    t = 0.0
    for _ in range(60):
        t += float(rng.choice([1.0, 1.0, 1.0, 0.0, -1.0, 7.0, 2.5, 5.0]))
        t_in = rng.choice([0.0, 10.0, 30.0, 50.0, 60.0, 80.0, np.nan], size=(n_l, n_p))
        t_out = t_in + rng.choice([-5.0, 0.0, 5.0, 40.0], size=(n_l, n_p))
        iv = np.stack([t_in, t_out], axis=1)  # (L, 2, P)
        act = rng.random(n_p) < 0.85
        own = rng.random((w_n, n_ac)) < 0.7
        intervals = [(iv[k, 0], iv[k, 1]) for k in range(n_l)]
        raw = np.where(act, raw_levels(intervals, p, last_ref), 0)
        alert = np.where(act, ref.update(raw, t), 0)
        per_ref = np.where(own, 0, -1).astype(np.int64)
        np.maximum.at(per_ref, (w, i), np.where(act, alert, -1))
        per_fast = np.where(own, 0, -1).astype(np.int64)
        raw_f, alert_f = fast.step_compiled(iv, act, last_fast, t, w, i, per_fast)
        assert np.array_equal(raw_f, raw) and np.array_equal(alert_f, alert)
        assert np.array_equal(per_fast, per_ref)
        for name in ("queue", "last_alert"):
            assert np.array_equal(getattr(fast, name), getattr(ref, name))
        for name in ("last_time", "init_time"):
            assert np.array_equal(getattr(fast, name), getattr(ref, name), equal_nan=True)
        last_ref, last_fast = alert, alert_f
