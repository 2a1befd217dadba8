"""
Throughput, random-policy falls and flips, random-policy return per reward term, and stability of the Ant envs.

Prints, as Markdown tables:

- ``speed``: env steps per second of the unwrapped env (random actions) against raw ``mujoco.mj_step`` on the same
  compiled model (``frame_skip`` physics steps = one env step);
- ``falls``: uniform random actions for 200 steps, per env: the share of episodes in which a torso height left
  the healthy range [0.35, 0.9] (a fall) and in which a torso turned upside down (its up axis below the
  horizontal), once with the height cut-off (the episode ends as the env ends it) and once without (200 steps,
  terminations ignored);
- ``terms``: the mean episode sum of every reward term under uniform random actions (episodes end as the env
  ends them);
- ``scripted``: the scripted push of :mod:`sb3_sbd.envs.ant.scripted` (open loop, and closed on the box's turn) on
  ``AntPush-v0``: success, falls, how far the box moved, its heading at the end;
- ``stability``: random-policy episodes run on through falls: NaN observations, unstable steps, MuJoCo warnings.

Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_ant_env.py [--sections speed falls terms scripted stability]
[--episodes 40] [--scripted-episodes 50]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import sb3_sbd  # noqa: F401  (registers the ids)
from sb3_sbd.common.episodes import run_episode
from sb3_sbd.envs.ant.scripted import ScriptedPush

SPEED_IDS = ("AntMove-v0", "AntPush-v0")
EPISODE_IDS = ("AntMoveUp-v0", "AntMoveDown-v0", "AntMoveLeft-v0", "AntMoveRight-v0", "AntPush-v0")
STEPS = 200


def env_steps_per_second(env_id: str, n_steps: int, repeats: int) -> tuple[float, float]:
    """
    (env steps/s of the unwrapped env, env-step equivalents/s of raw mj_step on its model), the best of ``repeats``
    alternating runs. Both replay the same actions from the same start state and restart from it when the env's
    episode ends, so they simulate about the same trajectory.
    """
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    start_qpos, start_qvel = env.data.qpos.copy(), env.data.qvel.copy()
    heights = [ant.qpos[2] for ant in env.ants]
    actions = np.random.default_rng(0).uniform(-1, 1, (n_steps, *env.action_space.shape))
    model, data = env.model, mujoco.MjData(env.model)

    def run_env() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for action in actions:
            if env.step(action)[2]:
                env.reset(seed=0)
        return n_steps / (time.perf_counter() - start)

    def run_raw() -> float:
        data.qpos[:], data.qvel[:] = start_qpos, start_qvel
        start = time.perf_counter()
        for action in actions:
            data.ctrl[:] = action
            mujoco.mj_step(model, data, nstep=env.frame_skip)
            if not all(0.35 <= data.qpos[z] <= 0.9 for z in heights):
                data.qpos[:], data.qvel[:] = start_qpos, start_qvel
        return n_steps / (time.perf_counter() - start)

    rates = [(run_env(), run_raw()) for _ in range(repeats)]
    env.close()
    return max(r[0] for r in rates), max(r[1] for r in rates)


def random_episode(env: gym.Env, seed: int, cut_off: bool) -> tuple[bool, bool, bool, dict[str, float], int]:
    """
    One episode of uniform random actions on the unwrapped ``env``: (a torso left the healthy height range, a torso
    turned upside down, a torso is upside down at the end, the episode sum of each reward term, the episode length).
    With ``cut_off`` the episode ends when the env terminates it; without, it runs 200 steps whatever happens.
    """
    core = env.unwrapped
    core.reset(seed=seed)
    core.action_space.seed(seed)
    fell = flipped = False
    sums = dict.fromkeys(core.reward_terms, 0.0)
    length = 0
    while length < STEPS:
        _, _, terminated, truncated, info = core.step(core.action_space.sample())
        length += 1
        for name in sums:
            sums[name] += info[name]
        fell = fell or not core.is_healthy()
        flipped = flipped or any(ant.upright(core.data) < 0.0 for ant in core.ants)
        if cut_off and (terminated or truncated):
            break
    return fell, flipped, any(ant.upright(core.data) < 0.0 for ant in core.ants), sums, length


def falls_table(episodes: int) -> None:
    print(f"\nuniform random actions, {episodes} episodes of up to {STEPS} steps (seeds 0-{episodes - 1})")
    print("| env | fell, cut-off | upside down, cut-off | mean length, cut-off | fell, no cut-off | upside down, no cut-off "
          "| upside down at step 200, no cut-off |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for env_id in EPISODE_IDS:
        env = gym.make(env_id)
        with_cut = [random_episode(env, seed, cut_off=True) for seed in range(episodes)]
        without = [random_episode(env, seed, cut_off=False) for seed in range(episodes)]
        row = [
            f"{sum(r[0] for r in with_cut)}/{episodes}",
            f"{sum(r[1] for r in with_cut)}/{episodes}",
            f"{np.mean([r[4] for r in with_cut]):.0f}",
            f"{sum(r[0] for r in without)}/{episodes}",
            f"{sum(r[1] for r in without)}/{episodes}",
            f"{sum(r[2] for r in without)}/{episodes}",
        ]
        print(f"| {env_id} | " + " | ".join(row) + " |")
        env.close()


def terms_table(episodes: int) -> None:
    print(f"\nuniform random actions, mean episode sum per reward term, {episodes} episodes (seeds 0-{episodes - 1})")
    for env_id in EPISODE_IDS:
        env = gym.make(env_id)
        runs = [random_episode(env, seed, cut_off=True) for seed in range(episodes)]
        sums = {name: np.array([run[3][name] for run in runs]) for name in env.unwrapped.reward_terms}
        total = np.sum(list(sums.values()), axis=0)
        print(f"\n{env_id} (mean length {np.mean([run[4] for run in runs]):.0f} steps)\n")
        print("| term | mean | std |")
        print("| --- | --- | --- |")
        for name, values in sums.items():
            print(f"| `{name}` | {values.mean():.3f} | {values.std():.3f} |")
        print(f"| return | {total.mean():.3f} | {total.std():.3f} |")
        env.close()


def scripted_table(episodes: int) -> None:
    print(f"\nscripted push on AntPush-v0, {episodes} episodes (seeds 0-{episodes - 1})")
    print("| controller | success | an ant fell | box moved along x (m): mean, min, max | box off the y axis (m), mean | "
          "heading cos at the end, min | mean length |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    env = gym.make("AntPush-v0")
    core = env.unwrapped
    for name, balance in (("open loop", 0.0), ("heading balance 2", 2.0)):
        controller = ScriptedPush(balance)

        def act(_observation: np.ndarray, controller: ScriptedPush = controller) -> np.ndarray:
            return controller(core)  # it reads the simulator state

        runs = []
        for seed in range(episodes):
            episode = run_episode(env, act, seed)
            info = episode.infos[-1]
            runs.append(
                (
                    info["is_success"],
                    info["reward_fall"] < 0,
                    *info["box_displacement"],
                    info["box_heading_cos"],
                    episode.length,
                )
            )
        success, fell, moved, off, heading, length = (np.array(column) for column in zip(*runs, strict=True))
        print(f"| {name} | {success.sum()}/{episodes} | {fell.sum()}/{episodes} | {moved.mean():.2f}, {moved.min():.2f}, "
              f"{moved.max():.2f} | {np.abs(off).mean():.2f} | {heading.min():.3f} | {length.mean():.0f} |")  # fmt: skip
    env.close()


def stability(env_id: str, n_episodes: int) -> dict[str, float]:
    """Random-policy episodes of 200 steps run on through falls: NaN observations, unstable steps, MuJoCo warnings."""
    env = gym.make(env_id).unwrapped
    env.action_space.seed(0)
    nan_obs = unstable = warnings = 0
    for episode in range(n_episodes):
        env.reset(seed=episode)
        for _ in range(STEPS):
            obs, _, _, _, info = env.step(env.action_space.sample())
            nan_obs += int(not np.isfinite(obs).all())
            unstable += int(info["physics_unstable"])
        warnings += int(env.data.warning.number.sum())
    env.close()
    return {"episodes": n_episodes, "steps": n_episodes * STEPS, "nan_obs": nan_obs, "unstable_steps": unstable,
            "mujoco_warnings": warnings}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--sections", nargs="+", default=["speed", "falls", "terms", "scripted", "stability"])
    parser.add_argument("--steps", type=int, default=4000, help="env steps per throughput measurement")
    parser.add_argument("--repeats", type=int, default=3, help="throughput runs per env; the best is printed")
    parser.add_argument("--episodes", type=int, default=40, help="random-policy episodes per env")
    parser.add_argument("--scripted-episodes", type=int, default=50, help="scripted-push episodes per controller")
    args = parser.parse_args()
    print(f"mujoco {mujoco.__version__}, gymnasium {gym.__version__}")
    if "speed" in args.sections:
        print(f"\n{args.steps} steps per run, best of {args.repeats}")
        print("| env | env steps/s | raw mj_step (x frame_skip) /s | env / raw |")
        print("| --- | --- | --- | --- |")
        for env_id in SPEED_IDS:
            env_rate, raw_rate = env_steps_per_second(env_id, args.steps, args.repeats)
            print(f"| {env_id} | {env_rate:,.0f} | {raw_rate:,.0f} | {env_rate / raw_rate:.2f} |")
    if "falls" in args.sections:
        falls_table(args.episodes)
    if "terms" in args.sections:
        terms_table(args.episodes)
    if "scripted" in args.sections:
        scripted_table(args.scripted_episodes)
    if "stability" in args.sections:
        print(f"\nrandom policy, {args.episodes} episodes of {STEPS} steps, run on through falls")
        for env_id in SPEED_IDS:
            print(f"{env_id}: " + ", ".join(f"{k} {v:g}" for k, v in stability(env_id, args.episodes).items()))


if __name__ == "__main__":
    main()
