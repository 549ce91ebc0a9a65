"""hasim.env: the PettingZoo and Gymnasium environments (issue 16 item 1; docs/env.md).

* both API checkers pass, with their warnings turned into errors;
* the same seed gives the same observations and rewards, bit for bit;
* a worked reward case (paper eq 11 with the default weights 1000/100/10/1);
* an episode is the run ``hasim run`` makes of the same file when the agents play what
  the file's pilots would (trajectories at every step and the summary, bit for bit),
  the responsibility study's run for ``"airspace"``, and the level-k training's
  recorded transitions for the single-agent encounter.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from hasim.env import GYM_ID, EnvConfig, EnvCore, parallel_env, single_agent_env
from hasim.pilots.actions import LEFT, N_ACTIONS, RIGHT, STRAIGHT
from hasim.pilots.registry import get_pilot, level_policy_for
from hasim.pilots.training.env import ExploringRecorder, encounter_batch, run_episodes
from hasim.pilots.training.reward import RewardWeights
from hasim.runner.rundir import run_scenario
from hasim.scenarios.encounters import EncounterParams
from hasim.studies.airspace.run import AirspaceRunConfig, expand

MIXED = """
name = "env_mixed"
description = "four pilots and a UAS converging on the origin"

[sim]
duration_s = 300.0
seed = 5

[saa]
resolver = "fasano"

[[aircraft]]
id = "uas1"
kind = "uas"
x_nm = 0.0
y_nm = -17.0
alt_ft = 20000.0
speed_kt = 340.0
waypoints = [{ x_nm = 0.0, y_nm = 40.0, alt_ft = 20000.0 }]

[[aircraft]]
id = "M1"
kind = "manned"
x_nm = 15.0
y_nm = 0.0
alt_ft = 20000.0
speed_kt = 300.0
destination = { x_nm = -40.0, y_nm = 0.0, alt_ft = 20000.0 }
pilot = "level1"

[[aircraft]]
id = "M2"
kind = "manned"
x_nm = -15.0
y_nm = 0.5
alt_ft = 20300.0
speed_kt = 280.0
destination = { x_nm = 40.0, y_nm = 0.0, alt_ft = 20000.0 }
pilot = "level2"

[[aircraft]]
id = "M3"
kind = "manned"
x_nm = 0.0
y_nm = 16.0
alt_ft = 20000.0
speed_kt = 310.0
destination = { x_nm = 0.0, y_nm = -40.0, alt_ft = 20000.0 }
pilot = "dynamic"
pilot_base_level = 2

[[aircraft]]
id = "M4"
kind = "manned"
x_nm = 10.0
y_nm = 10.0
alt_ft = 19800.0
speed_kt = 290.0
destination = { x_nm = -30.0, y_nm = -30.0, alt_ft = 20000.0 }
pilot = "level1"
"""

SIDE_BY_SIDE = """
name = "env_side_by_side"
description = "two aircraft 3 nm apart on parallel tracks: inside each other's LoS cylinder"

[sim]
duration_s = 100.0
seed = 0

[[aircraft]]
id = "A"
kind = "manned"
x_nm = 0.0
y_nm = 0.0
alt_ft = 20000.0
speed_kt = 300.0
destination = { x_nm = 0.0, y_nm = 60.0, alt_ft = 20000.0 }

[[aircraft]]
id = "B"
kind = "manned"
x_nm = 3.0
y_nm = 0.0
alt_ft = 20000.0
speed_kt = 300.0
destination = { x_nm = 3.0, y_nm = 60.0, alt_ft = 20000.0 }
"""


def write(tmp_path: Path, text: str, name: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(autouse=True)
def warnings_are_errors() -> None:
    warnings.simplefilter("error")


def test_pettingzoo_parallel_api(tmp_path: Path) -> None:
    from pettingzoo.test import parallel_api_test

    env = parallel_env()
    assert env.possible_agents == ["own", "intruder1"]
    parallel_api_test(env, num_cycles=1000)
    parallel_api_test(parallel_env(n_intruders=2, encoding="continuous"), num_cycles=1000)
    parallel_api_test(parallel_env(write(tmp_path, MIXED, "mixed")), num_cycles=100)


def test_pettingzoo_parallel_api_airspace() -> None:
    from pettingzoo.test import parallel_api_test

    env = parallel_env("airspace", airspace=AirspaceRunConfig(duration_s=300.0))
    assert len(env.possible_agents) == 188 and env.possible_agents[0] == "M001"
    parallel_api_test(env, num_cycles=100)


def test_gymnasium_check_env() -> None:
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(GYM_ID, others="level1")
    assert env.spec is not None and not env.spec.nondeterministic
    check_env(env.unwrapped)
    check_env(single_agent_env(n_intruders=2, encoding="continuous"), skip_render_check=True)


def rollout(env_seed: int, action_seed: int, **options: object) -> list[tuple[object, ...]]:
    """(obs, rewards, terminations, truncations) of an episode with seeded random actions."""
    env = parallel_env(**options)
    obs, _ = env.reset(seed=env_seed)
    rng = np.random.default_rng(action_seed)
    out: list[tuple[object, ...]] = [tuple(obs[a].tobytes() for a in sorted(obs))]
    while env.agents:
        acts = {a: int(rng.integers(0, N_ACTIONS)) for a in env.agents}
        obs, rew, term, trunc, _ = env.step(acts)
        out.append((*(obs[a].tobytes() for a in sorted(obs)), rew, term, trunc))
    return out


def test_same_seed_same_observations() -> None:
    a = rollout(7, 1, n_intruders=2)
    b = rollout(7, 1, n_intruders=2)
    assert a == b and len(a) > 10
    assert rollout(8, 1, n_intruders=2) != a  # (the reset observations alone may agree)
    env = parallel_env()
    first, _ = env.reset(seed=3)
    env.reset()  # goes on from the seeded generator: another encounter
    again, _ = env.reset(seed=3)
    assert all(np.array_equal(first[k], again[k]) for k in first)
    core = EnvCore(EnvConfig())
    s1 = core.reset(seed=3)
    assert core.scene is not None
    pos1 = core.scene.state.pos.copy()
    core.reset()
    assert core.scene is not None and not np.array_equal(core.scene.state.pos, pos1)
    assert np.array_equal(core.reset(seed=3).obs, s1.obs)


def test_worked_reward_case(tmp_path: Path) -> None:
    """Two aircraft 3 nm apart: each counts the other in its separation region (S = 1),
    none in the collision region (C = 0), no closing (A = 0: parallel at the same speed,
    range rate 0); a turn away grows the angle to the ideal trajectory (P = 1)."""
    path = write(tmp_path, SIDE_BY_SIDE, "side")
    env = parallel_env(path)
    env.reset(seed=0)
    _, rew, term, trunc, info = env.step({"A": STRAIGHT, "B": STRAIGHT})
    assert rew == {"A": -100.0, "B": -100.0}
    assert info["A"]["reward_components"] == {
        "collision": 0.0,
        "separation": 1.0,
        "closing": 0.0,
        "progress": 0.0,
    }
    assert info["A"]["t_s"] == 5.0 and term == trunc == {"A": False, "B": False}
    _, rew, _, _, info = env.step({"A": LEFT, "B": STRAIGHT})  # A turns away from B
    assert rew == {"A": -101.0, "B": -100.0}
    assert info["A"]["reward_components"]["progress"] == 1.0
    weighted = parallel_env(path, reward_weights=RewardWeights(separation=7.0, progress=0.5))
    weighted.reset(seed=0)
    weighted.step({"A": STRAIGHT, "B": STRAIGHT})
    # A turns towards B: the range closes for both (A = 1 each), A's angle grows (P = 1)
    _, rew, _, _, _ = weighted.step({"A": RIGHT, "B": STRAIGHT})
    assert rew == {"A": -(7.0 + 10.0 + 0.5), "B": -(7.0 + 10.0)}
    # the episode lasts the file's 100 s: 20 decision periods, then truncation
    n = 2
    while weighted.agents:
        _, _, term, trunc, _ = weighted.step(dict.fromkeys(weighted.agents, STRAIGHT))
        n += 1
    assert n == 20 and trunc == {"A": True, "B": True} and term == {"A": False, "B": False}


def test_env_equals_hasim_run(tmp_path: Path) -> None:
    """Agents M1 and M4 play what their level-1 pilot would play, the others fly the
    file's pilots (level 2, dynamic) and the UAS its SAA: the episode is ``hasim run``'s
    run of the same file, bit for bit, at every decision instant and in the summary."""
    path = write(tmp_path, MIXED, "mixed")
    summary = run_scenario(path, tmp_path / "run", seed=11)
    table = pq.read_table(tmp_path / "run" / "trajectories.parquet")
    col = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    env = parallel_env(path, agents=["M1", "M4"])
    env.reset(seed=11)
    level1 = get_pilot("level1")
    core = env.core
    ids = core.scene.ids if core.scene is not None else ()
    steps = 0
    while env.agents:
        acts = core.policy_actions(level1)
        env.step({a: int(acts[k]) for k, a in enumerate(core.agent_ids) if a in env.agents})
        steps += 1
        st = core.run.state
        rows = np.flatnonzero(col["t_s"] == st.t)  # one snapshot, in slot order
        assert col["id"][rows].tolist() == list(ids)
        pos = np.stack([col[c][rows] for c in ("x_m", "y_m", "z_m")], axis=-1)
        vel = np.stack([col[c][rows] for c in ("vx_mps", "vy_mps", "vz_mps")], axis=-1)
        assert np.array_equal(pos, st.pos[0]) and np.array_equal(vel, st.vel[0])
        assert np.array_equal(col["active"][rows], st.active[0])
    assert steps == 60
    mine = json.loads(json.dumps(core.result().summary(ids)))
    assert set(summary) - set(mine) == {"scenario", "seed", "hasim_version"}
    assert mine == {k: v for k, v in summary.items() if k in mine}
    assert mine["los_events"] > 0  # the run is not trivial: somebody lost separation


def test_airspace_env_is_the_study_run() -> None:
    """``reset(seed=s)`` flies the responsibility study's run s: agents that are the
    study's level-0 pilots and go straight reproduce it (every aircraft's final state
    and the engine's metrics)."""
    from hasim.scenarios.build import build_scenario
    from hasim.sim.engine import simulate

    cfg = AirspaceRunConfig(mode="shared", duration_s=400.0)
    exp = expand(cfg, 4)
    built = build_scenario(exp.scenario)
    manned = [a for a in built.ids if a.startswith("M")]
    zero = [a for a, lvl in zip(manned, exp.flown_levels.tolist(), strict=True) if lvl == 0]
    assert 10 < len(zero) < len(manned)
    ref = simulate(
        built.state, built.plan, built.params, built.pilots, np.random.default_rng(exp.engine_seed)
    )
    env = parallel_env("airspace", airspace=cfg, agents=zero)
    env.reset(seed=4)
    while env.agents:
        env.step(dict.fromkeys(env.agents, STRAIGHT))
    got = env.core.result()
    assert env.core.run.k == ref.n_steps == 400
    assert np.array_equal(got.final_state.pos, ref.final_state.pos)
    assert np.array_equal(got.final_state.active, ref.final_state.active)
    assert got.summary(built.ids) == ref.summary(built.ids)


def test_single_agent_env_is_the_training_set_up() -> None:
    """The trainee's transitions (s, a, s', (C, S, A, P)) are those the level-k training
    records (:class:`ExploringRecorder`) on the same encounter with the same actions."""
    seed = 21
    enc = encounter_batch(1, np.random.default_rng(seed))
    script = np.random.default_rng(5).integers(0, N_ACTIONS, 200)
    calls = iter(range(10_000))

    def select(q: np.ndarray, detected: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return np.array([script[next(calls)]], np.int64)

    level1 = level_policy_for(1)
    t_end = enc.t_cpa_s + 60.0
    rec = ExploringRecorder(level1.q, level1.obs_params, "sign", select, t_end, goal_rule=False)
    tr = run_episodes(enc, rec, get_pilot("level1"), np.random.default_rng(0))
    env = single_agent_env(others="level1")
    obs, _ = env.reset(seed=seed)
    for k in range(len(tr)):
        assert np.array_equal(obs, tr.obs[k]) and tr.action[k] == script[k]
        obs, r, term, trunc, info = env.step(int(script[k]))
        assert np.array_equal(obs, tr.next_obs[k])
        comps = list(info["reward_components"].values())
        assert np.array_equal(comps, tr.components[k]) and term == bool(tr.terminal[k])
        assert r == -float(tr.components[k] @ RewardWeights().as_array()) and not trunc
    # the recording stops at the last decision before t_end (last CPA + 60 s); the
    # episode plays the run's one decision more, then is truncated
    assert not term and len(tr) > 20
    assert env.step(STRAIGHT)[3] and env.core.run.state.t > float(t_end[0])


def test_bad_configuration_and_use_give_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="agents: no aircraft 'X9'"):
        parallel_env(write(tmp_path, SIDE_BY_SIDE, "s"), agents=["X9"])
    with pytest.raises(ValueError, match="'uas1' is not a manned aircraft"):
        parallel_env(write(tmp_path, MIXED, "m"), agents=["uas1"])
    with pytest.raises(ValueError, match="encoding must be"):
        parallel_env(encoding="angles")
    with pytest.raises(ValueError, match="n_intruders must be 1 or 2"):
        parallel_env(n_intruders=3)
    with pytest.raises(ValueError, match="unknown pilot 'level7'"):
        parallel_env(others="level7")
    env = parallel_env()
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({"own": 1})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for agent"):
        env.step({"own": 1})
    with pytest.raises(ValueError, match=r"actions must be in 0\.\.4"):
        env.step({"own": 1, "intruder1": 5})
    single = single_agent_env()
    single.reset(seed=0)
    with pytest.raises(ValueError, match="action must be an integer"):
        single.step(9)


def test_an_encounter_lasts_its_last_cpa_plus_the_tail() -> None:
    from hasim.scenarios.encounters import generate_encounters

    for tail, n_int in ((0.0, 1), (120.0, 1), (60.0, 2)):
        core = EnvCore(EnvConfig(tail_s=tail, n_intruders=n_int, encounter=EncounterParams()))
        core.reset(seed=2)
        enc = generate_encounters(1, np.random.default_rng(2), n_intruders=n_int)
        t_end = float(enc.t_cpa_s.max()) + tail
        assert core.scene is not None and core.scene.params.duration_s == 5.0 * (
            np.ceil(t_end / 5.0) + 1
        )
        assert np.array_equal(core.scene.state.pos, enc.state.pos)
