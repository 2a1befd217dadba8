"""
What RL Zoo needs to know about sb3-sbd: the algorithm names it adds to ``rl_zoo3.ALGOS`` and their default
hyperparameter files.

rl_zoo3 checks ``--algo`` against ``ALGOS`` before it imports ``--gym-packages``, and reads the default config from
its own package folder, so neither can be reached from the command line. ``sb3_sbd_zoo_hook`` (installed with a
``.pth`` file, see the README) calls :func:`register_algos` and :func:`patch_experiment_manager` right after
rl_zoo3 imports the modules that hold them, so that the literal ``rl_zoo3 train --algo sac_sbd --env JacoPick-v0``
works. From Python, calling :func:`register_algos` does the same.
"""

from __future__ import annotations

import functools
import pathlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import yaml

from sb3_sbd.joint import JointSBD
from sb3_sbd.sac_sbd import SACSBD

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
    A finished RL Zoo run folder (``<log-folder>/<algo>/<env>_<n>/``).

    :param env_id: the run's env
    :param args: its command-line arguments (``<env>/args.yml``)
    :param config: its hyperparameters (``<env>/config.yml``; empty if the file is missing)
    :param model: the model file asked for (the final ``<env>.zip`` by default)
    """

    env_id: str
    args: dict[str, Any]
    config: dict[str, Any]
    model: pathlib.Path


def read_run(run_dir: str | pathlib.Path, model_file: str | None = None) -> ZooRun:
    """
    Read an RL Zoo run folder.

    :param run_dir: the run folder
    :param model_file: a model file of the run other than its final ``<env>.zip`` (e.g. ``rl_model_30000_steps.zip``)
    :raises ValueError: when the folder is not an RL Zoo run folder
    :raises FileNotFoundError: when the model file is missing (the final one: the run has not finished)
    """
    run_dir = pathlib.Path(run_dir)
    args_files = list(run_dir.glob("*/args.yml"))
    if len(args_files) != 1:
        raise ValueError(f"{run_dir} is not an RL Zoo run folder (expected one <env>/args.yml inside)")
    args = dict(yaml.load(args_files[0].read_text(), Loader=yaml.UnsafeLoader))
    config_file = args_files[0].parent / "config.yml"
    config = dict(yaml.load(config_file.read_text(), Loader=yaml.UnsafeLoader)) if config_file.is_file() else {}
    model = run_dir / (model_file or f"{args['env']}.zip")
    if not model.is_file():
        if model_file:
            found = sorted(path.name for path in run_dir.glob("*.zip"))
            raise FileNotFoundError(f"{model} is missing; the run's checkpoints: {found}")
        raise FileNotFoundError(f"{model} is missing: the run has not finished (its checkpoints are rl_model_*.zip)")
    return ZooRun(args["env"], args, config, model)


def register_algos(utils_module: ModuleType | None = None) -> None:
    """Add sb3-sbd's algorithms to ``rl_zoo3.utils.ALGOS`` (the dict that ``rl_zoo3.ALGOS`` also names)."""
    if utils_module is None:
        import rl_zoo3.utils

        utils_module = rl_zoo3.utils
    utils_module.ALGOS.update(ZOO_ALGOS)


def patch_experiment_manager(exp_manager_module: ModuleType | None = None) -> None:
    """
    Make sb3-sbd's hyperparameter file the default config of its algorithms: when no ``--conf-file`` is given,
    rl_zoo3 looks for ``rl_zoo3/hyperparams/<algo>.yml``, which does not exist for them.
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
