"""
Can the shipped primitives solve a composite task at all? Run them under a fixed, hand-written schedule instead of
a learned meta policy and print the success rate: on JacoPickPushPlace-v0 the right arm picks until the block has
been above the pick height for ``--hold`` steps (or ``--switch`` steps have passed), then places; the left arm
pushes throughout; z = 0 for every agent. An upper-bound-style check of the skills, not a method of the paper.

    python examples/scheduled_compose.py --episodes 20
    python examples/scheduled_compose.py --modular        # the diversity-0 twins
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import sb3_sbd


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hold", type=int, default=5, help="steps above the pick height before switching to place")
    parser.add_argument("--switch", type=int, default=80, help="switch to place after this many steps in any case")
    parser.add_argument("--modular", action="store_true", help="use the diversity-0 twins")
    args = parser.parse_args()
    suffix = "-div0" if args.modular else ""
    primitives = {"right": [f"jaco/pick-right{suffix}", f"jaco/place-center{suffix}"], "left": [f"jaco/push-left{suffix}"]}
    env = sb3_sbd.HierarchicalSkillEnv(gym.make("JacoPickPushPlace-v0"), primitives, skill_interval=1)
    core = env.unwrapped
    block = core.data.xpos[core.model.body("block").id]
    successes, lifted_at = [], []
    for episode in range(args.episodes):
        env.reset(seed=args.seed + episode)
        skill, above, t, done, info = 0, 0, 0, False, {}
        while not done:
            above = above + 1 if block[2] > 0.93 else 0
            if skill == 0 and (above >= args.hold or t >= args.switch):
                skill = 1
                lifted_at.append(t if above >= args.hold else -1)
            action = {"skill": np.array([skill, 0]), "z": np.zeros((2, env.latent_dim), dtype=np.float32)}
            _, _, terminated, truncated, info = env.step(action)
            done, t = terminated or truncated, t + 1
        successes.append(bool(info["is_success"]))
    rate = float(np.mean(successes))
    print(
        f"{primitives}: success {rate:.2f} +- {np.sqrt(rate * (1 - rate)):.2f} over {args.episodes} episodes; "
        f"block lifted (switch to place) in {sum(s >= 0 for s in lifted_at)} of {len(lifted_at)} switches"
    )


if __name__ == "__main__":
    main()
