"""
Time SACSBD against stock SAC on the same env with the same networks, per env step, in one run; then the frozen
inference path of a primitive against ``model.predict``. Prints the figures and their ratios.

    python benchmarks/bench_sac_sbd.py [--env JacoPick-v0] [--steps 3000] [--repeats 2]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC

import sb3_sbd
from sb3_sbd.policies.sac_policy import DEFAULT_NET_ARCH

PAPER = dict(learning_rate=3e-4, batch_size=256, gamma=0.99, tau=0.005, train_freq=(1, "episode"), gradient_steps=50)


def time_training(algo: str, env_id: str, steps: int, seed: int, discriminator_steps: float = 1.0) -> float:
    """Seconds per env step of ``learn(steps)``, learning from the start (after one batch of random steps)."""
    kwargs = dict(PAPER, learning_starts=256, buffer_size=steps, seed=seed, device="cpu")
    if algo == "sac":
        model = SAC("MlpPolicy", env_id, policy_kwargs={"net_arch": DEFAULT_NET_ARCH}, **kwargs)
    else:
        model = sb3_sbd.SACSBD(
            "MlpPolicy", env_id, diversity_coef=0.1, discriminator_gradient_steps=discriminator_steps, **kwargs
        )
    start = time.perf_counter()
    model.learn(steps)
    return (time.perf_counter() - start) / steps


def time_inference(env_id: str, calls: int) -> tuple[float, float]:
    model = sb3_sbd.SACSBD("MlpPolicy", env_id, seed=0)
    primitive = sb3_sbd.FrozenPrimitive.from_model(model)
    obs = model.observation_space.sample()
    z = np.zeros(model.latent_dim, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(calls):
        model.predict(obs, state=z, deterministic=True)
    predict = (time.perf_counter() - start) / calls
    start = time.perf_counter()
    for _ in range(calls):
        primitive.act(obs, z)
    frozen = (time.perf_counter() - start) / calls
    return predict, frozen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="JacoPick-v0", help="env id (default JacoPick-v0)")
    parser.add_argument("--steps", type=int, default=3000, help="env steps per timed run")
    parser.add_argument("--repeats", type=int, default=2, help="alternating runs of each algorithm")
    parser.add_argument("--calls", type=int, default=5000, help="inference calls timed")
    parser.add_argument(
        "--discriminator-gradient-steps", type=float, default=1.0, help="SACSBD's discriminator updates per SAC update"
    )
    args = parser.parse_args()
    th.set_num_threads(1)
    gym.make(args.env).close()  # fail early on a wrong id

    times: dict[str, list[float]] = {"sac": [], "sac_sbd": []}
    for repeat in range(args.repeats):
        for algo in ("sac", "sac_sbd"):
            times[algo].append(time_training(algo, args.env, args.steps, repeat, args.discriminator_gradient_steps))
    sac, sbd = min(times["sac"]), min(times["sac_sbd"])
    print(f"env {args.env}, {args.steps} steps, best of {args.repeats}, torch threads 1, ", end="")
    print(f"discriminator_gradient_steps={args.discriminator_gradient_steps}")
    print(f"SAC     {sac * 1e3:.3f} ms/step")
    print(f"SACSBD  {sbd * 1e3:.3f} ms/step")
    print(f"ratio SACSBD / SAC = {sbd / sac:.3f}  (goal <= 1.05)")
    predict, frozen = time_inference(args.env, args.calls)
    print(f"model.predict {predict * 1e6:.1f} us/call, FrozenPrimitive.act {frozen * 1e6:.1f} us/call")
    print(f"speed-up of the frozen path {predict / frozen:.1f}x")


if __name__ == "__main__":
    main()
