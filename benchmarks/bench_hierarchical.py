"""
Overhead of composition: one HierarchicalSkillEnv step (T_low = 1, two agents, SBD primitives) against one step of
the underlying env, in the same run. Goal: ratio <= 1.3, i.e. the primitives' inference does not dominate.

    python benchmarks/bench_hierarchical.py                       # JacoPickPushPlace-v0 if registered, else AntPush-v0
    python benchmarks/bench_hierarchical.py --env AntPush-v0 --steps 5000

The primitives are SACSBD actors of the paper's size (3 x 64 ReLU, z of size 5), built untrained on each agent's
primitive env (``--primitive-env``), or loaded with ``--primitive PATH`` (one file for every agent): their
inference costs the same either way. The physics' cost depends on the actions (contacts), so the underlying env
replays exactly the joint actions that the hierarchical env sent, from the same seeds: the ratio measures the
composition's own cost. Rounds alternate between the two envs; the best round of each counts.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import sb3_sbd  # noqa: F401  (registers the environments)
from sb3_sbd.composition import FlatHybridAction, FrozenPrimitive, HierarchicalSkillEnv, as_primitive
from sb3_sbd.envs.agents import get_agents
from sb3_sbd.sac_sbd import SACSBD

# composite env -> the single-agent env whose spaces fit each of its agents
PRIMITIVE_ENVS = {"JacoPickPushPlace-v0": "JacoPick-v0", "JacoBarMoving-v0": "JacoPick-v0", "AntPush-v0": "AntMove-v0"}


def build_primitive(args: argparse.Namespace) -> FrozenPrimitive:
    if args.primitive:
        return as_primitive(args.primitive)
    primitive_env = args.primitive_env or PRIMITIVE_ENVS[args.env]
    model = SACSBD("MlpPolicy", gym.make(primitive_env), latent_dim=5, device="cpu")  # the paper's actor: 3 x 64 ReLU
    return FrozenPrimitive.from_model(model)


class ActionLog(gym.Wrapper):
    """Keeps the joint actions that reach the env."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []

    def step(self, action):
        self.actions.append(action)
        return self.env.step(action)


def time_steps(env: gym.Env, actions: list, n_steps: int, seed: int) -> float:
    """Seconds per step over n_steps, resets excluded."""
    env.reset(seed=seed)
    elapsed = 0.0
    for i in range(n_steps):
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(actions[i % len(actions)])
        elapsed += time.perf_counter() - start
        if terminated or truncated:
            env.reset()
    return elapsed / n_steps


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default=None, help="composite env id (default: JacoPickPushPlace-v0, else AntPush-v0)")
    parser.add_argument("--primitive", default=None, help="a saved primitive to plug into every agent")
    parser.add_argument("--primitive-env", default=None, help="env id whose spaces the untrained primitives take")
    parser.add_argument("--steps", type=int, default=1000, help="env steps per round")
    parser.add_argument("--rounds", type=int, default=8, help="timed rounds per env")
    parser.add_argument("--skills", type=int, default=2, help="skills per agent")
    args = parser.parse_args()
    if args.env is None:
        args.env = "JacoPickPushPlace-v0"
        try:
            gym.make(args.env).close()
        except ModuleNotFoundError:
            args.env = "AntPush-v0"

    primitive = build_primitive(args)
    base = gym.make(args.env)
    agents = get_agents(base)
    log = ActionLog(gym.make(args.env))
    skills = {agent.name: [primitive] * args.skills for agent in agents}
    hierarchical = FlatHybridAction(HierarchicalSkillEnv(log, skills, skill_interval=1))
    rng = np.random.default_rng(0)
    hierarchical.action_space.seed(0)
    meta_actions = [hierarchical.action_space.sample() for _ in range(1000)]

    base_times, meta_times = [], []
    for round_ in range(args.rounds):
        log.actions = []
        meta_times.append(time_steps(hierarchical, meta_actions, args.steps, seed=round_))
        base_times.append(time_steps(base, log.actions, args.steps, seed=round_))
    obs = rng.standard_normal((1000, primitive.obs_dim)).astype(np.float32)
    z = rng.standard_normal((1000, primitive.latent_dim)).astype(np.float32)
    start = time.perf_counter()
    for i in range(1000):
        primitive.act(obs[i], z[i])
    act_time = (time.perf_counter() - start) / 1000

    t_base, t_meta = min(base_times), min(meta_times)
    print(f"env {args.env}: {len(agents)} agents x {args.skills} skills, primitive {primitive}")
    print(f"threads: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    print(f"underlying env step  : {t_base * 1e6:8.1f} us  ({1 / t_base:,.0f} steps/s)")
    print(f"hierarchical env step: {t_meta * 1e6:8.1f} us  ({1 / t_meta:,.0f} steps/s)")
    print(f"one primitive act()  : {act_time * 1e6:8.1f} us")
    ratios = np.array(meta_times) / np.array(base_times)
    print(f"ratio hierarchical / underlying: {t_meta / t_base:.3f} (best rounds; goal <= 1.3)")
    print(f"per-round ratios: median {np.median(ratios):.3f}, min {ratios.min():.3f}, max {ratios.max():.3f}")


if __name__ == "__main__":
    main()
