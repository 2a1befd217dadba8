"""
Ship a trained primitive: evaluate an RL Zoo run of ``sac_sbd``, write its actor and discriminator weights to
``sb3_sbd/assets/primitives/<name>.npz`` and its manifest entry. The run's files are read without running code from
them (see :meth:`sb3_sbd.FrozenPrimitive.load`), and a run that stopped before its target is refused unless its
model file is named with ``--checkpoint``. A run shipped under the name of a recipe (``python -m sb3_sbd recipes``)
must be one of that recipe: its env, its agent, diversity 0 for a ``-div0`` name.

    python -m sb3_sbd ship runs/primitives/sac_sbd/JacoPick-v0_1 --name jaco/pick-right --episodes 100

(``python -m sb3_sbd.ship`` runs the same.)
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
from stable_baselines3.common.monitor import Monitor

import sb3_sbd
from sb3_sbd.envs.agents import get_agents
from sb3_sbd.evaluation import PrimitivePolicy, evaluate_success
from sb3_sbd.primitives.frozen import FrozenPrimitive
from sb3_sbd.primitives.shipped import MANIFEST, PRIMITIVES_DIR, file_sha256, read_manifest
from sb3_sbd.recipes import check_run
from sb3_sbd.save_util import read_zip_json
from sb3_sbd.zoo import read_run

VERSIONED = ("stable-baselines3", "gymnasium", "mujoco", "torch", "numpy")


def run_facts(run_dir: pathlib.Path, checkpoint: str | None = None) -> dict[str, Any]:
    """
    Env id, env kwargs, seed, model path, training time and demonstrations of an RL Zoo run folder.

    :param run_dir: the run folder
    :param checkpoint: a model file of the run other than its final one (e.g. ``rl_model_30000_steps.zip``)
    :raises ValueError: when the final model did not reach its training target (an interrupted run)
    """
    run = read_run(run_dir, checkpoint)
    if checkpoint is None:
        run.check_finished()
    monitors = sorted(run_dir.glob("*.monitor.csv"))
    seconds = float(pd.read_csv(monitors[0], skiprows=1)["t"].iloc[-1]) if monitors else None
    return {
        "env_id": run.env_id,
        "env_kwargs": run.args.get("env_kwargs") or {},
        "seed": run.args.get("seed"),
        "model": run.model,
        "seconds": seconds,
        "demonstrations": _demonstrations(run.config),
        "learning_rate": run.config.get("learning_rate"),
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
    primitive = FrozenPrimitive.load(facts["model"])
    env = Monitor(gym.make(facts["env_id"], **facts["env_kwargs"]))
    primitive.metadata.pop("source", None)  # a path on the machine that shipped it
    primitive.metadata.update(env_id=facts["env_id"], env_kwargs=facts["env_kwargs"])
    agents = get_agents(env) if hasattr(env.unwrapped, "agents") else ()
    if len(agents) == 1:  # the agent it was trained for: HierarchicalSkillEnv refuses it on the env's other agents
        primitive.metadata["agent"] = agents[0].name
    check_run(name, facts["env_id"], primitive.metadata.get("agent"), primitive.metadata["diversity_coef"])
    env.reset(seed=seed)
    np.random.seed(seed)  # the z of each episode comes from NumPy's global generator, as SACSBD.predict draws it
    policy = PrimitivePolicy(primitive)
    result = evaluate_success(policy, env, n_eval_episodes=episodes, deterministic=True)  # type: ignore[arg-type]
    path = out_dir / f"{name}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    primitive.save(path)
    entry = {
        "file": str(path.relative_to(out_dir)),
        "sha256": file_sha256(path),
        "env_id": facts["env_id"],
        "env_kwargs": facts["env_kwargs"],
        "agent": primitive.metadata.get("agent"),
        "diversity_coef": primitive.metadata["diversity_coef"],
        "latent_dim": primitive.latent_dim,
        "steps": primitive.metadata["num_timesteps"],
        "checkpoint": facts["model"].name,
        "seed": facts["seed"],
        "learning_rate": _initial_learning_rate(facts["learning_rate"], facts["model"]),
        "demonstrations": facts["demonstrations"],
        "training_time_s": facts["seconds"],
        "success_rate": result.mean,
        "success_std": result.std,
        "eval_episodes": result.n_episodes,
        "eval": "deterministic actions, z ~ N(0, I) per episode, env seeded with --seed",
        "versions": {"sb3-sbd": sb3_sbd.__version__, **{p: importlib.metadata.version(p) for p in VERSIONED}},
    }
    manifest_path = out_dir / MANIFEST.name
    manifest = read_manifest(manifest_path, missing_ok=True)
    manifest[name] = entry
    manifest_path.write_text(json.dumps(dict(sorted(manifest.items())), indent=2) + "\n")
    return entry


def _initial_learning_rate(configured: Any, model: pathlib.Path) -> float | None:
    """
    The learning rate at the start of training: the run's config (a number, or RL Zoo's ``"lin_3e-4"``), else the
    number in the model's JSON (None where neither says).
    """
    if isinstance(configured, str) and configured.startswith("lin_"):
        configured = configured.removeprefix("lin_")
    for value in (configured, read_zip_json(model).get("learning_rate")):
        if isinstance(value, (int, float, str)) and not isinstance(value, bool):
            try:
                return float(value)
            except ValueError:
                continue
    return None


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd ship", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run_dir", type=pathlib.Path, help="RL Zoo run folder, e.g. logs/sac_sbd/JacoPick-v0_1")
    parser.add_argument("--name", required=True, help="primitive name, e.g. jaco/pick-right or jaco/pick-right-div0")
    parser.add_argument("--episodes", type=int, default=100, help="deterministic evaluation episodes (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation env and of the z draws")
    parser.add_argument("--checkpoint", help="a model file of the run to ship instead of the final one")
    parser.add_argument("--out", type=pathlib.Path, default=PRIMITIVES_DIR, help="folder of primitives and manifest")
    args = parser.parse_args(argv)
    entry = ship(args.run_dir, args.name, args.episodes, args.seed, args.out, args.checkpoint)
    print(f"{args.name}: success {entry['success_rate']:.3f} over {entry['eval_episodes']} episodes, {entry['steps']} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
