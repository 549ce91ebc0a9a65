"""The step loop's fused tail (hasim.sim.tail_kernel) equals the step-by-step path.

One crowded world of manned aircraft and UAS in a small box: UAS that reach their
waypoints and their last one, manned aircraft that pass their destination's plane,
aircraft that leave the box or the altitude limits, inactive slots and SAA latches.
Every state of 400 steps is compared bit for bit with the compiled path that runs the
five kernels and the numpy between them (``Stepper._tail`` None), and the final state
and metrics (altitude clips, UAS arrival times: the compiled metrics step
``metrics_kernel.fold_step``) with the numpy reference path's.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import make_plan, make_state
from hasim.dynamics.state import MANNED, UAS, AircraftState
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.saa.base import SaaParams
from hasim.sim.params import BoxParams, SimParams
from hasim.sim.stepper import Stepper
from hasim.units import FT, KT, NM

pytest.importorskip("numba")


def _world(seed: int, n: int = 120) -> tuple[AircraftState, object]:
    rng = np.random.default_rng(seed)
    pos = np.stack(
        [rng.uniform(-40e3, 40e3, n), rng.uniform(-40e3, 40e3, n),
         rng.uniform(2000, 20000, n) * FT], -1,
    )  # fmt: skip
    pos[:8, 2] = rng.uniform(300, 600, 8) * FT  # near the floor, descending: clipped
    kind = np.where(rng.random(n) < 0.35, UAS, MANNED).astype(np.int8)
    spd = np.where(kind == UAS, rng.uniform(40, 80, n) * KT, rng.uniform(120, 300, n) * KT)
    psi = rng.uniform(-math.pi, math.pi, n)
    theta = np.where(np.arange(n) < 8, -0.15, 0.0)
    state = make_state(pos, spd, psi, theta, kind=kind)
    state = state.replace(active=rng.random((1, n)) > 0.1, theta_cmd=state.theta.copy())
    wps = []
    for a in range(n):
        ahead = state.pos[0, a] + state.vel[0, a] * rng.uniform(20, 200)
        if kind[a] == UAS:  # two or three close waypoints: reached and sequenced
            turn = ahead + rng.normal(0, 3000, 3)
            wps.append([list(ahead), list(turn)] + ([list(turn + 2000)] if a % 2 else []))
        else:  # a destination some aircraft pass within the run
            wps.append([list(ahead)])
    return state, make_plan(state, wps)


@pytest.mark.parametrize(("seed", "equipped"), [(1, "all"), (2, "uas"), (3, "none")])
def test_fused_tail_equals_the_step_by_step_path(seed: int, equipped: str) -> None:
    state, plan = _world(seed)
    saa = SaaParams(resolver="mvp", lookahead_s=120.0, r_h_m=2 * NM, r_v_m=1000 * FT)
    box = BoxParams(x_min_m=-45e3, x_max_m=45e3, y_min_m=-45e3, y_max_m=45e3)
    params = SimParams(
        duration_s=400.0, saa=saa, saa_equipped=equipped, box=box, kernels="compiled"
    )  # type: ignore[arg-type]
    pilots = PilotSet((Level0(),), np.zeros((1, state.n_aircraft), np.int64))
    fused = Stepper(state, plan, params, pilots, np.random.default_rng(0))
    split = Stepper(state, plan, params, pilots, np.random.default_rng(0))
    assert fused._tail is not None
    split._tail = None
    start_active = int(state.active.sum())
    for _ in range(400):
        fused.step()
        split.step()
        for f in dataclasses.fields(AircraftState):
            a, b = getattr(fused.state, f.name), getattr(split.state, f.name)
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f.name
        assert fused._latched.tobytes() == split._latched.tobytes()
    ref = Stepper(
        state, plan, dataclasses.replace(params, kernels="numpy"), pilots,
        np.random.default_rng(0),
    )  # fmt: skip
    for _ in range(400):
        ref.step()
    for f in dataclasses.fields(AircraftState):
        a, b = getattr(fused.state, f.name), getattr(ref.state, f.name)
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f.name
    for name in ("los_events", "nmac_events", "time_in_los", "clips", "uas_time", "flown"):
        for other in (split, ref):
            a, b = getattr(fused.metrics, name), getattr(other.metrics, name)
            assert np.array_equal(a, b, equal_nan=True), name
    assert np.isfinite(fused.metrics.uas_time).sum() >= 3  # UAS arrived
    # the run exercised what the tail decides: sequencing, retirements, clips
    assert (fused.state.wp_index > 0).sum() >= 5
    assert int(fused.state.active.sum()) <= start_active - 10
    assert fused.metrics.clips.sum() > 0


def test_the_state_stays_canonical_and_the_tail_agrees_in_an_airspace_run() -> None:
    """fly_and_retire hands the state's arrays to the kernel unconverted, so the step
    loop must keep its state C-contiguous in the kernel dtypes: checked after every
    step of an airspace run with the trained dynamic pilots (their decisions replace the
    commands and levels), UAS, SAA1 and the DO-365 monitor (which sets the alert
    levels); the same run step by step gives the same bytes."""
    from hasim.scenarios.build import build_scenario
    from hasim.studies.airspace.run import expand, parse_airspace_run, trained_pilots_available

    if not trained_pilots_available():
        pytest.skip("the trained policies are not shipped")
    cfg = parse_airspace_run(
        {"mode": "shared", "resolver": "fasano", "duration_s": 120.0, "kernels": "compiled",
         "daa": {"alerting": "DO_365B_no_SUM"}}
    )  # fmt: skip
    scenario = expand(cfg, 3).scenario
    # two builds: the dynamic pilots keep their beliefs, one policy object per run
    runs = [build_scenario(scenario) for _ in range(2)]
    fused, split = (
        Stepper(b.state, b.plan, b.params, b.pilots, np.random.default_rng(1)) for b in runs
    )
    assert fused._tail is not None and fused.daa is not None
    split._tail = None
    assert fused.state.is_canonical()
    for _ in range(120):
        fused.step()
        split.step()
        assert fused.state.is_canonical()
        for f in dataclasses.fields(AircraftState):
            a, b = getattr(fused.state, f.name), getattr(split.state, f.name)
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f.name
    assert fused.state.alert is not None and (fused.state.level > 0).any()


def test_canonical_converts_only_what_needs_it() -> None:
    state, _ = _world(4, n=12)
    assert state.is_canonical() and state.canonical() is state
    odd = state.replace(pos=np.asfortranarray(state.pos), wp_index=state.wp_index.astype(np.int32))
    assert not odd.is_canonical()
    fixed = odd.canonical()
    assert fixed.is_canonical() and fixed.speed is state.speed
    assert fixed.pos.tobytes() == state.pos.tobytes() and fixed.wp_index.dtype == np.int64
