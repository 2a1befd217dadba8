"""
Throughput of the Jaco envs: env steps/s and the ratio env step / (frame_skip x raw ``mj_step``).

Each episode of a random-action rollout is run twice from the same start, back to back: once through the env's
``step`` (unwrapped) and once as raw ``mj_step(model, data, nstep=frame_skip)`` calls with the same actions, so
both see the same contacts and the same load of a shared machine. Through ``gym.make``'s wrappers is timed on a
separate rollout. Run with one thread: ``OMP_NUM_THREADS=1 python benchmarks/bench_jaco_env.py``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import sb3_sbd  # noqa: F401  (registers the env ids)

IDS = (
    "JacoPick-v0",
    "JacoPlaceCenter-v0",
    "JacoPlaceTowardsArm-v0",
    "JacoPush-v0",
    "JacoPickPushPlace-v0",
    "JacoBarMoving-v0",
)


def bench(env_id: str, episodes: int, seed: int = 0) -> tuple[float, float, float]:
    """Return (env steps/s unwrapped, env steps/s through gym.make's wrappers, ratio env / raw)."""
    env = gym.make(env_id)
    core = env.unwrapped
    model, data = core.model, core.data
    horizon = env.spec.max_episode_steps
    rng = np.random.default_rng(seed)
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.zeros(mujoco.mj_stateSize(model, kind))
    t_env = t_raw = 0.0
    steps = 0
    for episode in range(episodes):
        core.reset(seed=seed + episode)
        mujoco.mj_getState(model, data, start, kind)
        actions = rng.uniform(-1, 1, size=(horizon, *env.action_space.shape))
        n, tic = 0, time.perf_counter()
        for action in actions:
            n += 1
            _, _, terminated, truncated, _ = core.step(action)
            if terminated or truncated:
                break
        t_env += time.perf_counter() - tic
        mujoco.mj_setState(model, data, start, kind)
        tic = time.perf_counter()
        for action in actions[:n]:
            core._ctrl[:] = action
            mujoco.mj_step(model, data, nstep=core.frame_skip)
        t_raw += time.perf_counter() - tic
        steps += n
    wrapped_steps, tic = 0, time.perf_counter()
    env.reset(seed=seed)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        wrapped_steps += 1
        if terminated or truncated:
            env.reset()
    t_wrapped = time.perf_counter() - tic
    env.close()
    return steps / t_env, wrapped_steps / t_wrapped, t_env / t_raw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3, help="the median of this many runs is printed")
    args = parser.parse_args()
    print(f"{'env':24s} {'steps/s':>9s} {'wrapped':>9s} {'ratio':>6s}")
    for env_id in IDS:
        runs = sorted((bench(env_id, args.episodes) for _ in range(args.repeats)), key=lambda r: r[2])
        middle = runs[len(runs) // 2]
        print(f"{env_id:24s} {middle[0]:9.0f} {middle[1]:9.0f} {middle[2]:6.2f}")


if __name__ == "__main__":
    main()
