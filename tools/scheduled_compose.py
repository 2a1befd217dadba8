"""
Can the shipped primitives solve a composite task at all? Run them under a fixed, hand-written schedule instead of
a learned meta policy (z = 0 for every agent) and print the success rate and where the object ended:

- JacoPickPushPlace-v0: the right arm picks until the block has been above the pick height (0.93 m) for ``--hold``
  steps (or ``--switch`` steps have passed), then places; the left arm pushes throughout.
- JacoBarMoving-v0: both arms pick until the bar has been 7 cm up for ``--hold`` steps (or ``--switch`` steps have
  passed), then both place towards the arm.

A check of the skills, not a method of the paper.

    python tools/scheduled_compose.py --episodes 20
    python tools/scheduled_compose.py --env JacoBarMoving-v0 --modular    # the diversity-0 twins
"""

from __future__ import annotations

import argparse
import math

import gymnasium as gym
import numpy as np

import sb3_sbd
from sb3_sbd.envs.jaco import scene

PRIMITIVES = {
    "JacoPickPushPlace-v0": {"right": ["jaco/pick-right", "jaco/place-center"], "left": ["jaco/push-left"]},
    "JacoBarMoving-v0": {
        "right": ["jaco/pick-right", "jaco/place-towards-arm"],
        "left": ["jaco/pick-right", "jaco/place-towards-arm"],
    },
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", choices=sorted(PRIMITIVES), default="JacoPickPushPlace-v0")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hold", type=int, default=5, help="steps with the object up before switching to place")
    parser.add_argument("--switch", type=int, default=80, help="switch to place after this many steps in any case")
    parser.add_argument("--modular", action="store_true", help="use the diversity-0 twins")
    args = parser.parse_args()
    suffix = "-div0" if args.modular else ""
    primitives = {agent: [f"{name}{suffix}" for name in names] for agent, names in PRIMITIVES[args.env].items()}
    env = sb3_sbd.HierarchicalSkillEnv(gym.make(args.env), primitives, skill_interval=1, behavior=False)
    core = env.unwrapped
    bar_moving = args.env == "JacoBarMoving-v0"
    obj = core.data.xpos[core.model.body("bar" if bar_moving else "block").id]
    successes, lifted, xy_errors, heights, switches = [], 0, [], [], []
    for episode in range(args.episodes):
        env.reset(seed=args.seed + episode)
        place, above, t, done, info = False, 0, 0, False, {}
        while not done:
            up = obj[2] - scene.REST_HEIGHT["bar"] > 0.07 if bar_moving else obj[2] > 0.93
            above = above + 1 if up else 0
            if not place and (above >= args.hold or t >= args.switch):
                place, lifted = True, lifted + (above >= args.hold)
                switches.append(t)
            skills = [int(place), int(place)] if bar_moving else [int(place), 0]
            _, _, terminated, truncated, info = env.step(np.array(skills))
            done, t = terminated or truncated, t + 1
        successes.append(bool(info["is_success"]))
        if bar_moving:
            xy_errors.append(math.dist(obj[:2], core.target[:2]))
            heights.append(float(obj[2] - core.target[2]))
    rate = float(np.mean(successes))
    print(
        f"{args.env} {primitives}: success {rate:.2f} +- {np.sqrt(rate * (1 - rate)):.2f} over {args.episodes} episodes; "
        f"object up before the switch to place in {lifted} of {args.episodes}, at step {np.mean(switches):.0f} on average"
    )
    if bar_moving:
        print(
            f"final bar: xy distance to the target {np.mean(xy_errors):.3f} m (max {np.max(xy_errors):.3f}), "
            f"height above it {np.mean(heights):.3f} m (min {np.min(heights):.3f}); success needs < 0.04 for both"
        )


if __name__ == "__main__":
    main()
