"""
What RL Zoo needs to know about sb3-sbd: the algorithm names it adds to ``rl_zoo3.ALGOS`` and their default
hyperparameter files; and what sb3-sbd reads of RL Zoo's files: run folders (:func:`read_run`) and one env's
entry of a hyperparameter file (:func:`read_entry`), to train by it from Python.

rl_zoo3 checks ``--algo`` against ``ALGOS`` before it imports ``--gym-packages``, and reads the default config from
its own package folder, so neither can be reached from the command line. ``sb3_sbd_zoo_hook`` (installed with a
``.pth`` file, see the README) calls :func:`register_algos` and :func:`patch_experiment_manager` right after
rl_zoo3 imports the modules that hold them, so that the literal ``rl_zoo3 train --algo sac_sbd --env JacoPick-v0``
works. From Python, calling :func:`register_algos` does the same.
"""

from __future__ import annotations

import functools
import pathlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from sb3_sbd import checkpoints
from sb3_sbd.sac_sbd import SACSBD
from sb3_sbd.safe_yaml import load_yaml, read_python_value
from sb3_sbd.save_util import training_progress
from sb3_sbd.two_level import JointSBD

#: Algorithms sb3-sbd adds to RL Zoo, by the name ``--algo`` takes.
ZOO_ALGOS = {"sac_sbd": SACSBD, "joint_sbd": JointSBD}


def hyperparams_dir() -> pathlib.Path:
    """The folder of the package's RL Zoo hyperparameter files (installed copy, else the source tree's)."""
    installed = pathlib.Path(__file__).parent / "hyperparams"
    return installed if installed.is_dir() else pathlib.Path(__file__).parent.parent / "hyperparams"


def default_config(algo: str) -> pathlib.Path:
    """The default hyperparameter file of one of sb3-sbd's algorithms."""
    if algo not in ZOO_ALGOS:
        raise ValueError(f"Unknown sb3-sbd algorithm {algo!r}; known: {sorted(ZOO_ALGOS)}")
    return hyperparams_dir() / f"{algo}.yml"


@dataclass(frozen=True)
class ZooRun:
    """
    An RL Zoo run folder (``<log-folder>/<algo>/<env>_<n>/``) and the model file asked for.

    :param env_id: the run's env
    :param args: its command-line arguments (``<env>/args.yml``)
    :param config: its hyperparameters (``<env>/config.yml``; empty if the file is missing)
    :param model: the model file asked for (the final ``<env>.zip`` by default)
    :param reached: env steps the model had taken when it was saved (None if its file does not say)
    :param target: the steps its training was asked for (None if its file does not say)
    """

    env_id: str
    args: dict[str, Any]
    config: dict[str, Any]
    model: pathlib.Path
    reached: int | None = None
    target: int | None = None

    @property
    def finished(self) -> bool:
        """Whether the model reached its training target (False for an interrupted run's final save)."""
        return self.reached is not None and self.target is not None and self.reached >= self.target

    def check_finished(self) -> None:
        """
        :raises ValueError: when the model did not reach its target (RL Zoo saves the final model on Ctrl-C too)
        """
        if not self.finished:
            raise ValueError(
                f"{self.model} stopped at {self.reached} of {self.target} steps: the run was interrupted. Resume it "
                f"(rl_zoo3 train ... -i <its last checkpoint>) or name the file explicitly to use it as it is"
            )


def read_run(run_dir: str | pathlib.Path, model_file: str | None = None) -> ZooRun:
    """
    Read an RL Zoo run folder, without running code from it: its YAML files are read as plain data
    (:func:`sb3_sbd.safe_yaml.load_yaml`) and the model's step counts from its zip's JSON.

    :param run_dir: the run folder
    :param model_file: a model file of the run other than its final ``<env>.zip`` (e.g. ``rl_model_30000_steps.zip``)
    :raises ValueError: when the folder is not an RL Zoo run folder
    :raises FileNotFoundError: when the model file is missing (the final one: the run has not finished)
    """
    run_dir = pathlib.Path(run_dir)
    args_files = list(run_dir.glob("*/args.yml"))
    if len(args_files) != 1:
        raise ValueError(f"{run_dir} is not an RL Zoo run folder (expected one <env>/args.yml inside)")
    args = _yaml_dict(args_files[0])
    config_file = args_files[0].parent / "config.yml"
    config = _yaml_dict(config_file) if config_file.is_file() else {}
    if not isinstance(args.get("env"), str):
        raise ValueError(f"{args_files[0]} does not name the run's env")
    model = run_dir / (model_file or f"{args['env']}.zip")
    if not model.is_file():
        if model_file:
            found = sorted(path.name for path in run_dir.glob("*.zip"))
            raise FileNotFoundError(f"{model} is missing; the run's checkpoints: {found}")
        raise FileNotFoundError(f"{model} is missing: the run has not finished (its checkpoints are checkpoint_*_steps.zip)")
    reached, target = training_progress(model)
    return ZooRun(args["env"], args, config, model, reached, target)


def _yaml_dict(path: pathlib.Path) -> dict[str, Any]:
    data = load_yaml(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a YAML mapping")
    return data


@dataclass(frozen=True)
class ZooEntry:
    """
    One env's entry of an RL Zoo hyperparameter file, split as ``rl_zoo3 train`` splits it.

    :param model_kwargs: the algorithm's keyword arguments, ``policy`` included (``SACSBD(env=env, **model_kwargs)``),
        with ``train_freq: [1, "episode"]`` as a tuple and the ``"dict(...)"`` strings of ``policy_kwargs`` and
        ``replay_buffer_kwargs`` read
    :param env_kwargs: the env's arguments (``gym.make(env_id, **env_kwargs)``)
    :param monitor_kwargs: the ``Monitor``'s arguments
    :param callbacks: the ``callback`` entries, not built: (dotted class name, keyword arguments) each
    :param n_timesteps: the training budget
    """

    model_kwargs: dict[str, Any]
    env_kwargs: dict[str, Any]
    monitor_kwargs: dict[str, Any]
    callbacks: list[tuple[str, dict[str, Any]]]
    n_timesteps: int


#: Entries that ``rl_zoo3 train`` turns into wrappers or extra envs, which :func:`read_entry` does not build.
_ZOO_ONLY_KEYS = ("n_envs", "normalize", "frame_stack", "env_wrapper", "vec_env_wrapper", "noise_type")


def read_entry(config: str | pathlib.Path, env_id: str) -> ZooEntry:
    """
    The settings that ``rl_zoo3 train --env <env_id> -conf <config>`` trains with, to build the model in Python:
    the file's entry for ``env_id``, or its ``default`` entry where it has no such entry (as rl_zoo3 does). The
    file is read as plain data and its ``"dict(...)"`` strings without running them
    (:func:`sb3_sbd.safe_yaml.read_python_value`).

    :param config: an RL Zoo hyperparameter file, e.g. :func:`default_config` of ``"sac_sbd"``
    :param env_id: the env to train
    :raises ValueError: when the file has neither an entry for ``env_id`` nor a ``default`` one, or when the entry
        asks for what only ``rl_zoo3 train`` builds (several envs, VecNormalize, wrappers, action noise)
    """
    config = pathlib.Path(config)
    entries = _yaml_dict(config)
    if env_id not in entries and "default" not in entries:
        raise ValueError(f"{config} has no entry for {env_id} and no default entry; its entries: {', '.join(entries)}")
    entry = dict(entries[env_id] if env_id in entries else entries["default"])
    zoo_only = [key for key in _ZOO_ONLY_KEYS if key in entry]
    if zoo_only:
        raise ValueError(f"The entry of {env_id} in {config} sets {', '.join(zoo_only)}: train it with rl_zoo3 train")
    n_timesteps = int(entry.pop("n_timesteps"))
    env_kwargs = dict(entry.pop("env_kwargs", None) or {})
    monitor_kwargs = _python_dict("monitor_kwargs", entry.pop("monitor_kwargs", None))
    callbacks = [_callback_spec(item) for item in _as_list(entry.pop("callback", None))]
    for key in ("policy_kwargs", "replay_buffer_kwargs"):
        if key in entry:
            entry[key] = _python_dict(key, entry[key])
    if isinstance(entry.get("train_freq"), list):
        entry["train_freq"] = tuple(entry["train_freq"])
    return ZooEntry(entry, env_kwargs, monitor_kwargs, callbacks, n_timesteps)


def _python_dict(key: str, value: Any) -> dict[str, Any]:
    value = read_python_value(value) if isinstance(value, str) else value
    if not isinstance(value, dict | None):
        raise ValueError(f"{key} must be a dict, got {value!r}")
    return dict(value or {})


def _as_list(value: Any) -> list[Any]:
    return [] if value is None else value if isinstance(value, list) else [value]


def _callback_spec(item: Any) -> tuple[str, dict[str, Any]]:
    """A ``callback`` item: ``pkg.Class`` or ``{pkg.Class: {keyword: value}}``."""
    if isinstance(item, str):
        return item, {}
    if isinstance(item, dict) and len(item) == 1:
        ((name, kwargs),) = item.items()
        return name, dict(kwargs or {})
    raise ValueError(f"A callback entry is a dotted class name or one {{name: keywords}} mapping, got {item!r}")


def register_algos(utils_module: ModuleType | None = None) -> None:
    """Add sb3-sbd's algorithms to ``rl_zoo3.utils.ALGOS`` (the dict that ``rl_zoo3.ALGOS`` also names)."""
    if utils_module is None:
        import rl_zoo3.utils

        utils_module = rl_zoo3.utils
    utils_module.ALGOS.update(ZOO_ALGOS)


def train(argv: Sequence[str]) -> None:
    """Run ``rl_zoo3 train`` with these arguments in this process, with sb3-sbd's algorithms registered."""
    import rl_zoo3.train

    register_algos()
    saved = sys.argv
    sys.argv = ["rl_zoo3 train", *argv]
    try:
        rl_zoo3.train.train()
    finally:
        sys.argv = saved


def patch_experiment_manager(exp_manager_module: ModuleType | None = None) -> None:
    """
    Make sb3-sbd's hyperparameter file the default config of its algorithms: when no ``--conf-file`` is given,
    rl_zoo3 looks for ``rl_zoo3/hyperparams/<algo>.yml``, which does not exist for them. Also resume runs from
    sb3-sbd's checkpoints (:func:`_patch_resume`) and give ``--optimize`` the samplers of :mod:`sb3_sbd.hpo`.
    """
    if exp_manager_module is None:
        import rl_zoo3.exp_manager

        exp_manager_module = rl_zoo3.exp_manager
    manager_cls = exp_manager_module.ExperimentManager
    if getattr(manager_cls.__init__, "_sb3_sbd_patched", False):
        return
    original_init = manager_cls.__init__

    @functools.wraps(original_init)
    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        if self.algo in ZOO_ALGOS and not pathlib.Path(self.config).exists():
            self.config = str(default_config(self.algo))

    __init__._sb3_sbd_patched = True  # type: ignore[attr-defined]
    manager_cls.__init__ = __init__
    _patch_resume(manager_cls)
    from sb3_sbd import hpo  # --optimize: the samplers of sb3-sbd's algorithms and of the meta PPO

    hpo.register_samplers()
    hpo.patch_objective(manager_cls)


def _patch_resume(manager_cls: Any) -> None:
    """
    Resume runs with sb3-sbd's checkpoints (see :mod:`sb3_sbd.checkpoints`): ``-i`` of a checkpoint, or of any model
    of sb3-sbd's algorithms, loads no replay buffer but the checkpoint's own and trains on to the run's target; a
    Ctrl-C leaves a checkpoint; checkpoint callbacks of the yml save into the run folder.
    """
    original_load, original_learn, original_callbacks = (
        manager_cls._load_pretrained_agent,
        manager_cls.learn,
        manager_cls.create_callbacks,
    )

    @functools.wraps(original_load)
    def _load_pretrained_agent(self: Any, hyperparams: dict[str, Any], env: Any) -> Any:
        if self.algo in ZOO_ALGOS or checkpoints.read_checkpoint_record(self.trained_agent) is not None:
            return checkpoints.zoo_load_pretrained(self, hyperparams, env)
        return original_load(self, hyperparams, env)

    @functools.wraps(original_learn)
    def learn(self: Any, model: Any) -> None:
        checkpoints.zoo_learn(original_learn, self, model)

    @functools.wraps(original_callbacks)
    def create_callbacks(self: Any) -> None:
        original_callbacks(self)
        checkpoints.zoo_set_checkpoint_paths(self)

    manager_cls._load_pretrained_agent = _load_pretrained_agent
    manager_cls.learn = learn
    manager_cls.create_callbacks = create_callbacks
