"""The compiled dynamic level-k rule (hasim.pilots.dynamic_kernel) against the numpy one.

Both paths are flown in closed loop on the same encounters with stand-in level policies
whose actions are a deterministic but irregular function of the observation (so that
predictions differ between levels and the evidence step runs in every branch); every
decision's belief, belief target, evidence, level and action must be equal bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hasim.dynamics.state import UAS, AircraftState
from hasim.pilots.base import DecisionContext, PilotSet
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.observation import Observation, ObservationParams
from hasim.scenarios.encounters import EncounterParams, generate_encounters
from hasim.sim.engine import simulate
from hasim.sim.params import SimParams
from hasim.types import Int8Array
from hasim.units import NM
from test_dynamic import Logged

PARAMS = ObservationParams()


class Scrambled:
    """Stand-in level-k policy: an irregular function of the observation on a conflict."""

    def __init__(self, level: int) -> None:
        self.level = level
        self.name = f"scrambled{level}"
        self.obs_params = PARAMS

    def act_from_obs(self, obs: Observation, *, per_world: bool = False) -> Int8Array:
        key = (
            obs.intruder * 7
            + obs.prev_action.astype(np.int64) * (self.level + 2)
            + (obs.range_m // 3000.0).astype(np.int64)
            + self.level
        )
        out: Int8Array = np.where(obs.status == 1, key % 5, 1 + (self.level == 2)).astype(np.int8)
        return out

    def reset(self, state: AircraftState) -> None:
        """No memory."""

    def decide(self, c: DecisionContext) -> Int8Array:
        return self.act_from_obs(c.observation(self.obs_params))


class MemoryLog(Logged):
    """Records the dynamic pilot's memory and actions after every decision (``memory``)."""

    def __init__(self, inner: DynamicLevelK) -> None:
        super().__init__(inner)
        self.memory: list[tuple[Any, ...]] = []

    def reset(self, state: AircraftState) -> None:
        super().reset(state)
        self.memory.clear()

    def decide(self, c: DecisionContext) -> Int8Array:
        a = self.inner.decide(c)
        d = self.inner
        self.memory.append(
            (a, d.belief.copy(), d.belief_about.copy(), d.evidence.copy(), d.current_level.copy())
        )
        return a


def _fly(kernels: Any, seed: int, **kw: Any) -> tuple[list[tuple[Any, ...]], Any]:
    n = 24
    e = generate_encounters(
        n, np.random.default_rng(seed), EncounterParams(hmd_max_m=2 * NM), n_intruders=2
    )
    kind = e.state.kind.copy()
    kind[::3, 2] = UAS  # some intruders are UAS: no evidence from them
    state = e.state.replace(kind=kind)
    levels = [Scrambled(k) for k in range(4)]
    base = kw.pop("base", 1)
    dyn = MemoryLog(DynamicLevelK(base, levels, PARAMS, **kw))
    assign = np.tile(np.array([0, 1, 0]), (n, 1))
    res = simulate(
        state,
        e.plan,
        SimParams(duration_s=240.0, kernels=kernels),
        PilotSet((dyn, levels[2]), assign),
        np.random.default_rng(0),
    )
    return dyn.memory, res


@pytest.mark.parametrize(
    "kw",
    [
        {"variant": "belief"},
        {"variant": "belief", "base": 2},
        {"variant": "capped"},
        {"variant": "capped", "hold": True, "increment": 2.0},
        {"variant": "belief", "reply": "best", "hold": False, "increment": 0.3},
        {"variant": "belief", "prior": (0.2, 0.3, 0.5), "base": 2},
    ],
)
def test_compiled_rule_equals_numpy_bit_for_bit(kw: dict[str, Any]) -> None:
    ref, r_ref = _fly("numpy", 7, **dict(kw))
    got, r_got = _fly("compiled", 7, **dict(kw))
    assert len(ref) == len(got) == 48  # a decision every 5 s
    evidenced = switched = 0
    for x, y in zip(ref, got, strict=True):
        for a, b in zip(x, y, strict=True):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
        evidenced += int(x[3].sum())
        switched += int((x[4] != kw.get("base", 1)).sum())
    assert evidenced > 0 and switched > 0  # the evidence and the reply did run
    np.testing.assert_array_equal(r_ref.final_state.pos, r_got.final_state.pos)
