"""
Train one SAC-SBD primitive in Python, evaluate it, and save it as a model (to inspect or train on) and as a frozen
primitive (the .npz that composition loads).

The settings are the env's entry in hyperparams/sac_sbd.yml, the paper's recipe (sb3_sbd/experiments/recipes.py), read as
``rl_zoo3 train --algo sac_sbd`` reads them, the env's arguments included (sb3_sbd.experiments.zoo.read_entry). Only the budget
is this example's: 10,000 steps, where the recipe's runs, from scratch, take 300,000 (``bash
examples/train_primitives.sh`` trains the Jaco primitives so, through RL Zoo). ``--demonstrations`` adds scripted
demonstrations, behavior cloning and anchoring with the settings of hyperparams/sac_sbd_demos.yml instead: an option
that removes the diversity (the demonstrations do not depend on z and the anchoring pulls the actor back to them;
docs/sac_sbd.md).

    python examples/train_primitive.py                  # JacoPick-v0 (right arm), 10,000 steps
    python examples/train_primitive.py --env JacoPush-v0 --diversity-coef 0.0 --timesteps 30000   # a Modular twin
    python examples/train_primitive.py --demonstrations sb3_sbd.envs.jaco.scripted.ScriptedPick
    python examples/train_primitive.py --env AntMoveUp-v0 --timesteps 500000
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor

import sb3_sbd
from sb3_sbd.common.progress import ProgressLog
from sb3_sbd.experiments.zoo import hyperparams_dir, read_entry
from sb3_sbd.sac_sbd.demonstrations import DemonstrationCallback


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip())
    parser.add_argument(
        "--env", default="JacoPick-v0", help="the primitive's env (default arm: right for pick, left for push)"
    )
    parser.add_argument(
        "--demonstrations",
        metavar="CONTROLLER",
        help="train with demonstrations of this scripted controller (dotted path), as sac_sbd_demos.yml; no diversity",
    )
    parser.add_argument(
        "--conf",
        type=pathlib.Path,
        help="RL Zoo hyperparameter file (default: sac_sbd.yml; with --demonstrations sac_sbd_demos.yml)",
    )
    parser.add_argument("--diversity-coef", type=float, help="diversity bonus (default: the file's, 0.01 pick, 0.1 others)")
    parser.add_argument("--timesteps", type=int, default=10_000, help="env steps of SAC (demonstrations not counted)")
    parser.add_argument("--eval-episodes", type=int, default=20, help="deterministic evaluation episodes, z ~ N(0, I) each")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=None, help="output folder (default: logs/primitive/<env>)")
    args = parser.parse_args(argv)
    out = args.out or pathlib.Path("logs") / "primitive" / args.env
    out.mkdir(parents=True, exist_ok=True)

    conf = args.conf or hyperparams_dir() / ("sac_sbd_demos.yml" if args.demonstrations else "sac_sbd.yml")
    entry = read_entry(conf, args.env)
    model_kwargs = dict(entry.model_kwargs)
    if args.diversity_coef is not None:
        model_kwargs["diversity_coef"] = args.diversity_coef
    env = Monitor(gym.make(args.env, **entry.env_kwargs), **entry.monitor_kwargs)
    model = sb3_sbd.SACSBD(env=env, seed=args.seed, device="cpu", **model_kwargs)
    # The entry's other callbacks (the checkpoints of a long RL Zoo run) are left out: this run saves once, at its end.
    callbacks: list[BaseCallback] = [ProgressLog(prefix="  training: ")]
    if args.demonstrations:
        demo_kwargs = next((kwargs for name, kwargs in entry.callbacks if name.endswith(".DemonstrationCallback")), {})
        demo_kwargs = {**demo_kwargs, "controller": args.demonstrations, "seed": args.seed}
        callbacks.insert(0, DemonstrationCallback(**demo_kwargs))
    print(f"SAC-SBD on {args.env} with the settings of {conf}, {args.timesteps:,} steps")
    model.learn(args.timesteps, callback=callbacks)
    model.save(out / "model.zip")
    metadata = {"env_id": args.env, "env_kwargs": entry.env_kwargs}
    sb3_sbd.FrozenPrimitive.from_model(model, metadata=metadata).save(out / "primitive.npz")

    print(f"evaluating {args.eval_episodes} deterministic episodes ...")
    eval_env = Monitor(gym.make(args.env, **entry.env_kwargs))
    result = sb3_sbd.evaluate_success(model, eval_env, n_eval_episodes=args.eval_episodes)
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
