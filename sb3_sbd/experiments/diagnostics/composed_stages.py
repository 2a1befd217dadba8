"""
Which stage of a composed task fails: run a trained meta policy (an RL Zoo run of `python -m sb3_sbd methods train
modular-sbd|modular <task>`) deterministically and print, over the episodes, how often each stage was reached and
what the agents did. Pick-Push-Place: block lifted 5 cm, container pushed within 4 cm of its destination, block
touching the container's inside floor at the end (the success test's contact; the container is 26 cm wide), success;
Bar-Moving: bar lifted 7 cm, moved within 4 cm of the target in xy, success; both: episodes with arm-arm contact.
Ant Push: box moved 1 m towards the goal, box turned (final heading cos below the success test's 0.9), each part
within 0.5 m of its goal at the end, which ant lagged (its part farther from its goal at the end), an ant fell,
success. All: the share of steps each agent spent in each skill. With --z-usage (Modular-SBD): whether the meta
policy uses z, i.e. the spread of its chosen z within an episode and its success with z forced to 0 on the same
start states (sb3_sbd.analysis.evaluation.behavior_usage).

    python -m sb3_sbd composed_stages runs/results/modular-sbd/ppo/JacoPickPushPlace-v0_1 --episodes 20
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_sbd  # noqa: F401  (registers the envs)
from sb3_sbd.analysis.evaluation import behavior_usage
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.episodes import Episode, Predictor, predictor_policy, run_episode
from sb3_sbd.envs.jaco import scene
from sb3_sbd.experiments.composed_env import compose
from sb3_sbd.experiments.registry import load_meta_run


def episode_facts(model: Predictor, env: gym.Env, seed: int) -> tuple[dict[str, bool], np.ndarray]:
    """What one deterministic episode of ``model`` in ``env`` reached, and the skills it chose at each step."""
    core: Any = env.unwrapped  # the task's simulator state and goals, which gym.Env does not declare
    facts_of = ant_push_facts if hasattr(core, "ants") else jaco_facts
    facts, episode = facts_of(model, env, core, seed)
    return facts, np.array([info["skills"] for info in episode.infos])


def jaco_facts(model: Predictor, env: gym.Env, core: Any, seed: int) -> tuple[dict[str, bool], Episode]:
    ppp = hasattr(core, "destination")
    obj_id = core.model.body("block" if ppp else "bar").id
    rest = scene.REST_HEIGHT["block" if ppp else "bar"]
    lifts: list[float] = []
    episode = run_episode(env, predictor_policy(model), seed, on_step=lambda _: lifts.append(core.data.xpos[obj_id][2] - rest))
    lift, obj = max(lifts), core.data.xpos[obj_id]
    if ppp:
        container = core.data.xpos[core.model.body("container").id]
        facts = {
            "lifted 5 cm": lift > 0.05,
            "container within 4 cm": math.dist(container[:2], core.destination[:2]) < 0.04,
            "block in container": core.contacts("block_in_container") > 0,
        }
    else:
        facts = {"lifted 7 cm": lift >= 0.07, "moved within 4 cm": math.dist(obj[:2], core.target[:2]) < 0.04}
    contact = any(info.get("arm_contact", False) for info in episode.infos)
    facts |= {"arm-arm contact": contact, "success": episode.success}
    return facts, episode


def ant_push_facts(model: Predictor, env: gym.Env, core: Any, seed: int) -> tuple[dict[str, bool], Episode]:
    episode = run_episode(env, predictor_policy(model), seed)
    return ant_push_outcome(episode, core), episode


def ant_push_outcome(episode: Episode, core: Any) -> dict[str, bool]:
    """What an Ant Push episode reached: the box moved and turned, each part at its goal, a lag, a fall, success."""
    start, last = episode.reset_info, episode.infos[-1]
    parts = last["part_goal_distances"]
    return {
        "box moved 1 m": start["box_goal_distance"] - last["box_goal_distance"] > 1.0,
        "box turned": last["box_heading_cos"] < core.success_cos,
        "part 0 at goal": parts[0] < core.success_distance,
        "part 1 at goal": parts[1] < core.success_distance,
        "ant0 lagged": parts[0] > parts[1],
        "ant fell": any(info["reward_fall"] < 0 for info in episode.infos),
        "success": episode.success,
    }


def print_rates(rows: Sequence[dict[str, bool]]) -> None:
    """A Markdown table of how often each fact held over the episodes."""
    print("| " + " | ".join(rows[0]) + " |")
    print("| " + " | ".join("---" for _ in rows[0]) + " |")
    print("| " + " | ".join(f"{np.mean([row[key] for row in rows]):.2f}" for key in rows[0]) + " |")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd composed_stages", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run_dir", type=pathlib.Path, help="RL Zoo run folder of a meta policy")
    parser.add_argument("--model", help="model file in the run folder (default: the final <env>.zip)")
    parser.add_argument("--episodes", type=positive_int, default=20)
    parser.add_argument("--seed", type=int, default=7000)
    parser.add_argument("--z-usage", action="store_true", help="also evaluate with z = 0 (Modular-SBD runs)")
    args = parser.parse_args(argv)
    env_id, wrapper, model = load_meta_run(args.run_dir, args.model)
    env = compose(env_id, wrapper)  # under a Monitor, as it trained
    rows, skills = [], []
    for episode in range(args.episodes):
        facts, used = episode_facts(model, env, args.seed + episode)
        rows.append(facts)
        skills.append(used)
    print(f"{env_id}, {args.run_dir}, {args.episodes} deterministic episodes")
    print_rates(rows)
    steps = np.concatenate(skills)
    hierarchical = env.get_wrapper_attr("skill_names")
    for agent, names in enumerate(hierarchical):
        shares = ", ".join(f"{name} {np.mean(steps[:, agent] == k):.2f}" for k, name in enumerate(names))
        print(f"agent {agent}: {shares}")
    if args.z_usage:
        # FrozenMetaPolicy.predict takes array observations only (SB3's protocol allows dicts too): this env's are arrays
        print(behavior_usage(model, env, n_eval_episodes=args.episodes, seed=args.seed))  # type: ignore[arg-type]
    return 0


if __name__ == "__main__":
    sys.exit(main())
