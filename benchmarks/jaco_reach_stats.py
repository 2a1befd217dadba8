"""
How close JacoPick's gripper comes to the block without learning: zero action and uniform-random actions.

Prints, per policy, the mean over episodes of the closest grip-centre-to-block distance, the share of episodes
that came within 4 cm, and the mean distance at the last step, next to the reference's figures measured on a
port of its model to mujoco 4 (the reference's figures: zero action 0.037 m and 60% over 10 episodes; uniform random 22% and a
final distance of 0.18 m over 50 episodes). Episodes run as the env defines them (they may end early).
Run: ``OMP_NUM_THREADS=1 python benchmarks/jaco_reach_stats.py``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.common.episodes import run_episode

REFERENCE = {"zero": (10, 0.037, 0.60, None), "uniform": (50, None, 0.22, 0.18)}


def reach_stats(policy: str, episodes: int, seed: int, arm: str = "right") -> tuple[float, float, float]:
    """(mean closest distance, share within 4 cm, mean final distance) over ``episodes`` seeded episodes."""
    env = gym.make("JacoPick-v0", arm=arm)
    rng = np.random.default_rng(seed)
    closest, final = [], []

    def act(_observation: np.ndarray) -> np.ndarray:
        return np.zeros(9) if policy == "zero" else rng.uniform(-1, 1, size=9)

    for episode in range(episodes):
        run = run_episode(env, act, seed + episode)
        distances = [run.reset_info["grip_distance"], *(info["grip_distance"] for info in run.infos)]
        closest.append(min(distances))
        final.append(distances[-1])
    return float(np.mean(closest)), float(np.mean(np.array(closest) < 0.04)), float(np.mean(final))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--arm", default="right")
    args = parser.parse_args()
    print(f"{'policy':8s} {'episodes':>8s} {'closest':>8s} {'< 4 cm':>7s} {'final':>7s}   reference (closest, < 4 cm, final)")
    for policy, (episodes, *reference) in REFERENCE.items():
        closest, share, final = reach_stats(policy, episodes, args.seed, args.arm)
        ref = ", ".join("-" if value is None else f"{value:g}" for value in reference)
        print(f"{policy:8s} {episodes:8d} {closest:8.3f} {share:7.0%} {final:7.3f}   ({ref})")


if __name__ == "__main__":
    main()
