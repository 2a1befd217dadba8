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
from types import ModuleType
from typing import Any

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
