"""
The return of a uniform-random policy on each Jaco task, per reward term (mean over episodes of the episode sum),
with the mean episode length and success rate: no term should dominate the return by accident.
Run: ``OMP_NUM_THREADS=1 python benchmarks/jaco_random_returns.py --episodes 50``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.common.episodes import run_episode

TASKS = (
    ("JacoPick-v0", {}),
    ("JacoPlaceCenter-v0", {}),
    ("JacoPlaceTowardsArm-v0", {}),
    ("JacoPush-v0", {}),
    ("JacoPickPushPlace-v0", {}),
    ("JacoBarMoving-v0", {}),
)


def random_returns(env_id: str, kwargs: dict, episodes: int, seed: int) -> tuple[dict[str, float], float, float]:
    """(mean episode sum per reward term, mean episode length, success rate) of uniform-random actions."""
    env = gym.make(env_id, **kwargs)
    terms = env.unwrapped.reward_terms
    env.action_space.seed(seed)
    runs = [run_episode(env, lambda _obs: env.action_space.sample(), seed + episode) for episode in range(episodes)]
    sums = [{name: sum(info[name] for info in run.infos) for name in terms} for run in runs]
    lengths = [run.length for run in runs]
    successes = sum(run.success for run in runs)
    return {name: float(np.mean([s[name] for s in sums])) for name in terms}, float(np.mean(lengths)), successes / episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for env_id, kwargs in TASKS:
        means, length, success = random_returns(env_id, kwargs, args.episodes, args.seed)
        terms = ", ".join(f"{name.removeprefix('reward_')} {value:+.2f}" for name, value in means.items())
        print(f"{env_id} (length {length:.1f}, success {success:.0%}, return {sum(means.values()):+.2f}): {terms}")


if __name__ == "__main__":
    main()
