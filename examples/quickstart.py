"""
Train a SAC-SBD primitive with ``sb3_sbd.SACSBD``, steer its behaviour with z, and freeze it for composition: the
README's quick start in Python, as a script. The default is tiny (2,000 steps, well under a minute): it shows the
API, not a trained skill (examples/train_primitive.py trains one as the shipped primitives were).

    python examples/quickstart.py
    python examples/quickstart.py --timesteps 100000      # a longer run
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor

import sb3_sbd  # registers the env ids
from sb3_sbd.common.progress import ProgressLog


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip())
    parser.add_argument("--env", default="JacoPick-v0", help="the primitive's env")
    parser.add_argument("--timesteps", type=int, default=2_000, help="env steps of training")
    parser.add_argument("--eval-episodes", type=int, default=5, help="deterministic evaluation episodes, z ~ N(0, I) each")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("logs/quickstart"), help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    # the paper's diversity for a pick (0.1 for the other skills); 50 gradient steps after every episode
    model = sb3_sbd.SACSBD(
        "MlpPolicy", args.env, diversity_coef=0.01, train_freq=(1, "episode"), gradient_steps=50, seed=args.seed
    )
    model.learn(args.timesteps, callback=ProgressLog(prefix="  training: "))
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "model.zip")

    # z is the recurrent state of predict(): a fixed z gives one behaviour of the skill
    env = gym.make(args.env)
    obs, _ = env.reset(seed=args.seed)
    action, z = model.predict(obs, deterministic=True)  # draws z ~ N(0, I)
    same, _ = model.predict(obs, state=z, deterministic=True)  # keeps it
    other, _ = model.predict(obs, state=-z, deterministic=True)  # another behaviour
    print(f"one observation, z kept: same action {np.allclose(action, same)}; z negated: actions differ by "
          f"{np.abs(action - other).max():.3f}")  # fmt: skip

    # composition calls a frozen primitive every step: the actor only, in NumPy, deterministic
    primitive = sb3_sbd.FrozenPrimitive.load(args.out / "model.zip")
    print(f"frozen primitive {primitive}: acts as the model up to {np.abs(primitive.act(obs, z) - action).max():.1e}")
    primitive.save(args.out / "primitive.npz")

    result = sb3_sbd.evaluate_success(model, Monitor(env), n_eval_episodes=args.eval_episodes)
    print(f"success rate: {result}")
    print(f"made: {args.out / 'model.zip'} (SACSBD.load), {args.out / 'primitive.npz'} (FrozenPrimitive.load)")
    if args.env == "JacoPick-v0":
        skills = f"--primitive right={args.out / 'primitive.npz'} --primitive right=jaco/place-center"
        print(f"next: python examples/compose.py {skills} --primitive left=jaco/push-left   # Pick-Push-Place with it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
