"""
Run the scripted Jaco controllers from the envs' own random starts and print their success rates.

    python examples/scripted_jaco.py --episodes 50
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.jaco.scripted import ScriptedPick, ScriptedPlace, ScriptedPush

CASES = (
    ("JacoPick-v0", {"arm": "right"}, ScriptedPick),
    ("JacoPick-v0", {"arm": "left"}, ScriptedPick),
    ("JacoPlaceCenter-v0", {}, ScriptedPlace),
    ("JacoPlaceTowardsArm-v0", {}, ScriptedPlace),
    ("JacoPush-v0", {"arm": "left"}, ScriptedPush),
    ("JacoPush-v0", {"arm": "right"}, ScriptedPush),
)


def success_rate(env_id: str, kwargs: dict, script: type, episodes: int) -> float:
    """The fraction of ``episodes`` (seeds 0 .. episodes-1) that end with ``info["is_success"]``."""
    env = gym.make(env_id, **kwargs)
    policy = script(env)
    successes = 0
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        done, info = False, {}
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        successes += bool(info["is_success"])
    env.close()
    return successes / episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    for env_id, kwargs, script in CASES:
        rate = success_rate(env_id, kwargs, script, args.episodes)
        print(f"{env_id:24s} {kwargs!s:18s} {script.__name__:14s} success {rate:.0%} over {args.episodes} seeds")


if __name__ == "__main__":
    main()
