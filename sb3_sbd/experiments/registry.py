"""
The paper's tasks and methods and where their settings are: the composite tasks of Lee, Yang, Lim, "Learning to
Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020, its six methods as RL Zoo runs them
(one hyperparameter file per method, one entry per task), the primitives a modular method's entry composes and how
to make a missing one, and the meta policy of a finished run. What the composed envs, the shipped meta policies,
Table 1 and the command line (:mod:`sb3_sbd.experiments.methods`, which trains them) read. It imports
neither the method runner nor the command line.
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from sb3_sbd.analysis.evaluation import RunLogs
from sb3_sbd.common.checks import DEFAULT_SKILL_INTERVAL
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy, freeze_meta_policy
from sb3_sbd.composition.shipped import shipped_primitives
from sb3_sbd.experiments.recipes import PrimitiveRecipe, find_recipe, log_folder, name_of_folder
from sb3_sbd.experiments.zoo import hyperparams_dir, is_run_folder, read_run, resume_chain, saved_config, yml_entry

if TYPE_CHECKING:
    import gymnasium as gym

#: The paper's composite tasks, in the order of its Table 1.
TASKS = ("JacoPickPushPlace-v0", "JacoBarMoving-v0", "AntPush-v0")


@dataclass(frozen=True)
class Method:
    """
    One of the paper's methods, as RL Zoo runs it.

    :param label: the name in the paper's Table 1
    :param algo: RL Zoo's ``--algo``
    :param config: the hyperparameter file in ``hyperparams/``
    """

    label: str
    algo: str
    config: str

    @property
    def config_path(self) -> pathlib.Path:
        return hyperparams_dir() / self.config


#: The paper's methods by the name the runner takes (also the folder of their runs), in Table 1's order.
METHODS = {
    "rl": Method("RL", "sac", "sac_rl.yml"),
    "marl": Method("MARL", "sac", "sac_marl.yml"),
    "rl-sbd": Method("RL-SBD", "joint_sbd", "joint_sbd.yml"),
    "marl-sbd": Method("MARL-SBD", "joint_sbd", "joint_sbd_marl.yml"),
    "modular": Method("Modular", "ppo", "ppo_modular.yml"),
    "modular-sbd": Method("Modular-SBD", "ppo", "ppo.yml"),
}


def get_method(name: str) -> Method:
    """The method of that runner name; an unknown name raises ``ValueError`` listing the valid ones."""
    if name not in METHODS:
        raise ValueError(f"Unknown method {name!r}; valid methods: {', '.join(METHODS)}")
    return METHODS[name]


def check_task(task: str) -> str:
    """The task id itself; an unknown one raises ``ValueError`` listing the valid ones."""
    if task not in TASKS:
        raise ValueError(f"Unknown task {task!r}; valid tasks: {', '.join(TASKS)}")
    return task


def hyperparams(method: str, task: str) -> dict[str, Any]:
    """The yml entry of a method on a task (:func:`sb3_sbd.experiments.zoo.yml_entry`)."""
    return yml_entry(get_method(method).config_path, check_task(task))


def _wrappers(entry: dict[str, Any]) -> list[Any]:
    """A yml entry's ``env_wrapper`` as a list (one wrapper may be given alone)."""
    wrappers = entry.get("env_wrapper") or []
    return wrappers if isinstance(wrappers, list) else [wrappers]


def _is_hierarchical(wrapper: Any) -> bool:
    """Whether an ``env_wrapper`` item is ``{<...>.HierarchicalSkillEnv: kwargs}``."""
    return isinstance(wrapper, dict) and bool(wrapper) and next(iter(wrapper)).endswith("HierarchicalSkillEnv")


def hierarchical_kwargs(entry: dict[str, Any]) -> dict[str, Any]:
    """The arguments a yml entry gives its ``HierarchicalSkillEnv`` wrapper ({} for non-modular methods)."""
    for wrapper in _wrappers(entry):
        if _is_hierarchical(wrapper):
            return dict(next(iter(wrapper.values())))
    return {}


def skill_interval(entry: dict[str, Any]) -> int:
    """
    The skill interval T_low of a yml entry: env steps per step of its ``HierarchicalSkillEnv`` (the wrapper's
    default when the entry gives none), 1 for a non-modular method's entry, whose steps are env steps.
    """
    hierarchical = hierarchical_kwargs(entry)
    return int(hierarchical.get("skill_interval", DEFAULT_SKILL_INTERVAL)) if hierarchical else 1


def run_logs(run_dir: str | pathlib.Path) -> RunLogs:
    """
    The Monitor folders of a run: an RL Zoo run folder's own after those of the runs it was resumed from (``-i``, as
    ``python -m sb3_sbd methods train --resume`` gives it), with the skill interval of its saved hyperparameters; a
    folder of Monitor files that is no RL Zoo run folder on its own.

    :raises FileNotFoundError: when a checkpoint the run resumed from is gone (the cut is read from it)
    :raises ValueError: for a resume chain that comes back to a folder it passed
    """
    run_dir = pathlib.Path(run_dir)
    if not is_run_folder(run_dir):
        return RunLogs((run_dir,))
    folders, resumed_at = resume_chain(run_dir)
    return RunLogs(tuple(folders), tuple(resumed_at), skill_interval(saved_config(run_dir)))


def with_primitives(entry: dict[str, Any], primitives: Mapping[str, Sequence[str]]) -> dict[str, Any]:
    """A copy of a yml entry whose ``HierarchicalSkillEnv`` composes ``primitives`` (agent -> skill list)."""
    composed = {agent: list(skills) for agent, skills in primitives.items()}

    def replaced(wrapper: Any) -> Any:
        if not _is_hierarchical(wrapper):
            return wrapper
        return {name: {**kwargs, "primitives": composed} for name, kwargs in wrapper.items()}

    return {**entry, "env_wrapper": [replaced(wrapper) for wrapper in _wrappers(entry)]}


def primitive_paths(entry: dict[str, Any]) -> list[str]:
    """The primitives (paths or shipped names) a yml entry's ``HierarchicalSkillEnv`` is given, each once."""
    primitives = hierarchical_kwargs(entry).get("primitives", {})
    return list(dict.fromkeys(path for skills in primitives.values() for path in skills))


def primitive_available(primitive: str) -> bool:
    """Whether a primitive is a file on disk or the name of a shipped one (see :func:`sb3_sbd.shipped_primitives`)."""
    return pathlib.Path(primitive).is_file() or primitive in shipped_primitives()


def primitive_recipe(path: str | pathlib.Path) -> tuple[PrimitiveRecipe, pathlib.Path] | None:
    """
    The recipe of a primitive a yml file names and the folder its runs go to: for the name of a shipped primitive
    (``ant/up``) its recipe and :func:`sb3_sbd.experiments.recipes.log_folder` (``logs/primitives/ant-up``); for a path of that
    layout (``logs/primitives/ant-up/sac_sbd/...``) the recipe of its folder and the folder; else None.
    """
    recipe = find_recipe(str(path))
    if recipe is not None:
        return recipe, log_folder(str(path))
    parts = pathlib.Path(path).parts
    if "primitives" not in parts[:-1]:
        return None
    i = parts.index("primitives") + 1
    recipe = find_recipe(name_of_folder(parts[i]))
    return None if recipe is None else (recipe, pathlib.Path(*parts[: i + 1]))


def primitive_command(path: str | pathlib.Path) -> str | None:
    """
    How to make the primitive a yml file names (see :func:`primitive_recipe`): the ``rl_zoo3 train`` command, and
    for a shipped name the ``ship`` command after it; None without a recipe.
    """
    found = primitive_recipe(path)
    if found is None:
        return None
    recipe, folder = found
    command = recipe.command(folder)
    if find_recipe(str(path)) is not None:
        command += f", then python -m sb3_sbd ship {folder}/sac_sbd/{recipe.env_id}_1 --name {path}"
    return command


def missing_primitives(method: str, task: str, entry: dict[str, Any] | None = None) -> list[str]:
    """
    The primitives a method needs on a task that are not on disk (relative paths: from the working directory).

    :param entry: the yml entry whose primitives are meant (default: the package's entry of the method and task)
    """
    needed = primitive_paths(hyperparams(method, task) if entry is None else entry)
    return [path for path in needed if not primitive_available(path)]


def missing_primitives_message(method: str, task: str, missing: Sequence[str]) -> str:
    """
    What to say about the missing primitives of a method on a task: which they are, and the commands that make
    those with a recipe (:func:`primitive_command`).

    :param missing: the primitives not on disk (:func:`missing_primitives`)
    """
    commands = {path: primitive_command(path) for path in missing}
    lines = [f"{get_method(method).label} on {task} needs primitives that do not exist: {', '.join(missing)}."]
    if any(commands.values()):
        lines.append(f"Make them with `python -m sb3_sbd methods primitives {method} {task}`, which runs:")
        lines += [f"  {command}" for command in dict.fromkeys(c for c in commands.values() if c)]
    lines += [f"  {path}: train a SACSBD primitive for this agent and save it there" for path, c in commands.items() if not c]
    return "\n".join(lines)


def load_meta_run(
    run_dir: str | pathlib.Path, model_file: str | None = None
) -> tuple[str, Callable[[gym.Env], gym.Env], FrozenMetaPolicy]:
    """
    The env id, the env wrapper (from the run's own RL Zoo config) and the deterministic meta policy of a finished
    run of a modular method, e.g. ``logs/modular-sbd/ppo/JacoPickPushPlace-v0_1``, with the observation
    normalisation of its ``<env>/vecnormalize.pkl`` (the statistics at the end of training; a checkpoint named by
    ``model_file`` has its own, ``<checkpoint>.vecnormalize.pkl`` beside it, where it has them): its ``predict``
    takes the raw observations of ``wrapper(gym.make(env_id))``. Both
    files are unpickled (``PPO.load``, the VecNormalize object): for runs you trust (docs/safety.md);
    ``save_meta_policy`` turns the result into a weights-only file (``.save``).

    :param run_dir: the run folder
    :param model_file: a model file of the run other than its final ``<env>.zip`` (e.g. ``best_model.zip``)
    :raises ValueError: when the final model did not reach its training target (an interrupted run)
    """
    import pickle

    from rl_zoo3.utils import get_wrapper_class
    from stable_baselines3 import PPO

    run = read_run(run_dir, model_file)
    if model_file is None:
        run.check_finished()
    wrapper = get_wrapper_class(run.config)
    if wrapper is None:
        raise ValueError(f"{run_dir} is not a run of a modular method: its config has no env_wrapper")
    model = PPO.load(run.model, device="cpu")
    stats_file = run.model.with_suffix(".vecnormalize.pkl")  # a checkpoint's (sb3_sbd.common.checkpoints)
    if model_file is None or not stats_file.is_file():
        stats_file = pathlib.Path(run_dir) / run.env_id / "vecnormalize.pkl"
    vec_normalize = None
    if stats_file.is_file():
        with stats_file.open("rb") as f:
            vec_normalize = pickle.load(f)  # a VecNormalize without its envs, as VecNormalize.load reads it
    metadata = {"env": run.env_id, "source": str(run.model)}
    return run.env_id, wrapper, freeze_meta_policy(model, vec_normalize, metadata)
