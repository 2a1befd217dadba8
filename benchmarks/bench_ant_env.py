"""
Throughput and stability of the Ant envs.

Prints env steps per second of ``AntMove-v0`` and ``AntPush-v0`` (the unwrapped env, random actions) against raw
``mujoco.mj_step`` on the same compiled model (5 physics steps = one env step), then runs random-policy episodes
of 200 steps and counts NaN observations, unstable steps and MuJoCo warnings.

Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_ant_env.py [--steps 4000] [--repeats 3] [--episodes 100]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import sb3_sbd  # noqa: F401  (registers the ids)

ENV_IDS = ("AntMove-v0", "AntPush-v0")


def env_steps_per_second(env_id: str, n_steps: int, repeats: int) -> tuple[float, float]:
    """
    (env steps/s of the unwrapped env, env-step equivalents/s of raw mj_step on its model), the best of
    ``repeats`` alternating runs. Both replay the same actions from the same start state and restart from it
    when an ant falls, so they simulate the same trajectory.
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
            if not all(0.2 <= data.qpos[z] <= 1.0 for z in heights):
                data.qpos[:], data.qvel[:] = start_qpos, start_qvel
        return n_steps / (time.perf_counter() - start)

    rates = [(run_env(), run_raw()) for _ in range(repeats)]
    env.close()
    return max(r[0] for r in rates), max(r[1] for r in rates)


def stability(env_id: str, n_episodes: int, n_steps: int = 200) -> dict[str, float]:
    """
    Random-policy episodes of ``n_steps`` steps each, run on through falls (a fallen, tumbling ant is the
    hardest case for the contacts): NaN observations, unstable steps, MuJoCo warnings, episodes with a fall.
    """
    env = gym.make(env_id).unwrapped
    env.action_space.seed(0)
    nan_obs = unstable = warnings = falls = 0
    for episode in range(n_episodes):
        env.reset(seed=episode)
        fell = False
        for _ in range(n_steps):
            obs, _, terminated, _, info = env.step(env.action_space.sample())
            nan_obs += int(not np.isfinite(obs).all())
            unstable += int(info["physics_unstable"])
            fell = fell or terminated
        falls += int(fell)
        warnings += int(env.data.warning.number.sum())
    env.close()
    return {
        "episodes": n_episodes,
        "steps": n_episodes * n_steps,
        "episodes_with_a_fall": falls,
        "nan_obs": nan_obs,
        "unstable_steps": unstable,
        "mujoco_warnings": warnings,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--steps", type=int, default=4000, help="env steps per throughput measurement")
    parser.add_argument("--repeats", type=int, default=3, help="throughput runs per env; the best is printed")
    parser.add_argument("--episodes", type=int, default=100, help="random-policy episodes per env (0: skip)")
    args = parser.parse_args()
    print(f"mujoco {mujoco.__version__}, gymnasium {gym.__version__}, {args.steps} steps per run, best of {args.repeats}")
    print(f"{'env':<12} {'env steps/s':>12} {'raw mj_step (x5)/s':>19} {'env / raw':>10}")
    for env_id in ENV_IDS:
        env_rate, raw_rate = env_steps_per_second(env_id, args.steps, args.repeats)
        print(f"{env_id:<12} {env_rate:>12,.0f} {raw_rate:>19,.0f} {env_rate / raw_rate:>10.2f}")
    if args.episodes == 0:
        return
    print(f"\nrandom policy, {args.episodes} episodes of 200 steps, run on through falls")
    for env_id in ENV_IDS:
        result = stability(env_id, args.episodes)
        print(f"{env_id:<12} " + ", ".join(f"{k} {v:g}" for k, v in result.items()))


if __name__ == "__main__":
    main()
