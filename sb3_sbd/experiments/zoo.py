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

import difflib
import functools
import pathlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from sb3_sbd.common import checkpoints
from sb3_sbd.common.safe_yaml import load_yaml, read_python_value
from sb3_sbd.common.save_util import training_progress
from sb3_sbd.joint_sbd.joint_sbd import JointSBD
from sb3_sbd.sac_sbd.sac_sbd import SACSBD

#: Algorithms sb3-sbd adds to RL Zoo, by the name ``--algo`` takes.
ZOO_ALGOS = {"sac_sbd": SACSBD, "joint_sbd": JointSBD}


def hyperparams_dir() -> pathlib.Path:
    """The folder of the package's RL Zoo hyperparameter files (installed copy, else the source tree's)."""
    package = pathlib.Path(__file__).parents[1]
    installed = package / "hyperparams"
    return installed if installed.is_dir() else package.parent / "hyperparams"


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
    (:func:`sb3_sbd.common.safe_yaml.load_yaml`) and the model's step counts from its zip's JSON.

    :param run_dir: the run folder
    :param model_file: a model file of the run other than its final ``<env>.zip`` (e.g. ``rl_model_30000_steps.zip``)
    :raises ValueError: when the folder is not an RL Zoo run folder
    :raises FileNotFoundError: when the model file is missing (the final one: the run has not finished)
    """
    run_dir = pathlib.Path(run_dir)
    args_file = _args_file(run_dir)
    args = _yaml_dict(args_file)
    config = saved_config(run_dir)
    if not isinstance(args.get("env"), str):
        raise ValueError(f"{args_file} does not name the run's env")
    model = run_dir / (model_file or f"{args['env']}.zip")
    if not model.is_file():
        if model_file:
            found = sorted(path.name for path in run_dir.glob("*.zip"))
            raise FileNotFoundError(f"{model} is missing; the run's checkpoints: {found}")
        raise FileNotFoundError(f"{model} is missing: the run has not finished (its checkpoints are checkpoint_*_steps.zip)")
    reached, target = training_progress(model)
    return ZooRun(args["env"], args, config, model, reached, target)


def resumed_from(run_dir: str | pathlib.Path) -> tuple[pathlib.Path, int] | None:
    """
    Where a run folder's training resumed from: the run folder and the training steps of the checkpoint it was
    given with ``-i`` (``--trained-agent``), as ``python -m sb3_sbd methods train --resume`` gives it; None for a
    run from scratch or from a model that is not in an RL Zoo run folder.

    :raises ValueError: when the folder is not an RL Zoo run folder
    :raises FileNotFoundError: when the checkpoint it resumed from is gone (its step count is read from it)
    """
    checkpoint = _yaml_dict(_args_file(pathlib.Path(run_dir))).get("trained_agent")
    if not checkpoint:
        return None
    checkpoint = pathlib.Path(checkpoint)
    sibling = pathlib.Path(run_dir).parent / checkpoint.parent.name / checkpoint.name
    if not checkpoint.is_absolute() and not checkpoint.exists() and sibling.exists():
        checkpoint = sibling  # a relative -i read from another working directory: methods train resumes from a sibling
    if not is_run_folder(checkpoint.parent):
        return None
    if not checkpoint.is_file():
        raise FileNotFoundError(f"{run_dir} resumed from {checkpoint}, which is gone: its step count is not known")
    reached, _ = training_progress(checkpoint)
    if reached is None:
        raise ValueError(f"{checkpoint}, which {run_dir} resumed from, does not record its num_timesteps")
    return checkpoint.parent, reached


def resume_chain(run_dir: str | pathlib.Path) -> tuple[list[pathlib.Path], list[int]]:
    """
    The folders of a run resumed from checkpoints of earlier folders, earliest first, and the training steps of
    each checkpoint resumed from (one fewer): ``([run_dir], [])`` for a run from scratch.

    :raises ValueError: for a chain that comes back to a folder it passed
    """
    folders = [pathlib.Path(run_dir)]
    steps: list[int] = []
    while (previous := resumed_from(folders[0])) is not None:
        folder, reached = previous
        if any(folder.resolve() == seen.resolve() for seen in folders):
            raise ValueError(f"{run_dir}'s resume chain comes back to {folder}")
        folders.insert(0, folder)
        steps.insert(0, reached)
    return folders, steps


def is_run_folder(path: str | pathlib.Path) -> bool:
    """Whether a folder is an RL Zoo run folder: one ``<env>/args.yml`` inside."""
    return len(_args_files(pathlib.Path(path))) == 1


def saved_config(run_dir: str | pathlib.Path) -> dict[str, Any]:
    """
    The hyperparameters RL Zoo saved with a run (``<env>/config.yml``; {} when it saved none), read as plain data.

    :raises ValueError: when the folder is not an RL Zoo run folder
    """
    config_file = _args_file(pathlib.Path(run_dir)).parent / "config.yml"
    return _yaml_dict(config_file) if config_file.is_file() else {}


def _args_files(run_dir: pathlib.Path) -> list[pathlib.Path]:
    """The ``<env>/args.yml`` files in a folder: one in an RL Zoo run folder."""
    return list(run_dir.glob("*/args.yml"))


def _args_file(run_dir: pathlib.Path) -> pathlib.Path:
    """
    :raises ValueError: when the folder is not an RL Zoo run folder
    """
    args_files = _args_files(run_dir)
    if len(args_files) != 1:
        raise ValueError(f"{run_dir} is not an RL Zoo run folder (expected one <env>/args.yml inside)")
    return args_files[0]


def _yaml_dict(path: pathlib.Path) -> dict[str, Any]:
    data = load_yaml(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a YAML mapping")
    return data


def yml_entry(config: str | pathlib.Path, env_id: str) -> dict[str, Any]:
    """
    The entry of an RL Zoo hyperparameter file that ``rl_zoo3 train --env <env_id>`` reads, as plain data: the
    file's entry for ``env_id``, or its ``default`` entry where it has none (as rl_zoo3 does). The one reader of
    the hyperparameter files: :func:`read_entry` and the method runner's tables read them through it.

    :param config: an RL Zoo hyperparameter file
    :param env_id: the env to train
    :raises ValueError: when the file has neither an entry for ``env_id`` nor a ``default`` one
    """
    config = pathlib.Path(config)
    entries = _yaml_dict(config)
    if env_id not in entries and "default" not in entries:
        raise ValueError(f"{config} has no entry for {env_id} and no default entry; its entries: {', '.join(entries)}")
    return dict(entries[env_id] if env_id in entries else entries["default"])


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
    (:func:`sb3_sbd.common.safe_yaml.read_python_value`).

    :param config: an RL Zoo hyperparameter file, e.g. :func:`default_config` of ``"sac_sbd"``
    :param env_id: the env to train
    :raises ValueError: when the file has neither an entry for ``env_id`` nor a ``default`` one, or when the entry
        asks for what only ``rl_zoo3 train`` builds (several envs, VecNormalize, wrappers, action noise)
    """
    entry = yml_entry(config, env_id)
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
    patch_train(rl_zoo3.train)
    saved = sys.argv
    sys.argv = ["rl_zoo3 train", *argv]
    try:
        rl_zoo3.train.train()
    finally:
        sys.argv = saved


def _option(argv: Sequence[str], *names: str) -> tuple[int, str, bool] | None:
    """
    Where the last ``NAME VALUE`` or ``--name=VALUE`` of ``argv`` is: (index of the token that holds the value, the
    value, whether it is the ``=`` form), or None.
    """
    found = None
    for i, token in enumerate(argv):
        if token in names and i + 1 < len(argv):
            found = (i + 1, argv[i + 1], False)
        elif token.startswith("--") and "=" in token and token.partition("=")[0] in names:
            found = (i, token.partition("=")[2], True)
    return found


def _values(argv: Sequence[str], *names: str) -> list[str]:
    """The values of an ``nargs="+"`` option (the tokens after it up to the next option)."""
    for i, token in enumerate(argv):
        if token in names:
            values = []
            for value in argv[i + 1 :]:
                if value.startswith("-"):
                    break
                values.append(value)
            return values
    return []


def close_env_ids(env_id: str, n: int = 5) -> list[str]:
    """The registered gymnasium ids closest to ``env_id`` (sb3-sbd's envs first among equals)."""
    import gymnasium as gym

    from sb3_sbd.envs import ENV_IDS

    registered = sorted(gym.envs.registry, key=lambda name: name not in ENV_IDS)
    return difflib.get_close_matches(env_id, registered, n=n, cutoff=0.5)


def unknown_env_message(env_id: str) -> str:
    """One line for an env id that gymnasium does not know, with the registered ids close to it."""
    from sb3_sbd.envs import ENV_IDS

    close = close_env_ids(env_id)
    hint = f"did you mean {', '.join(close)}?" if close else f"sb3-sbd's envs: {', '.join(ENV_IDS)}"
    return f"Unknown env id {env_id!r}: {hint}"


def check_train_arguments(argv: Sequence[str]) -> list[str]:
    """
        ``rl_zoo3 train``'s arguments checked before RL Zoo reads them, so that a mistake is one line that says what was
        looked for, not a traceback or, worse, a new run: an env id that is not registered (with the registered ids
        close to it), and a resume (``-i``/``--trained-agent``) from an empty path (a ``$(ls ...)`` that matched
        nothing, which RL Zoo would take for no ``-i`` at all and start from scratch), a missing file or an unreadable
        checkpoint. ``-i`` of a run folder stands for the newest checkpoint in it
    (:func:`sb3_sbd.common.checkpoints.latest_checkpoint`).

        :param argv: the arguments after ``rl_zoo3 train``
        :return: the arguments to run, ``-i <folder>`` replaced by ``-i <its newest checkpoint>``
        :raises SystemExit: with the message, for each of the mistakes above
    """
    import importlib

    import gymnasium as gym

    argv = list(argv)
    env = _option(argv, "--env")
    if env is not None:
        for module in _values(argv, "--gym-packages"):
            importlib.import_module(module)
        if env[1] not in gym.envs.registry:
            raise SystemExit(f"rl_zoo3 train: {unknown_env_message(env[1])}")
    given = _option(argv, "-i", "--trained-agent")
    if given is None:
        return argv
    index, value, inline = given
    algo = (_option(argv, "--algo") or (0, "<algo>", False))[1]
    runs = pathlib.Path((_option(argv, "-f", "--log-folder") or (0, "logs", False))[1]) / algo
    env_id = env[1] if env is not None else "<env>"
    if not value.strip():
        found = sorted(runs.glob(f"{env_id}_*/{checkpoints.CHECKPOINT_GLOB}"), key=checkpoints.checkpoint_steps)
        where = f"the newest under {runs}: {found[-1]}" if found else f"there is none under {runs}"
        raise SystemExit(
            "rl_zoo3 train: -i was given an empty path, so there is nothing to resume (RL Zoo would start a new run "
            f"from scratch); give a checkpoint ({where}) or a run folder, whose newest checkpoint is resumed"
        )
    path = pathlib.Path(value)
    if path.is_dir():
        latest = checkpoints.latest_checkpoint(path)
        if latest is None:
            raise SystemExit(f"rl_zoo3 train: -i {path}: the folder holds no {checkpoints.CHECKPOINT_GLOB} to resume from")
        print(f"Resuming from the newest checkpoint of {path}: {latest.name}")
        argv[index] = f"--trained-agent={latest}" if inline else str(latest)
        return argv
    if not path.is_file() or path.suffix != ".zip":
        near = sorted(p.name for p in path.parent.glob(checkpoints.CHECKPOINT_GLOB)) if path.parent.is_dir() else []
        besides = f"; the checkpoints beside it: {', '.join(near)}" if near else f"; {path.parent} holds no checkpoint"
        what = "no such file" if not path.is_file() else "not a model zip"
        raise SystemExit(f"rl_zoo3 train: -i {path}: {what}{besides}")
    try:
        checkpoints.read_checkpoint_record(path)
    except ValueError as e:
        raise SystemExit(f"rl_zoo3 train: -i {path}: not a readable model or checkpoint ({e})") from None
    return argv


def patch_train(train_module: ModuleType | None = None) -> None:
    """Make ``rl_zoo3.train.train`` check its command line first (:func:`check_train_arguments`)."""
    if train_module is None:
        import rl_zoo3.train

        train_module = rl_zoo3.train
    original = train_module.train
    if getattr(original, "_sb3_sbd_patched", False):
        return

    @functools.wraps(original)
    def checked_train(*args: Any, **kwargs: Any) -> Any:
        sys.argv[1:] = check_train_arguments(sys.argv[1:])
        return original(*args, **kwargs)

    checked_train._sb3_sbd_patched = True  # type: ignore[attr-defined]
    train_module.train = checked_train  # type: ignore[attr-defined]


def patch_experiment_manager(exp_manager_module: ModuleType | None = None) -> None:
    """
    Make sb3-sbd's hyperparameter file the default config of its algorithms: when no ``--conf-file`` is given,
    rl_zoo3 looks for ``rl_zoo3/hyperparams/<algo>.yml``, which does not exist for them. Also resume runs from
    sb3-sbd's checkpoints (:func:`_patch_resume`) and give ``--optimize`` the samplers of :mod:`sb3_sbd.experiments.hpo`.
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
    _patch_hyperparameter_checks(manager_cls, exp_manager_module)
    from sb3_sbd.experiments import hpo  # --optimize: the samplers of sb3-sbd's algorithms and of the meta PPO

    hpo.register_samplers()
    hpo.patch_objective(manager_cls)


#: Entries of a hyperparameter file that rl_zoo3 passes to ``eval`` when they are strings
_EVALUATED_KEYS = ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs", "monitor_kwargs", "normalize")


def check_zoo_hyperparams(hyperparams: dict[str, Any], names: dict[str, Any], where: str) -> dict[str, Any]:
    """
    The entry of an RL Zoo hyperparameter file as ``rl_zoo3 train`` is about to use it, with nothing left that
    would run code the file names: each string rl_zoo3 passes to ``eval`` (``policy_kwargs``,
    ``replay_buffer_class``, ``replay_buffer_kwargs``, ``monitor_kwargs``, ``normalize``) is read with
    :func:`~sb3_sbd.common.safe_yaml.read_python_value` and replaced by its value (literals, ``dict(...)``, classes of
    ``names``); each ``callback`` must name a callback class (a subclass of SB3's ``BaseCallback``), each
    ``env_wrapper`` a gymnasium ``Wrapper``, each ``vec_env_wrapper`` a ``VecEnvWrapper``, a dotted ``policy`` a
    ``BasePolicy``: rl_zoo3 imports whatever such an entry names and calls it (``builtins.open`` with the entry's
    arguments would run).

    :param hyperparams: the entry (changed in place and returned)
    :param names: the names its expressions may use (the classes of the module where rl_zoo3 evaluates them)
    :param where: the file and entry, for the messages
    :raises ValueError: for an entry that would run code, naming it
    """
    import gymnasium as gym
    from stable_baselines3.common.buffers import ReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.policies import BasePolicy
    from stable_baselines3.common.vec_env import VecEnvWrapper

    for key in _EVALUATED_KEYS:
        if isinstance(hyperparams.get(key), str):
            try:
                hyperparams[key] = read_python_value(hyperparams[key], names)
            except ValueError as e:
                raise ValueError(f"{where}: {key} {e}") from None
    buffer_class = hyperparams.get("replay_buffer_class")
    if buffer_class is not None and not (isinstance(buffer_class, type) and issubclass(buffer_class, ReplayBuffer)):
        raise ValueError(f"{where}: replay_buffer_class must be a ReplayBuffer class, got {buffer_class!r}")
    for key, base in (("callback", BaseCallback), ("env_wrapper", gym.Wrapper), ("vec_env_wrapper", VecEnvWrapper)):
        for item in _as_list(hyperparams.get(key)):
            name = next(iter(item)) if isinstance(item, dict) and len(item) == 1 else item
            if isinstance(name, base if key == "callback" else type):
                continue  # an object (callback) or class (wrapper) a Python config gave
            if not isinstance(name, str):
                raise ValueError(
                    f"{where}: a {key} entry is a dotted class name or one {{name: keywords}} mapping, got {item!r}"
                )
            _check_named_class(name, base, key, where)
    policy = hyperparams.get("policy")
    if isinstance(policy, str) and "." in policy:
        _check_named_class(policy, BasePolicy, "policy", where)
    return hyperparams


def _check_named_class(name: str, base: type, key: str, where: str) -> None:
    """Refuse a dotted name that is not a subclass of ``base`` (importing its module, as rl_zoo3 will)."""
    import importlib

    module_name, _, attribute = name.rpartition(".")
    try:
        found = getattr(importlib.import_module(module_name), attribute) if module_name else None
    except (ImportError, AttributeError) as e:
        raise ValueError(f"{where}: the {key} {name!r} cannot be imported ({e})") from None
    if not (isinstance(found, type) and issubclass(found, base)):
        raise ValueError(
            f"{where}: the {key} {name!r} is not a subclass of {base.__module__}.{base.__qualname__}; rl_zoo3 would call "
            "it with the entry's arguments"
        )


def _patch_hyperparameter_checks(manager_cls: Any, exp_manager_module: ModuleType) -> None:
    """Check the entry of a yml ``--conf-file`` (:func:`check_zoo_hyperparams`) before rl_zoo3 evaluates it."""
    original = manager_cls._preprocess_hyperparams
    import torch as th
    from torch import nn

    classes = {name: value for name, value in vars(exp_manager_module).items() if isinstance(value, type)}
    names = {**classes, "nn": nn, "th": th}

    @functools.wraps(original)
    def _preprocess_hyperparams(self: Any, hyperparams: dict[str, Any]) -> Any:
        config = str(self.config)
        if config.endswith((".yml", ".yaml")):  # a Python config is code: it ran already
            check_zoo_hyperparams(hyperparams, names, f"{config} (entry of {self.env_name.gym_id})")
        return original(self, hyperparams)

    manager_cls._preprocess_hyperparams = _preprocess_hyperparams


def _patch_resume(manager_cls: Any) -> None:
    """
    Resume runs with sb3-sbd's checkpoints (see :mod:`sb3_sbd.common.checkpoints`): ``-i`` of a checkpoint, or of any model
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
        if self.algo in ZOO_ALGOS or checkpoints.is_checkpoint(self.trained_agent):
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
