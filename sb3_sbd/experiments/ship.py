"""
Ship a trained primitive: evaluate an RL Zoo run of ``sac_sbd``, write its actor and discriminator weights to
``sb3_sbd/assets/primitives/<name>.npz`` and its manifest entry. The run's files are read without running code from
them (see :meth:`sb3_sbd.FrozenPrimitive.load`), and a run that stopped before its target is refused unless its
model file is named with ``--checkpoint``. A run shipped under the name of a recipe (``python -m sb3_sbd recipes``)
must be one of that recipe: its env, its agent, diversity 0 for a ``-div0`` name, no z (``latent_dim`` 0) exactly for a
``-zfree`` name.

    python -m sb3_sbd ship runs/primitives/sac_sbd/JacoPick-v0_1 --name jaco/pick-right --episodes 100

(``python -m sb3_sbd ship`` runs the same.)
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
from stable_baselines3.common.monitor import Monitor, load_results

import sb3_sbd
from sb3_sbd.analysis.diversity import held_out_diversity
from sb3_sbd.analysis.evaluation import PrimitivePolicy, SuccessRate, evaluate_success, has_monitor_files
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.common.save_util import read_zip_json, write_manifest_entry
from sb3_sbd.composition.frozen import FrozenPrimitive
from sb3_sbd.composition.shipped import MANIFEST, PRIMITIVES_DIR, file_sha256
from sb3_sbd.envs.agents import get_agents
from sb3_sbd.experiments.recipes import check_run
from sb3_sbd.experiments.registry import run_logs
from sb3_sbd.experiments.zoo import read_run

VERSIONED = ("stable-baselines3", "gymnasium", "mujoco", "torch", "numpy")


def run_facts(run_dir: pathlib.Path, checkpoint: str | None = None) -> dict[str, Any]:
    """
    Env id, env kwargs, seed, model path and demonstrations of an RL Zoo run folder.

    :param run_dir: the run folder
    :param checkpoint: a model file of the run other than its final one (e.g. ``rl_model_30000_steps.zip``)
    :raises ValueError: when the final model did not reach its training target (an interrupted run)
    """
    run = read_run(run_dir, checkpoint)
    if checkpoint is None:
        run.check_finished()
    return {
        "env_id": run.env_id,
        "env_kwargs": effective_env_kwargs(run.args, run.config),
        "seed": run.args.get("seed"),
        "model": run.model,
        "demonstrations": _demonstrations(run.config),
        "learning_rate": run.config.get("learning_rate"),
    }


def training_seconds(run_dir: pathlib.Path, steps: int) -> float | None:
    """
    Wall-clock seconds the run took to reach ``steps`` env steps (a checkpoint's, not the run's end): the Monitor time
    of the first episode that ends at or after it, or None without a Monitor log. A run resumed from a checkpoint
    (``-i``) adds the time its earlier folders took up to their last episode before the checkpoint.

    :raises ImportError: for a run with a Monitor log, without pandas (the extra ``plots``), which reads it
    :raises FileNotFoundError: when a checkpoint the run resumed from is gone
    """
    logs = run_logs(run_dir)
    if not any(map(has_monitor_files, logs.folders)):
        return None
    with needs_extra("plots", "training_seconds (python -m sb3_sbd ship)"):
        import pandas  # noqa: F401  # load_results reads the Monitor files with it
    seconds, start = 0.0, 0
    for folder, until in zip(logs.folders, (*logs.resumed_at, None), strict=True):
        episodes = load_results(str(folder))  # times from the folder's start
        ends = start + episodes["l"].cumsum()
        if until is None or steps <= until:  # reached in this folder
            reached = ends >= steps
            seconds += float(episodes["t"][reached].iloc[0] if reached.any() else episodes["t"].iloc[-1])
            break
        before = episodes["t"][ends <= until]
        seconds += float(before.iloc[-1]) if len(before) else 0.0
        start = until
    return seconds


def effective_env_kwargs(args: dict[str, Any], config: dict[str, Any]) -> dict[str, Any]:
    """
    The env arguments a run trained with: RL Zoo replaces a yml entry's ``env_kwargs`` by ``--env-kwargs`` and saves
    the result in config.yml, while args.yml holds only the command line's.
    """
    if "env_kwargs" in config:
        return dict(config["env_kwargs"] or {})
    return dict(args.get("env_kwargs") or {})


def _demonstrations(config: dict[str, Any]) -> dict[str, Any] | None:
    """The DemonstrationCallback settings of a run's RL Zoo hyperparameters (None if it had none)."""
    for callback in config.get("callback") or []:
        if isinstance(callback, dict) and "sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback" in callback:
            return dict(callback["sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback"])
    return None


def ship(
    run_dir: pathlib.Path,
    name: str,
    episodes: int,
    seed: int,
    out_dir: pathlib.Path | None = None,
    checkpoint: str | None = None,
    also_on: Sequence[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """
    Evaluate the run's final model (or ``checkpoint``), write the primitive file and its manifest entry; return it.

    :param run_dir: the RL Zoo run folder
    :param name: the primitive's name, e.g. ``jaco/pick-right``
    :param episodes: deterministic evaluation episodes
    :param seed: seed of the evaluation env, of the z draws and of the held-out diversity measure
    :param out_dir: folder of primitives and manifest (default: the package's)
    :param checkpoint: a model file of the run to ship instead of its final one
    :param also_on: env arguments to evaluate it with as well, each over ``episodes`` (e.g. ``{"arm": "left"}``)
    """
    out_dir = out_dir or PRIMITIVES_DIR
    path = primitive_path(out_dir, name)  # before anything is read or written
    facts = run_facts(run_dir, checkpoint)
    primitive = FrozenPrimitive.load(facts["model"])
    env = Monitor(gym.make(facts["env_id"], **facts["env_kwargs"]))
    primitive.metadata.pop("source", None)  # a path on the machine that shipped it
    primitive.metadata.update(env_id=facts["env_id"], env_kwargs=facts["env_kwargs"])
    agents = get_agents(env) if hasattr(env.unwrapped, "agents") else ()
    if len(agents) == 1:  # the agent it was trained for: HierarchicalSkillEnv refuses it on the env's other agents
        primitive.metadata["agent"] = agents[0].name
    check_run(
        name, facts["env_id"], primitive.metadata.get("agent"), primitive.metadata["diversity_coef"], primitive.latent_dim
    )
    result = _success(primitive, env, episodes, seed)
    also = []
    for kwargs in also_on or []:  # e.g. arm=left: a right-arm primitive serving the left arm
        other = {**facts["env_kwargs"], **kwargs}
        other_result = _success(primitive, Monitor(gym.make(facts["env_id"], **other)), episodes, seed)
        also.append({"env_kwargs": other, "success_rate": other_result.mean, "eval_episodes": other_result.n_episodes})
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
        "training_time_s": training_seconds(run_dir, primitive.metadata["num_timesteps"]),
        "success_rate": result.mean,
        "success_std": result.std,
        "eval_episodes": result.n_episodes,
        "eval": "deterministic actions, z ~ N(0, I) per episode, env seeded with --seed",
        "also_evaluated": also,
        "diversity": held_out_entry(primitive, gym.make(facts["env_id"], **facts["env_kwargs"]), seed),
        "versions": {"sb3-sbd": sb3_sbd.__version__, **{p: importlib.metadata.version(p) for p in VERSIONED}},
    }
    manifest_path = out_dir / MANIFEST.name
    write_manifest_entry(manifest_path, name, entry, "primitive", "primitives")
    return entry


def primitive_path(out_dir: pathlib.Path, name: str) -> pathlib.Path:
    """
    The file of primitive ``name`` in ``out_dir``: ``<out_dir>/<name>.npz``.

    :raises ValueError: for a name that is not a relative path of plain names (``../x``, ``/abs``, ``a//b``, ``a\\b``)
        or whose file would lie outside ``out_dir`` (through a link)
    """
    parts = name.split("/") if isinstance(name, str) else []
    if not parts or any(part in ("", ".", "..") or "\\" in part or part != part.strip() for part in parts):
        raise ValueError(
            f"The primitive name {name!r} must be a relative path of plain names such as 'jaco/pick-right' (no '..', "
            "no leading '/', no empty part): its file is <out>/<name>.npz"
        )
    path = out_dir / f"{name}.npz"
    if not path.resolve().is_relative_to(out_dir.resolve()):
        raise ValueError(f"The file of primitive {name!r}, {path}, lies outside the output folder {out_dir} (a link?)")
    return path


def _success(primitive: FrozenPrimitive, env: gym.Env, episodes: int, seed: int) -> SuccessRate:
    """Success over deterministic episodes, the env and NumPy's global generator (each episode's z) seeded."""
    env.reset(seed=seed)
    np.random.seed(seed)  # the z of each episode comes from NumPy's global generator, as SACSBD.predict draws it
    policy = PrimitivePolicy(primitive)
    return evaluate_success(policy, env, n_eval_episodes=episodes, deterministic=True)  # type: ignore[arg-type]


def held_out_entry(primitive: FrozenPrimitive, env: gym.Env, seed: int) -> dict[str, Any]:
    """
    The manifest's diversity figures: :func:`sb3_sbd.analysis.diversity.held_out_diversity` of the primitive with its own
    discriminator, on fresh deterministic episodes (measure seed ``seed``), and how they were measured. A primitive
    without z (``latent_dim`` 0) has none: its entry is ``{"measure": NO_LATENT}``.
    """
    if primitive.latent_dim == 0:
        return {"measure": NO_LATENT}
    return {
        **held_out_diversity(primitive, env, seed).as_dict(),
        "measure": HELD_OUT_PROTOCOL,
        "seed": seed,
    }


#: the manifest's diversity entry of a primitive trained without z
NO_LATENT = "none: the primitive has no behavior embedding z (latent_dim 0)"
#: how the manifest's diversity figures are measured (sb3_sbd.analysis.diversity.held_out_diversity with its defaults)
HELD_OUT_PROTOCOL = (
    "deterministic episodes no discriminator trained on: the read-out is fitted on 96 episodes, each with its own z "
    "~ N(0, I) and start, and scored on 8 other z x 4 other starts, where the z shares of behaviour variance are taken"
)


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
    parser.add_argument("--episodes", type=positive_int, default=100, help="deterministic evaluation episodes (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation env and of the z draws")
    parser.add_argument("--checkpoint", help="a model file of the run to ship instead of the final one")
    parser.add_argument("--out", type=pathlib.Path, default=PRIMITIVES_DIR, help="folder of primitives and manifest")
    parser.add_argument(
        "--also-on",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="evaluate it also with these env arguments (one evaluation each), e.g. --also-on arm=left",
    )
    args = parser.parse_args(argv)
    also_on = [dict([_key_value(item)]) for item in args.also_on]
    entry = ship(args.run_dir, args.name, args.episodes, args.seed, args.out, args.checkpoint, also_on)
    print(f"{args.name}: success {entry['success_rate']:.3f} over {entry['eval_episodes']} episodes, {entry['steps']} steps")
    for other in entry["also_evaluated"]:
        print(f"  with {other['env_kwargs']}: success {other['success_rate']:.3f}")
    return 0


def _key_value(item: str) -> tuple[str, Any]:
    """``"arm=left"`` -> ``("arm", "left")``; a value that reads as JSON (numbers, true, null) is that value."""
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--also-on takes KEY=VALUE, got {item!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


if __name__ == "__main__":
    sys.exit(main())
