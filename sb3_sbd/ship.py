"""
Ship a trained primitive: evaluate an RL Zoo run of ``sac_sbd``, write its actor and discriminator weights to
``sb3_sbd/assets/primitives/<name>.npz`` and its manifest entry.

    python -m sb3_sbd.ship runs/primitives/sac_sbd/JacoPick-v0_1 --name jaco/pick-right --episodes 100
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import pathlib
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
from stable_baselines3.common.monitor import Monitor

import sb3_sbd
from sb3_sbd.evaluation import evaluate_success
from sb3_sbd.primitives import FrozenPrimitive
from sb3_sbd.sac_sbd import SACSBD
from sb3_sbd.shipped import MANIFEST, PRIMITIVES_DIR, file_sha256, read_manifest
from sb3_sbd.zoo import read_run

VERSIONED = ("stable-baselines3", "gymnasium", "mujoco", "torch", "numpy", "dm-control")


def run_facts(run_dir: pathlib.Path, checkpoint: str | None = None) -> dict[str, Any]:
    """
    Env id, env kwargs, seed, model path, training time and demonstrations of an RL Zoo run folder.

    :param run_dir: the run folder
    :param checkpoint: a model file of the run other than its final one (e.g. ``rl_model_30000_steps.zip``)
    """
    run = read_run(run_dir, checkpoint)
    monitors = sorted(run_dir.glob("*.monitor.csv"))
    seconds = float(pd.read_csv(monitors[0], skiprows=1)["t"].iloc[-1]) if monitors else None
    return {
        "env_id": run.env_id,
        "env_kwargs": run.args.get("env_kwargs") or {},
        "seed": run.args.get("seed"),
        "model": run.model,
        "seconds": seconds,
        "demonstrations": _demonstrations(run.config),
    }


def _demonstrations(config: dict[str, Any]) -> dict[str, Any] | None:
    """The DemonstrationCallback settings of a run's RL Zoo hyperparameters (None if it had none)."""
    for callback in config.get("callback") or []:
        if isinstance(callback, dict) and "sb3_sbd.demonstrations.DemonstrationCallback" in callback:
            return dict(callback["sb3_sbd.demonstrations.DemonstrationCallback"])
    return None


def ship(
    run_dir: pathlib.Path,
    name: str,
    episodes: int,
    seed: int,
    out_dir: pathlib.Path | None = None,
    checkpoint: str | None = None,
) -> dict[str, Any]:
    """Evaluate the run's final model (or ``checkpoint``), write the primitive file and its manifest entry; return it."""
    out_dir = out_dir or PRIMITIVES_DIR
    facts = run_facts(run_dir, checkpoint)
    model = SACSBD.load(facts["model"], device="cpu")
    env = Monitor(gym.make(facts["env_id"], **facts["env_kwargs"]))
    env.reset(seed=seed)
    np.random.seed(seed)  # predict() draws each episode's z from NumPy's global generator
    result = evaluate_success(model, env, n_eval_episodes=episodes, deterministic=True)  # type: ignore[arg-type]
    primitive = FrozenPrimitive.from_model(model, metadata={"env_id": facts["env_id"], "env_kwargs": facts["env_kwargs"]})
    path = out_dir / f"{name}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    primitive.save(path)
    entry = {
        "file": str(path.relative_to(out_dir)),
        "sha256": file_sha256(path),
        "env_id": facts["env_id"],
        "env_kwargs": facts["env_kwargs"],
        "diversity_coef": model.diversity_coef,
        "latent_dim": model.latent_dim,
        "steps": model.num_timesteps,
        "checkpoint": facts["model"].name,
        "seed": facts["seed"],
        "learning_rate": float(model.lr_schedule(1.0)),
        "demonstrations": facts["demonstrations"],
        "training_time_s": facts["seconds"],
        "success_rate": result.mean,
        "success_std": result.std,
        "eval_episodes": result.n_episodes,
        "eval": "deterministic actions, z ~ N(0, I) per episode, env seeded with --seed",
        "versions": {"sb3-sbd": sb3_sbd.__version__, **{p: importlib.metadata.version(p) for p in VERSIONED}},
    }
    manifest_path = out_dir / MANIFEST.name
    manifest = read_manifest(manifest_path)
    manifest[name] = entry
    manifest_path.write_text(json.dumps(dict(sorted(manifest.items())), indent=2) + "\n")
    return entry


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=pathlib.Path, help="RL Zoo run folder, e.g. logs/sac_sbd/JacoPick-v0_1")
    parser.add_argument("--name", required=True, help="primitive name, e.g. jaco/pick-right or jaco/pick-right-div0")
    parser.add_argument("--episodes", type=int, default=100, help="deterministic evaluation episodes (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation env and of the z draws")
    parser.add_argument("--checkpoint", help="a model file of the run to ship instead of the final one")
    parser.add_argument("--out", type=pathlib.Path, default=PRIMITIVES_DIR, help="folder of primitives and manifest")
    args = parser.parse_args()
    entry = ship(args.run_dir, args.name, args.episodes, args.seed, args.out, args.checkpoint)
    print(f"{args.name}: success {entry['success_rate']:.3f} over {entry['eval_episodes']} episodes, {entry['steps']} steps")


if __name__ == "__main__":
    main()
