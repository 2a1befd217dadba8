"""
Every env's step through ``gym.make`` (its wrappers included) against the physics under it, ``frame_skip`` raw
``mj_step`` calls: the time per env step of each and their ratio. Target (issue 24): ratio <= 1.3.

Each episode of a random-action rollout runs twice from the same start state: once through ``env.step`` (the
``gym.make`` env), once as ``mj_step(model, data, nstep=frame_skip)`` from the same state with the ctrl vectors the
env wrote at each step (recorded in a first, untimed pass), so both see the same contacts. The two alternate which
goes first, episode by episode, so that the load of a shared machine falls on both alike; each env's figure is the
median over ``--rounds`` rounds of ``--episodes`` episodes. Times are CPU times of this process
(``time.process_time``, which other processes disturb less than wall-clock time) around each episode's loop of
steps, resets excluded.

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/bench_envs.py [--env JacoPick-v0 ...] [--rounds 5] [--episodes 2]
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import mujoco
import numpy as np

from sb3_sbd.envs import ENV_IDS


def time_episode(env: gym.Env, seed: int, rng: np.random.Generator, env_first: bool) -> tuple[float, float, int]:
    """CPU seconds in ``env.step`` and in the raw physics over one episode, and its number of steps."""
    core = env.unwrapped
    model, data = core.model, core.data
    horizon = env.spec.max_episode_steps
    actions = rng.uniform(-1.0, 1.0, size=(horizon, *env.action_space.shape)).astype(np.float32)
    # an untimed pass through the env: the episode's length and the ctrl vectors the env writes
    env.reset(seed=seed)
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.empty(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, start, kind)
    controls = []
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        controls.append(data.ctrl.copy())
        if terminated or truncated:
            break
    actions = actions[: len(controls)]

    def run_env() -> float:
        env.reset(seed=seed)
        tic = time.process_time()
        for action in actions:
            env.step(action)
        return time.process_time() - tic

    def run_raw() -> float:
        mujoco.mj_setState(model, data, start, kind)
        tic = time.process_time()
        for ctrl in controls:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep=core.frame_skip)
        return time.process_time() - tic

    if env_first:
        t_env = run_env()
        t_raw = run_raw()
    else:
        t_raw = run_raw()
        t_env = run_env()
    return t_env, t_raw, len(controls)


def bench(env_id: str, rounds: int, episodes: int) -> tuple[float, float, float]:
    """Median over rounds of (env step seconds, raw physics seconds per env step, ratio)."""
    env = gym.make(env_id)
    rng = np.random.default_rng(0)
    per_round = []
    for r in range(rounds):
        t_env = t_raw = 0.0
        steps = 0
        for e in range(episodes):
            a, b, n = time_episode(env, seed=1000 * r + e, rng=rng, env_first=(r + e) % 2 == 0)
            t_env, t_raw, steps = t_env + a, t_raw + b, steps + n
        per_round.append((t_env / steps, t_raw / steps, t_env / t_raw))
    env.close()
    env_s, raw_s, ratio = (float(np.median(column)) for column in zip(*per_round, strict=True))
    return env_s, raw_s, ratio


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", nargs="*", default=list(ENV_IDS), help="env ids (default: all)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds per env (the median counts)")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per round")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores, OMP_NUM_THREADS="
          f"{os.environ.get('OMP_NUM_THREADS', 'unset')}")  # fmt: skip
    print(f"{'env':<24}{'gym.make step':>15}{'physics':>12}{'ratio':>8}")
    for env_id in args.env:
        env_s, raw_s, ratio = bench(env_id, args.rounds, args.episodes)
        print(f"{env_id:<24}{env_s * 1e6:>12.1f} us{raw_s * 1e6:>9.1f} us{ratio:>8.2f}", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
