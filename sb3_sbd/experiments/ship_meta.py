"""
Ship a trained meta policy: freeze the final model of a finished RL Zoo run of a modular method (or the model file
named with ``--model``) with its VecNormalize statistics, evaluate the frozen policy deterministically on the
composed env the run trained on, and write ``<out>/<task slug>/<method>.npz`` and its manifest entry. The run must
have trained on the package's own yml entry of its task (the same env_wrapper and env arguments), so that
``sb3_sbd.evaluate_shipped_meta`` evaluates the file on that env; its method is the one whose entry that is. A run
that stopped before its target is refused unless its model file is named with ``--model``.

    python -m sb3_sbd ship_meta logs/modular-sbd/ppo/JacoBarMoving-v0_1 --episodes 100 --seed 7

The run's model and ``vecnormalize.pkl`` are unpickled (ship runs you trust, docs/safety.md); the shipped file is
weights only.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

import sb3_sbd
from sb3_sbd.analysis.evaluation import has_monitor_files, training_episodes
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.common.save_util import write_manifest_entry
from sb3_sbd.composition.shipped import file_sha256
from sb3_sbd.experiments import shipped_meta
from sb3_sbd.experiments.composed_env import compose, primitive_checksums
from sb3_sbd.experiments.evaluate_meta import evaluate_meta_policy
from sb3_sbd.experiments.registry import (
    check_task,
    get_method,
    hierarchical_kwargs,
    hyperparams,
    load_meta_run,
    run_logs,
    skill_interval,
)
from sb3_sbd.experiments.ship import VERSIONED, effective_env_kwargs
from sb3_sbd.experiments.shipped_meta import MODULAR_METHODS, meta_key
from sb3_sbd.experiments.zoo import read_run


def method_of_run(task: str, config: dict[str, Any], env_kwargs: dict[str, Any]) -> str:
    """
    The modular method whose package yml entry of ``task`` the run trained on: the same ``env_wrapper`` (primitives,
    skill interval, wrappers) and env arguments.

    :raises ValueError: when the run's env is none of them (a shipped policy would be evaluated on another env)
    """
    for method in MODULAR_METHODS:
        entry = hyperparams(method, task)
        if config.get("env_wrapper") == entry.get("env_wrapper") and env_kwargs == dict(entry.get("env_kwargs") or {}):
            return method
    files = ", ".join(get_method(method).config for method in MODULAR_METHODS)
    raise ValueError(
        f"The run trained on env_wrapper {config.get('env_wrapper')} with env arguments {env_kwargs}, which is not the "
        f"entry of {task} in {files}: evaluate_shipped_meta would evaluate it on another env. Ship a run of the "
        "package's own entry"
    )


def env_steps(run_dir: pathlib.Path, num_timesteps: int, interval: int) -> int:
    """
    The env steps of ``num_timesteps`` meta steps: ``interval`` (the skill interval T_low) each, less those an
    episode that ended inside an interval did not take, from the run's Monitor files (which count env steps); for a
    run resumed from a checkpoint, those of the folders it resumed from up to the checkpoint too. Exact: the episode
    a checkpoint fell in did not end there, so its meta steps were whole.

    :raises ImportError: for a run with Monitor files, without pandas (the extra ``plots``), which reads them
    :raises FileNotFoundError: when a checkpoint the run resumed from is gone
    """
    logs = run_logs(run_dir)
    if not any(map(has_monitor_files, logs.folders)):
        return num_timesteps * interval
    with needs_extra("plots", "env_steps (python -m sb3_sbd ship_meta)"):
        import pandas  # noqa: F401  # training_episodes reads the Monitor files with it
    lengths = training_episodes(logs)["l"].to_numpy(dtype=np.int64)
    return num_timesteps * interval - int(np.sum(-lengths % interval))


def ship_meta(
    run_dir: pathlib.Path,
    episodes: int = 100,
    seed: int = 0,
    out_dir: pathlib.Path | None = None,
    model_file: str | None = None,
) -> dict[str, Any]:
    """
    Freeze and evaluate a run's meta policy, write its file and manifest entry; return the entry.

    :param run_dir: the RL Zoo run folder, e.g. ``logs/modular-sbd/ppo/JacoBarMoving-v0_1``
    :param episodes: deterministic evaluation episodes
    :param seed: seed of the evaluation env
    :param out_dir: folder of the meta policies and their manifest (default: the package's)
    :param model_file: a model file of the run to ship instead of its final one (shipped as it is, finished or not)
    :raises ValueError: for an interrupted run, a run of another env than the package's entries, a task or method
        not of the paper's modular ones
    :raises FileNotFoundError: when the run has no final model (it has not finished)
    """
    run_dir = pathlib.Path(run_dir)
    out_dir = pathlib.Path(out_dir or shipped_meta.META_DIR)
    run = read_run(run_dir, model_file)
    if model_file is None:
        run.check_finished()
    task = check_task(run.env_id)
    env_kwargs = effective_env_kwargs(run.args, run.config)
    method = method_of_run(task, run.config, env_kwargs)
    env_id, wrapper, policy = load_meta_run(run_dir, model_file)
    result = evaluate_meta_policy(policy, compose(env_id, wrapper, env_kwargs), episodes, seed)
    hierarchical = hierarchical_kwargs(run.config)
    interval = skill_interval(run.config)
    num_timesteps = int(policy.metadata["num_timesteps"])
    facts = {
        "task": task,
        "method": method,
        "seed": run.args.get("seed"),
        "checkpoint": run.model.name,
        "num_timesteps": num_timesteps,
        "env_steps": env_steps(run_dir, num_timesteps, interval),
        "skill_interval": interval,
        "primitives": hierarchical["primitives"],
        "primitives_sha256": primitive_checksums(hierarchical["primitives"]),
    }
    policy.metadata = facts  # not the run's local paths
    key = meta_key(task, method)
    path = out_dir / f"{key}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    policy.save(path)
    entry = {
        "file": f"{key}.npz",
        "sha256": file_sha256(path),
        **facts,
        "success_rate": result.mean,
        "success_std": result.std,
        "eval_episodes": result.n_episodes,
        "eval_seed": seed,
        "eval": "deterministic (argmax skill and mean z per agent), the env seeded with eval_seed before the first episode",
        "versions": {"sb3-sbd": sb3_sbd.__version__, **{p: importlib.metadata.version(p) for p in VERSIONED}},
    }
    manifest_path = out_dir / shipped_meta.MANIFEST_NAME
    write_manifest_entry(manifest_path, key, entry, "meta policy", "meta policies")
    return entry


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd ship_meta", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run_dir", type=pathlib.Path, help="RL Zoo run folder, e.g. logs/modular-sbd/ppo/JacoBarMoving-v0_1")
    parser.add_argument("--model", help="a model file of the run to ship instead of the final <env>.zip")
    parser.add_argument("--episodes", type=positive_int, default=100, help="deterministic evaluation episodes (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation env (default 0)")
    parser.add_argument("--out", type=pathlib.Path, help="folder of meta policies and manifest (default: the package's)")
    args = parser.parse_args(argv)
    try:
        entry = ship_meta(args.run_dir, args.episodes, args.seed, args.out, args.model)
    except (ValueError, FileNotFoundError) as e:
        print(e, file=sys.stderr)
        return 2
    print(
        f"{entry['task']}, {get_method(entry['method']).label}: success {entry['success_rate']:.3f} +- "
        f"{entry['success_std']:.3f} over {entry['eval_episodes']} episodes (seed {entry['eval_seed']}); run seed "
        f"{entry['seed']}, {entry['num_timesteps']} meta steps, {entry['env_steps']} env steps -> {entry['file']}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
