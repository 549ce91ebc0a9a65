"""Steps per second of the RL environments, side by side with the engine running the same runs.

Two set-ups, each measured twice in the same process and under the same load:

* **airspace**: ``parallel_env("airspace")`` (188 pilot agents, 3 UAS flown by SAA1,
  shared responsibility) with every agent going straight, against
  :func:`hasim.sim.engine.simulate` of the same run with every manned aircraft flying
  level 0 (the same computation without the environment: the difference is the cost
  of the observations, rewards and dictionaries of 188 agents every 5 s);
* **encounter**: ``single_agent_env()`` (the paper's single encounter, the trainee
  going straight, the intruder level 0), against ``simulate`` of the same encounters.

Printed per set-up: environment steps per second (one step = one 5 s decision
period), simulated seconds per wall second of the environment and of the engine, and
their ratio (docs/env.md)::

    python benchmarks/env.py [--seconds 600] [--episodes 50] [--reps 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hasim.env import parallel_env, single_agent_env
from hasim.pilots.actions import STRAIGHT
from hasim.pilots.base import PilotSet
from hasim.pilots.level0 import Level0
from hasim.sim.engine import simulate
from hasim.studies.airspace.run import AirspaceRunConfig


def airspace_env(seconds: float, seed: int) -> tuple[int, float, float]:
    """(env steps, simulated s, wall s) of one airspace episode of ``seconds``."""
    env = parallel_env("airspace", airspace=AirspaceRunConfig(duration_s=seconds))
    env.reset(seed=seed)
    t0 = time.perf_counter()
    steps = 0
    while env.agents:
        env.step(dict.fromkeys(env.agents, STRAIGHT))
        steps += 1
    return steps, env.core.run.state.t, time.perf_counter() - t0


def airspace_engine(seconds: float, seed: int) -> tuple[float, float]:
    """(simulated s, wall s) of the same run by the engine, every pilot level 0."""
    env = parallel_env("airspace", airspace=AirspaceRunConfig(duration_s=seconds))
    env.reset(seed=seed)
    scene = env.core.scene
    assert scene is not None
    assign = np.where(scene.assignment >= 0, 0, -1)
    pilots = PilotSet((Level0(),), assign)
    t0 = time.perf_counter()
    res = simulate(scene.state, scene.plan, scene.params, pilots, np.random.default_rng(0))
    return res.final_state.t, time.perf_counter() - t0


def encounter_env(episodes: int) -> tuple[int, float, float]:
    """(env steps, simulated s, wall s) of ``episodes`` single-agent encounters."""
    env = single_agent_env(others="level0")
    steps, sim_s, wall = 0, 0.0, 0.0
    for k in range(episodes):
        env.reset(seed=k)
        t0 = time.perf_counter()
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(STRAIGHT)
            done = term or trunc
            steps += 1
        wall += time.perf_counter() - t0
        sim_s += env.core.run.state.t
    return steps, sim_s, wall


def encounter_engine(episodes: int) -> tuple[float, float]:
    """(simulated s, wall s) of the same encounters by the engine, both level 0."""
    env = single_agent_env(others="level0")
    sim_s, wall = 0.0, 0.0
    for k in range(episodes):
        env.reset(seed=k)
        scene = env.core.scene
        assert scene is not None
        pilots = PilotSet((Level0(),), np.zeros_like(scene.assignment))
        t0 = time.perf_counter()
        res = simulate(scene.state, scene.plan, scene.params, pilots, np.random.default_rng(0))
        wall += time.perf_counter() - t0
        sim_s += res.final_state.t
    return sim_s, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0, help="airspace episode, s")
    ap.add_argument("--episodes", type=int, default=50, help="encounter episodes")
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()
    airspace_env(60.0, 0)  # warm up: policies, kernels' caches
    best_env: tuple[int, float, float] | None = None
    best_eng: tuple[float, float] | None = None
    for rep in range(args.reps):
        e = airspace_env(args.seconds, rep)
        g = airspace_engine(args.seconds, rep)
        best_env = e if best_env is None or e[2] < best_env[2] else best_env
        best_eng = g if best_eng is None or g[1] < best_eng[1] else best_eng
    assert best_env is not None and best_eng is not None
    steps, sim_e, wall_e = best_env
    sim_g, wall_g = best_eng
    print(f"airspace ({args.seconds:g} s, 188 agents, 3 UAS; best of {args.reps})")
    print(f"env     : {steps / wall_e:8.1f} env-steps/s  {sim_e / wall_e:8.1f} sim-s/wall-s")
    print(f"engine  : {'':8} {'':12} {sim_g / wall_g:8.1f} sim-s/wall-s")
    print(f"ratio   : {(sim_e / wall_e) / (sim_g / wall_g):.2f}x (env / engine)")
    st, se, we = encounter_env(args.episodes)
    sg, wg = encounter_engine(args.episodes)
    print(f"encounter ({args.episodes} episodes, 1 agent, 1 level-0 intruder)")
    print(f"env     : {st / we:8.1f} env-steps/s  {se / we:8.1f} sim-s/wall-s")
    print(f"engine  : {'':8} {'':12} {sg / wg:8.1f} sim-s/wall-s")
    print(f"ratio   : {(se / we) / (sg / wg):.2f}x (env / engine)")


if __name__ == "__main__":
    main()
