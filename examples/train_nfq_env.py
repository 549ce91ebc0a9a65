"""Train a level-1 pilot with the project's NFQ through the Gymnasium environment.

The trainee is the encounter's ownship; the intruder flies level-0 (straight on), the
set-up of paper III-A for level 1. Each iteration collects epsilon-greedy episodes
through ``single_agent_env``, then runs one NFQ iteration (Riedmiller 2005) on every
transition so far. The result is compared on held-out encounters (seeds never used
in training) with flying straight and with the shipped level-1 policy.

    python examples/train_nfq_env.py [--rounds 10] [--episodes 100] [--eval 300]
"""

from __future__ import annotations

import argparse

import numpy as np

from hasim.env import single_agent_env
from hasim.pilots.actions import ACTION_CODES, N_ACTIONS, STRAIGHT
from hasim.pilots.mlp import MLP, QFunction, Scaling, q_scale_for
from hasim.pilots.registry import get_pilot
from hasim.pilots.training.fqi import build_index, fitted_q_iteration
from hasim.pilots.training.nfq import TransitionStore, sign15_hint_to_goal
from hasim.pilots.training.reward import RewardWeights
from hasim.pilots.training.rprop import RpropConfig

HELD_OUT = 1_000_000  # evaluation seeds start here; training seeds stay below


def encode(obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The network's 15 inputs: the env's 11 observations and the action's code."""
    return np.concatenate([obs, ACTION_CODES[actions]], axis=-1)


def greedy(q: QFunction, obs: np.ndarray) -> int:
    """The network's best action with an intruder detected (status, input 2), else fly
    the plan (straight): the pilot avoids only what it sees (paper III-B)."""
    if obs[2] != 1.0:
        return STRAIGHT
    x = encode(np.repeat(obs[None], N_ACTIONS, 0), np.arange(N_ACTIONS))
    return int(np.argmax(q.value(x)))


def in_goal(obs: np.ndarray) -> np.ndarray:
    """On the ideal line (both signs 0) with no intruder: absorbing, value 0 (Riedmiller's
    goal region; the pilot flies straight there)."""
    return (obs[:, 0] == 0) & (obs[:, 1] == 0) & (obs[:, 2] == 0)


def train(rounds: int, episodes: int, nfq_per_round: int = 5, seed: int = 0) -> QFunction:
    rng = np.random.default_rng(seed)
    weights = RewardWeights().as_array()
    q = QFunction(MLP((15, 20, 20, 1), rng), Scaling.identity(15, q_scale_for(1000.0, 0.95)))
    store = TransitionStore(obs_dim=11, n_reward_terms=4)
    env = single_agent_env(others="level0")
    hint = sign15_hint_to_goal()
    # warm-started networks want small first Rprop steps (TrainingConfig.rprop_delta0)
    rprop = RpropConfig(delta0=0.01)
    for it in range(rounds):
        epsilon = 0.5 * (0.4 ** (it / max(rounds - 1, 1)))  # 0.5 down to 0.2
        for ep in range(episodes):
            obs, _ = env.reset(seed=it * episodes + ep)
            done = False
            while not done:
                explore = obs[2] == 1.0 and rng.random() < epsilon
                a = int(rng.integers(N_ACTIONS)) if explore else greedy(q, obs)
                nxt, _, term, trunc, info = env.step(a)
                terms = np.array(list(info["reward_components"].values()))
                store.add(obs[None], np.array([a]), nxt[None], terms[None], np.array([term]))
                obs, done = nxt, term or trunc
        # NFQ on the distinct (s, a) patterns (exactly the full-batch gradient)
        index = build_index(store, weights, in_goal(store.obs), in_goal(store.next_obs))
        for _ in range(nfq_per_round):
            stats = fitted_q_iteration(q, index, 0.95, 300, 1e-4, rprop, hint.x, 100.0)
        print(f"round {it + 1}: {len(store)} transitions, {stats.n_patterns} patterns")
    return q


def los_rate(choose: object, n: int, env_options: dict[str, object]) -> float:
    """Share of held-out encounters in which the ownship lost separation."""
    env = single_agent_env(**env_options)
    lost = 0
    for k in range(n):
        obs, info = env.reset(seed=HELD_OUT + k)
        hit, done = info["los"], False
        while not done:
            obs, _, term, trunc, info = env.step(choose(env, obs))  # type: ignore[operator]
            hit, done = hit or info["los"], term or trunc
        lost += hit
    return lost / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--nfq-per-round", type=int, default=5)
    ap.add_argument("--eval", type=int, default=300)
    args = ap.parse_args()
    q = train(args.rounds, args.episodes, args.nfq_per_round)
    level1 = get_pilot("level1")
    options = {"others": "level0", "tail_s": 120.0}  # evaluation runs: CPA + 120 s
    rates = {
        "straight (level 0)": los_rate(lambda env, obs: STRAIGHT, args.eval, options),
        "trained here (NFQ)": los_rate(lambda env, obs: greedy(q, obs), args.eval, options),
        "shipped level 1": los_rate(
            lambda env, obs: int(env.core.policy_actions(level1)[0]), args.eval, options
        ),
    }
    for name, rate in rates.items():
        print(f"LoS vs level-0 on {args.eval} held-out encounters, {name}: {100 * rate:.1f}%")


if __name__ == "__main__":
    main()
