"""
What RL Zoo needs to know about sb3-sbd: the algorithm names it adds to ``rl_zoo3.ALGOS`` and their default
hyperparameter files.

rl_zoo3 checks ``--algo`` against ``ALGOS`` before it imports ``--gym-packages``, and reads the default config from
its own package folder, so neither can be reached from the command line. ``sb3_sbd_zoo_hook`` (installed with a
``.pth`` file, see the README) calls :func:`register_algos` and :func:`patch_experiment_manager` right after
rl_zoo3 imports the modules that hold them, so that the literal ``rl_zoo3 train --algo sac_sbd --env JacoPick-v0``
works. From Python, calling :func:`register_algos` does the same.

On a machine without a display the hook also keeps ``rl_zoo3 enjoy`` from opening a window for sb3-sbd's envs
(:func:`render_without_display`) and makes ``rl_zoo3 plot_train`` write its figure to a file
(:func:`save_plots_without_display`).
"""

from __future__ import annotations

import functools
import inspect
import pathlib
import re
import sys
import warnings
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import yaml

from sb3_sbd.envs import ENV_IDS
from sb3_sbd.joint import JointSBD
from sb3_sbd.rendering import has_display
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


def render_without_display(utils_module: ModuleType | None = None) -> None:
    """
    Without a display, make ``rl_zoo3.utils.create_test_env`` build sb3-sbd's envs without ``render_mode="human"``
    (a window, which cannot open there: GLFW aborts the process), so that ``rl_zoo3 enjoy`` runs its episodes and
    says how to film them instead. With a display, or an explicit ``render_mode``, nothing changes.
    """
    if utils_module is None:
        import rl_zoo3.utils

        utils_module = rl_zoo3.utils
    original = utils_module.create_test_env
    if getattr(original, "_sb3_sbd_patched", False):
        return
    signature = inspect.signature(original)

    @functools.wraps(original)
    def create_test_env(*args: Any, **kwargs: Any) -> Any:
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        env_kwargs = bound.arguments["env_kwargs"] or {}
        human = bound.arguments["should_render"] and "render_mode" not in env_kwargs
        if human and str(bound.arguments["env_id"]) in ENV_IDS and not has_display():
            bound.arguments["should_render"] = False
            print(
                "sb3-sbd: no display, so no window: the episodes run without rendering; "
                "`python -m rl_zoo3.record_video` (same arguments) films them to an mp4",
                file=sys.stderr,
            )
            # enjoy still calls render("human") every step, which SB3 answers with this warning
            warnings.filterwarnings("ignore", message="You tried to render a VecEnv with mode='human'")
        return original(*bound.args, **bound.kwargs)

    create_test_env._sb3_sbd_patched = True  # type: ignore[attr-defined]
    utils_module.create_test_env = create_test_env  # type: ignore[attr-defined]


class _SavingPyplot:
    """matplotlib.pyplot, except that ``show()`` writes each open figure to a PNG in the working directory."""

    def __init__(self, pyplot: ModuleType) -> None:
        self._pyplot = pyplot

    def __getattr__(self, name: str) -> Any:
        if name == "_pyplot":
            raise AttributeError(name)
        return getattr(self._pyplot, name)

    def show(self, *args: Any, **kwargs: Any) -> None:
        for number in self._pyplot.get_fignums():
            figure = self._pyplot.figure(number)
            stem = re.sub(r"\W+", "_", figure.get_label() or f"figure {number}").strip("_").lower()
            path = pathlib.Path(f"{stem}.png")
            figure.savefig(path)
            print(f"sb3-sbd: no display, so no window: saved the figure to {path}", file=sys.stderr)


def save_plots_without_display(plot_module: ModuleType) -> None:
    """
    Without a display, make a plot script of rl_zoo3 (``rl_zoo3 plot_train``) save its figures instead of showing
    them: matplotlib falls back to its non-interactive Agg backend there, whose ``show()`` shows nothing.
    """
    if not has_display() and not isinstance(plot_module.plt, _SavingPyplot):
        plot_module.plt = _SavingPyplot(plot_module.plt)  # type: ignore[attr-defined]
