"""
Train one SAC-SBD primitive in Python, evaluate it, and save it as a model (to inspect or train on) and as a frozen
primitive (the .npz that composition loads).

The settings are those the shipped Jaco primitives were trained with (hyperparams/sac_sbd_demos.yml: the paper's
Table 3 plus scripted demonstrations, behavior cloning and anchoring, see docs/sac_sbd.md). ``--controller none``
trains with the paper's settings alone (hyperparams/sac_sbd.yml), as for the Ant primitives or an env without a
script. ``bash examples/train_primitives.sh`` trains all eight Jaco primitives through RL Zoo.

    python examples/train_primitive.py                  # JacoPick-v0 (right arm), 10,000 steps
    python examples/train_primitive.py --env JacoPush-v0 --controller sb3_sbd.envs.jaco.scripted.ScriptedPush \\
        --diversity-coef 0.1 --timesteps 30000
    python examples/train_primitive.py --env AntMoveUp-v0 --controller none --diversity-coef 0.1 --timesteps 500000
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor

import sb3_sbd
from sb3_sbd.demonstrations import DemonstrationCallback
from sb3_sbd.progress import ProgressLog


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip())
    parser.add_argument(
        "--env", default="JacoPick-v0", help="the primitive's env (default arm: right for pick, left for push)"
    )
    parser.add_argument(
        "--controller",
        default="sb3_sbd.envs.jaco.scripted.ScriptedPick",
        help="scripted controller of the demonstrations (dotted path), or 'none' for the paper's recipe alone",
    )
    parser.add_argument("--diversity-coef", type=float, default=0.01, help="diversity bonus (paper: 0.01 pick, 0.1 others)")
    parser.add_argument("--timesteps", type=int, default=10_000, help="env steps of SAC (demonstrations not counted)")
    parser.add_argument("--eval-episodes", type=int, default=20, help="deterministic evaluation episodes, z ~ N(0, I) each")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=None, help="output folder (default: logs/primitive/<env>)")
    args = parser.parse_args(argv)
    out = args.out or pathlib.Path("logs") / "primitive" / args.env
    out.mkdir(parents=True, exist_ok=True)

    demonstrations = args.controller != "none"
    model = sb3_sbd.SACSBD(
        "MlpPolicy",
        args.env,
        learning_rate=3e-5 if demonstrations else 3e-4,  # a cloned grasp breaks at the paper's 3e-4 (docs/results.md)
        batch_size=256,
        buffer_size=100_000,
        learning_starts=0 if demonstrations else 1000,  # SB3 acts at random before learning_starts
        train_freq=(1, "episode"),
        gradient_steps=50,
        diversity_coef=args.diversity_coef,
        seed=args.seed,
        device="cpu",
    )
    callbacks = [ProgressLog(prefix="  training: ")]
    if demonstrations:
        demos = DemonstrationCallback(
            args.controller, episodes=200, noise_std=0.2, bc_steps=3000, bc_anchor_steps=50, seed=args.seed, verbose=1
        )
        callbacks.insert(0, demos)
    print(
        f"SAC-SBD on {args.env}, {args.timesteps:,} steps"
        + (f", demonstrations of {args.controller}" if demonstrations else "")
    )
    model.learn(args.timesteps, callback=callbacks)
    model.save(out / "model.zip")
    primitive = sb3_sbd.FrozenPrimitive.from_model(model, metadata={"env_id": args.env, "env_kwargs": {}})
    primitive.save(out / "primitive.npz")

    print(f"evaluating {args.eval_episodes} deterministic episodes ...")
    result = sb3_sbd.evaluate_success(model, Monitor(gym.make(args.env)), n_eval_episodes=args.eval_episodes)
    print(f"success rate: {result}")
    print(
        f"made: {out / 'model.zip'} (SACSBD.load), {out / 'primitive.npz'} (FrozenPrimitive.load; composition takes its path)"
    )
    if args.env == "JacoPick-v0":
        skills = (
            f"--primitive right={out / 'primitive.npz'} --primitive right=jaco/place-center --primitive left=jaco/push-left"
        )
        print(f"next: python examples/compose.py {skills}   # Pick-Push-Place with this pick")
    return 0


if __name__ == "__main__":
    sys.exit(main())
