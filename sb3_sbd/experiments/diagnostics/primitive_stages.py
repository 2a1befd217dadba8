"""
Which stage of a Jaco primitive fails: run a saved SACSBD model (or checkpoints of one run) deterministically and
print, per model, the mean over episodes of the closest grip-object distance (reach), the largest lift of the
object, the final grip-object distance, the final object-goal distance where the task has a goal, and the success
rate, then the share of episodes whose grip came within 4 cm of the object and that lifted it more than 2 cm.
The object is the block (pick, place) or the container (push).

    python -m sb3_sbd primitive_stages runs/primitives/pick-right/sac_sbd/JacoPick-v0_1/checkpoint_*_steps.zip --episodes 10
"""

from __future__ import annotations

import argparse
import math
import pathlib
import re
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_sbd
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.episodes import predictor_policy, run_episode
from sb3_sbd.experiments.ship import run_facts


def episode_stages(model: sb3_sbd.SACSBD, env: gym.Env, object_id: int, seed: int) -> list[float]:
    """Closest and final grip-object distance, largest lift, final object-goal xy distance, success of one episode."""
    core: Any = env.unwrapped  # the task's simulator state and goals, which gym.Env does not declare
    policy = predictor_policy(model, state=np.random.default_rng(seed).standard_normal(model.latent_dim))
    heights: list[float] = []  # the first one right after the reset
    reaches: list[float] = []

    def act(obs: np.ndarray) -> np.ndarray:
        if not heights:
            heights.append(float(core.data.xpos[object_id][2]))
        return policy(obs)

    def measure(_info: dict) -> None:
        heights.append(float(core.data.xpos[object_id][2]))
        reaches.append(math.dist(core._grip, core.data.xpos[object_id]))

    episode = run_episode(env, act, seed, on_step=measure)
    goal = getattr(core, "goal", getattr(core, "destination", None))
    goal_distance = math.dist(core.data.xpos[object_id][:2], goal[:2]) if goal is not None else math.nan
    return [min(reaches), max(heights) - heights[0], reaches[-1], goal_distance, float(episode.success)]


def stages(model: sb3_sbd.SACSBD, env: gym.Env, episodes: int, seed: int) -> dict[str, float]:
    core: Any = env.unwrapped  # the task's simulator state and goals, which gym.Env does not declare
    object_id = core.model.body("container" if hasattr(core, "destination") else "block").id
    rows = np.array([episode_stages(model, env, object_id, seed + episode) for episode in range(episodes)])
    names = ("closest_reach_m", "max_lift_m", "final_reach_m", "final_goal_xy_m", "success")
    means = dict(zip(names, rows.mean(axis=0), strict=True))
    # shares of episodes that reached (JacoPick's 4 cm reach switch) and lifted the object 2 cm (its in-air test)
    return {**means, "reached_share": float(np.mean(rows[:, 0] < 0.04)), "lifted_share": float(np.mean(rows[:, 1] > 0.02))}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd primitive_stages", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("models", nargs="+", type=pathlib.Path, help="SACSBD zips of one RL Zoo run (final or checkpoints)")
    parser.add_argument("--episodes", type=positive_int, default=10, help="deterministic episodes per model")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (and of its z)")
    args = parser.parse_args(argv)
    # env id and kwargs from the run folder; naming a model file lets a run that is still training be probed
    facts = run_facts(args.models[0].parent, args.models[0].name)
    env = gym.make(facts["env_id"], **facts["env_kwargs"])
    print(f"{facts['env_id']} {facts['env_kwargs'] or ''}")
    columns = ("closest reach (m)", "max lift (m)", "final reach (m)", "final goal xy (m)", "success", "reached < 4 cm")
    print("| model | " + " | ".join(columns) + " | lifted > 2 cm |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    steps = {path: int(m.group(1)) if (m := re.search(r"_(\d+)_steps", path.name)) else math.inf for path in args.models}
    for path in sorted(args.models, key=steps.__getitem__):
        row = stages(sb3_sbd.SACSBD.load(path, device="cpu"), env, args.episodes, args.seed)
        print(f"| {path.name} | " + " | ".join(f"{value:.3f}" for value in row.values()) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
