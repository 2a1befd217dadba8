"""
Overhead of composition: the composed env of each of the paper's two-agent tasks (``HierarchicalSkillEnv`` with the
shipped frozen primitives, as ``sb3_sbd.make_composed_env`` builds it from ``hyperparams/ppo*.yml``) against the
raw env under it (``gym.make(task).step``) over the same env steps; the time per env step of each and their ratio.
Target (issue 24): composed step at T_low = 1 <= 1.2 x the raw env step.

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/bench_hierarchical.py [--config AntPush-v0/modular-sbd ...]
        [--rounds 5] [--steps 600]

Configurations: JacoPickPushPlace-v0, JacoBarMoving-v0 and AntPush-v0 with Modular-SBD, JacoPickPushPlace-v0 and
AntPush-v0 with Modular, each at T_low = 1 and, where the yml's skill interval is another (AntPush: 5), at that
too. Meta actions are drawn from the meta action space (seeded). The physics' cost depends on the actions
(contacts), so the raw env replays exactly the joint actions the composed env sent, from the same seeds: a thin
wrapper under the hierarchical env records them (about 1 us per env step, counted in the composed figure). Each
round runs the composed env for ``--steps`` env steps, then the raw env over the same steps, or the other way round
(alternating, with the actions of an untimed pass), so that the load of a shared machine falls on both alike; the
figures are medians over the rounds. Times are CPU times of this process (``time.process_time``, which other
processes disturb less than wall-clock time) around each ``step`` call, resets excluded.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np
from rl_zoo3.utils import get_wrapper_class

from sb3_sbd.composition import HierarchicalSkillEnv
from sb3_sbd.experiments.composed_env import compose
from sb3_sbd.experiments.registry import hyperparams

CONFIGS = (
    "JacoPickPushPlace-v0/modular-sbd",
    "JacoBarMoving-v0/modular-sbd",
    "AntPush-v0/modular-sbd",
    "JacoPickPushPlace-v0/modular",
    "AntPush-v0/modular",
)
HIERARCHICAL = "sb3_sbd.composition.HierarchicalSkillEnv"


class ActionLog(gym.Wrapper):
    """Keeps the joint actions that reach the env."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []

    def step(self, action: Any) -> Any:
        self.actions.append(action)
        return self.env.step(action)


def yml_interval(task: str, method: str) -> int:
    (wrapper,) = [w for w in hyperparams(method, task)["env_wrapper"] if isinstance(w, dict) and HIERARCHICAL in w]
    return int(wrapper[HIERARCHICAL].get("skill_interval", 1))


def composed_env(task: str, method: str, skill_interval: int) -> tuple[gym.Env, ActionLog]:
    """The yml's composed env with the given skill interval, and the action log under its hierarchical env."""
    entry = hyperparams(method, task)
    wrappers = entry["env_wrapper"]
    entry["env_wrapper"] = [
        {HIERARCHICAL: {**w[HIERARCHICAL], "skill_interval": skill_interval}}
        if isinstance(w, dict) and HIERARCHICAL in w
        else w
        for w in wrappers
    ]
    env = compose(task, get_wrapper_class(entry), entry.get("env_kwargs"))
    hierarchical = env
    while not isinstance(hierarchical, HierarchicalSkillEnv):
        hierarchical = hierarchical.env  # type: ignore[assignment]
    log = ActionLog(hierarchical.env)
    hierarchical.env = log
    return env, log


def run_composed(env: gym.Env, log: ActionLog, meta_actions: list[Any], steps: int, seed: int) -> tuple[float, list]:
    """Seconds per env step of the composed env over (at least) ``steps`` env steps, and the joint actions sent."""
    log.actions = []
    env.reset(seed=seed)
    spent, i = 0.0, 0
    while len(log.actions) < steps:
        tic = time.process_time()
        _, _, terminated, truncated, _ = env.step(meta_actions[i % len(meta_actions)])
        spent += time.process_time() - tic
        i += 1
        if terminated or truncated:
            env.reset()
    return spent / len(log.actions), log.actions


def run_raw(env: gym.Env, actions: list[np.ndarray], seed: int) -> float:
    """Seconds per env step of the raw env replaying ``actions`` from the same seed."""
    env.reset(seed=seed)
    spent = 0.0
    for action in actions:
        tic = time.process_time()
        _, _, terminated, truncated, _ = env.step(action)
        spent += time.process_time() - tic
        if terminated or truncated:
            env.reset()
    return spent / len(actions)


def bench(task: str, method: str, skill_interval: int, rounds: int, steps: int) -> tuple[float, float, float]:
    """Medians over rounds of (composed s per env step, raw s per env step, ratio)."""
    env, log = composed_env(task, method, skill_interval)
    raw = gym.make(task)
    env.action_space.seed(0)
    meta_actions = [env.action_space.sample() for _ in range(1000)]
    figures = []
    for r in range(rounds):
        if r % 2 == 0:
            t_composed, actions = run_composed(env, log, meta_actions, steps, seed=r)
            t_raw = run_raw(raw, actions, seed=r)
        else:
            _, actions = run_composed(env, log, meta_actions, steps, seed=r)  # untimed: the actions to replay
            t_raw = run_raw(raw, actions, seed=r)
            t_composed, _ = run_composed(env, log, meta_actions, steps, seed=r)
        figures.append((t_composed, t_raw, t_composed / t_raw))
    return tuple(float(np.median(column)) for column in zip(*figures, strict=True))  # type: ignore[return-value]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", nargs="*", default=list(CONFIGS), help="task/method pairs (default: all five)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds per configuration (the median counts)")
    parser.add_argument("--steps", type=int, default=600, help="env steps per round")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores, OMP_NUM_THREADS="
          f"{os.environ.get('OMP_NUM_THREADS', 'unset')}")  # fmt: skip
    print(f"{'task/method':<34}{'T_low':>6}{'composed':>12}{'raw env':>12}{'ratio':>8}")
    for config in args.config:
        task, method = config.split("/")
        for interval in sorted({1, yml_interval(task, method)}):
            t_composed, t_raw, ratio = bench(task, method, interval, args.rounds, args.steps)
            print(f"{config:<34}{interval:>6}{t_composed * 1e6:>9.1f} us{t_raw * 1e6:>9.1f} us{ratio:>8.2f}", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
