"""
Time SACSBD against stock SAC on the same env with the same networks and the reference's schedule (50 gradient
steps after every episode, batch 256, the policy acting from the first step): the time per env step of a whole
``learn()`` and the time per gradient step inside it, the median over interleaved runs (SAC, SACSBD plain, SACSBD,
SAC, ...); then the frozen inference path of a primitive against ``model.predict``. Prints the figures and ratios.
"SACSBD plain" is SACSBD with SB3's way of doing each step: its update written plainly
(``SACSBD._reference_gradient_step``), exploration actions through ``predict``, SB3's default (non-fused) Adam for
actor, critics and entropy coefficient; "SACSBD" is the package's path.
Times are CPU times of this process (``time.process_time``, one torch thread), which other processes on a shared
machine disturb less than wall-clock times.

    nice -n 10 python benchmarks/bench_sac_sbd.py [--env JacoPick-v0] [--steps 1000] [--repeats 15]
"""

from __future__ import annotations

import argparse
import functools
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

import sb3_sbd
from sb3_sbd.sac_sbd.policies import DEFAULT_NET_ARCH

SCHEDULE = dict(
    learning_rate=3e-4, batch_size=256, gamma=0.99, tau=0.005, train_freq=(1, "episode"), gradient_steps=50, learning_starts=0
)


def time_training(algo: str, env_id: str, steps: int, seed: int, sbd_kwargs: dict[str, Any]) -> tuple[float, float]:
    """Seconds per env step of ``learn(steps)`` and seconds per gradient step of its updates."""
    kwargs = dict(SCHEDULE, buffer_size=steps, seed=seed, device="cpu")
    if algo == "sac":
        model: SAC = SAC("MlpPolicy", env_id, policy_kwargs={"net_arch": DEFAULT_NET_ARCH}, **kwargs)
    else:
        model = sb3_sbd.SACSBD("MlpPolicy", env_id, diversity_coef=0.1, **sbd_kwargs, **kwargs)
    if algo == "sac_sbd_plain":
        assert isinstance(model, sb3_sbd.SACSBD)
        model._gradient_step = model._reference_gradient_step  # type: ignore[method-assign]
        model._sample_action = functools.partial(OffPolicyAlgorithm._sample_action, model)  # type: ignore[method-assign]
        optimizers = [model.actor.optimizer, model.critic.optimizer, model.ent_coef_optimizer]
        for group in [group for optimizer in optimizers if optimizer for group in optimizer.param_groups][:-1]:
            group["fused"] = None  # SB3's default; the discriminator's group (the last) was fused before too
    spent = [0.0]
    train = model.train

    def timed_train(gradient_steps: int, batch_size: int) -> None:
        start = time.process_time()
        train(gradient_steps, batch_size)
        spent[0] += time.process_time() - start

    model.train = timed_train  # type: ignore[method-assign]
    start = time.process_time()
    model.learn(steps)
    total = time.process_time() - start
    return total / steps, spent[0] / max(model._n_updates, 1)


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
    parser.add_argument("--steps", type=int, default=1000, help="env steps per timed run")
    parser.add_argument("--repeats", type=int, default=15, help="interleaved runs of each algorithm")
    parser.add_argument("--calls", type=int, default=5000, help="inference calls timed")
    parser.add_argument("--discriminator-gradient-steps", type=float, default=1.0, help="SACSBD's fraction of steps")
    parser.add_argument("--no-normalization", action="store_true", help="SACSBD without input normalisation")
    args = parser.parse_args()
    th.set_num_threads(1)
    gym.make(args.env).close()  # fail early on a wrong id
    sbd_kwargs: dict[str, Any] = {"discriminator_gradient_steps": args.discriminator_gradient_steps}
    if args.no_normalization:
        sbd_kwargs["policy_kwargs"] = {"normalize_observations": False}

    algos = ("sac", "sac_sbd_plain", "sac_sbd")
    per_step: dict[str, list[float]] = {algo: [] for algo in algos}
    per_update: dict[str, list[float]] = {algo: [] for algo in algos}
    for repeat in range(args.repeats):
        for algo in algos:
            step, update = time_training(algo, args.env, args.steps, repeat, sbd_kwargs)
            per_step[algo].append(step)
            per_update[algo].append(update)
    print(f"env {args.env}, {args.steps} env steps per run, median of {args.repeats} interleaved runs, CPU time, 1 thread")
    print(f"networks {DEFAULT_NET_ARCH}, SACSBD {sbd_kwargs}")
    for algo, name in (("sac", "SAC          "), ("sac_sbd_plain", "SACSBD plain "), ("sac_sbd", "SACSBD       ")):
        print(
            f"{name}  {np.median(per_step[algo]) * 1e3:.3f} ms/env step, {np.median(per_update[algo]) * 1e3:.3f} ms/gradient "
            f"step  (runs: {', '.join(f'{t * 1e3:.2f}' for t in per_step[algo])} ms/env step)"
        )
    for algo in ("sac_sbd_plain", "sac_sbd"):
        ratios = np.array(per_step[algo]) / np.array(per_step["sac"])
        print(
            f"ratio {algo} / sac per env step = {np.median(per_step[algo]) / np.median(per_step['sac']):.3f} (median of the "
            f"pairwise ratios {np.median(ratios):.3f}; goal for sac_sbd <= 0.75); per gradient step = "
            f"{np.median(per_update[algo]) / np.median(per_update['sac']):.3f}"
        )
    predict, frozen = time_inference(args.env, args.calls)
    print(f"model.predict {predict * 1e6:.1f} us/call, FrozenPrimitive.act {frozen * 1e6:.1f} us/call")
    print(f"speed-up of the frozen path {predict / frozen:.1f}x")


if __name__ == "__main__":
    main()
