"""
Can the shipped primitives solve a composite task at all? Run them under a fixed, hand-written schedule instead of
a learned meta policy (z = 0 for every agent) and print the success rate and where the object ended:

- JacoPickPushPlace-v0: the right arm picks until the block has been above the pick height (0.93 m) for ``--hold``
  steps (or ``--switch`` steps have passed), then places; the left arm pushes throughout.
- JacoBarMoving-v0: both arms pick until the bar has been 7 cm up for ``--hold`` steps (or ``--switch`` steps have
  passed), then both place towards the arm.
- AntPush-v0: both ants walk right (+x, towards the goal) throughout, at the entry's T_low; it prints the stages of
  ``composed_stages`` (box moved, turned, parts at their goals, which ant lagged, a fall).

The primitives are those of the task's entry in hyperparams/ppo.yml (ppo_modular.yml with ``--modular``). A check
of the skills, not a method of the paper.

    python -m sb3_sbd scheduled_compose --episodes 20
    python -m sb3_sbd scheduled_compose --env JacoBarMoving-v0 --modular    # the diversity-0 twins
    python -m sb3_sbd scheduled_compose --env AntPush-v0 --episodes 100
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.mujoco import MujocoEnv

import sb3_sbd
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.episodes import run_episode
from sb3_sbd.envs.jaco import scene
from sb3_sbd.experiments.diagnostics.composed_stages import ant_push_outcome, print_rates
from sb3_sbd.experiments.recipes import SUFFIXES
from sb3_sbd.experiments.registry import hierarchical_kwargs, hyperparams, skill_interval

#: The tasks it schedules; their primitives are those of the task's entry in hyperparams/ppo.yml (ppo_modular.yml).
TASKS = ("JacoPickPushPlace-v0", "JacoBarMoving-v0", "AntPush-v0")


class Schedule:
    """
    The skill indices of one episode: pick (0) until the object has been up for ``hold`` steps or ``switch`` steps
    have passed, then place (1); on Pick-Push-Place the left arm pushes (0) throughout.
    """

    def __init__(self, core: MujocoEnv, obj_id: int, bar_moving: bool, hold: int, switch: int) -> None:
        self.core, self.obj_id, self.bar_moving, self.hold, self.switch = core, obj_id, bar_moving, hold, switch
        self.above, self.t = 0, 0
        self.switched_at: int | None = None
        self.lifted = False  # whether the switch came from the object being up (not from the step limit)

    def __call__(self, _obs: np.ndarray) -> np.ndarray:
        height = self.core.data.xpos[self.obj_id][2]
        up = height - scene.REST_HEIGHT["bar"] > 0.07 if self.bar_moving else height > 0.93
        self.above = self.above + 1 if up else 0
        if self.switched_at is None and (self.above >= self.hold or self.t >= self.switch):
            self.switched_at, self.lifted = self.t, self.above >= self.hold
        place = int(self.switched_at is not None)
        self.t += 1
        return np.array([place, place] if self.bar_moving else [place, 0])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd scheduled_compose", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", choices=TASKS, default="JacoPickPushPlace-v0")
    parser.add_argument("--episodes", type=positive_int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hold", type=int, default=5, help="steps with the object up before switching to place")
    parser.add_argument("--switch", type=positive_int, default=80, help="switch to place after this many steps in any case")
    parser.add_argument("--modular", action="store_true", help="use the diversity-0 twins (ppo_modular.yml's)")
    args = parser.parse_args(argv)
    entry = hyperparams("modular" if args.modular else "modular-sbd", args.env)
    skills = hierarchical_kwargs(entry)
    primitives = skills["primitives"]
    env = sb3_sbd.HierarchicalSkillEnv(
        gym.make(args.env),
        primitives,
        skill_interval=skill_interval(entry),
        behavior=False,
        allow_other_agents=skills.get("allow_other_agents", False),  # Bar-Moving's left arm runs right-arm primitives
    )
    core: Any = env.unwrapped  # the task's simulator state and goals, which gym.Env does not declare
    if args.env == "AntPush-v0":
        return push_right(args, primitives, env, core)
    bar_moving = args.env == "JacoBarMoving-v0"
    obj_id = core.model.body("bar" if bar_moving else "block").id
    successes, lifted, xy_errors, heights, switches = [], 0, [], [], []
    for episode in range(args.episodes):
        schedule = Schedule(core, obj_id, bar_moving, args.hold, args.switch)
        successes.append(run_episode(env, schedule, seed=args.seed + episode).success)
        lifted += schedule.lifted
        if schedule.switched_at is not None:
            switches.append(schedule.switched_at)
        if bar_moving:
            obj = core.data.xpos[obj_id]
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
    return 0


def push_right(args: argparse.Namespace, primitives: dict[str, list[str]], env: gym.Env, core: Any) -> int:
    """Ant Push with both ants on their "right" skill (``ant0/right``, Modular: ``ant0/right-zfree``) for whole episodes."""
    chosen = {agent: right_skill(names) for agent, names in primitives.items()}
    right = np.array([primitives[agent].index(name) for agent, name in chosen.items()])
    rows = [ant_push_outcome(run_episode(env, lambda _: right, seed=args.seed + k), core) for k in range(args.episodes)]
    print(f"{args.env}: both ants right ({', '.join(chosen.values())}), z = 0, {args.episodes} episodes")
    print_rates(rows)
    return 0


def right_skill(names: Sequence[str]) -> str:
    """The primitive of an ant's skill list that walks right (+x): ``ant0/right``, ``ant/right-div0``, ..."""
    right = ("right", *(f"right{suffix}" for suffix in SUFFIXES))
    for name in names:
        if str(name).rsplit("/", 1)[-1] in right:
            return str(name)
    raise ValueError(f"No right primitive among {list(names)}")


if __name__ == "__main__":
    sys.exit(main())
