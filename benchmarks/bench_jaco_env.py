"""
Throughput of the Jaco envs: env steps/s and the ratio env step / (frame_skip x raw ``mj_step``).

Each env runs a random-action rollout (resetting at episode ends); the same actions are then replayed
as raw ``mj_step(model, data, nstep=frame_skip)`` calls from the same start states, so both runs see
the same contacts. Run with one thread: ``OMP_NUM_THREADS=1 python benchmarks/bench_jaco_env.py``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import sb3_sbd  # noqa: F401  (registers the env ids)

IDS = ("JacoPick-v0", "JacoPlaceCenter-v0", "JacoPush-v0", "JacoPickPushPlace-v0", "JacoBarMoving-v0")


def bench(env_id: str, steps: int, seed: int = 0) -> tuple[float, float, float]:
    """Return (env steps/s unwrapped, env steps/s through gym.make's wrappers, ratio)."""
    env = gym.make(env_id)
    core = env.unwrapped
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(steps, *env.action_space.shape))
    horizon = env.spec.max_episode_steps

    def rollout(step_fn) -> float:
        env.reset(seed=seed)
        start = time.perf_counter()
        for i, action in enumerate(actions):
            if i and i % horizon == 0:
                env.reset(seed=seed + i)
            step_fn(action)
        return time.perf_counter() - start

    def raw(action: np.ndarray) -> None:
        core._ctrl[:] = action
        mujoco.mj_step(core.model, core.data, nstep=core.frame_skip)

    # Time resets separately and subtract them, so the figures compare stepping only.
    env.reset(seed=seed)
    n_resets = (steps - 1) // horizon
    t0 = time.perf_counter()
    for i in range(n_resets):
        env.reset(seed=seed + i)
    reset_time = time.perf_counter() - t0

    t_raw = rollout(raw) - reset_time
    t_env = rollout(core.step) - reset_time
    t_wrapped = rollout(lambda a: env.step(a)) - reset_time
    env.close()
    return steps / t_env, steps / t_wrapped, t_env / t_raw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs (a shared machine is noisy)")
    args = parser.parse_args()
    print(f"{'env':24s} {'steps/s':>9s} {'wrapped':>9s} {'ratio':>6s}")
    for env_id in IDS:
        runs = [bench(env_id, args.steps) for _ in range(args.repeats)]
        best = min(runs, key=lambda r: r[2])
        print(f"{env_id:24s} {best[0]:9.0f} {best[1]:9.0f} {best[2]:6.2f}")


if __name__ == "__main__":
    main()
