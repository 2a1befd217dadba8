"""
RL Zoo's scripts on a machine without a display, for sb3-sbd's envs: ``rl_zoo3 enjoy`` runs without a window
(:func:`render_without_display`) and ``rl_zoo3 plot_train`` writes its figure to a file beside the runs
(:func:`save_plots_without_display`). ``sb3_sbd_zoo_hook`` calls them right after rl_zoo3 imports the modules they
change; with a display they change nothing, except that ``plot_train`` refuses, with or without one, to draw an
empty figure (runs shorter than its moving-average window, which it would leave out without a word).
"""

from __future__ import annotations

import argparse
import functools
import inspect
import os
import pathlib
import re
import sys
import warnings
from types import ModuleType
from typing import Any

from sb3_sbd.common.rendering import has_display
from sb3_sbd.envs import ENV_IDS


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
    """
    matplotlib.pyplot, except that ``show()`` writes each open figure to a PNG: in ``out_dir`` (``plot_train``'s
    ``<exp-folder>/<algo>``, set before each call) or else the working directory.
    """

    def __init__(self, pyplot: ModuleType) -> None:
        self._pyplot = pyplot
        self.out_dir: pathlib.Path | None = None

    def __getattr__(self, name: str) -> Any:
        if name in ("_pyplot", "out_dir"):
            raise AttributeError(name)
        return getattr(self._pyplot, name)

    def show(self, *args: Any, **kwargs: Any) -> None:
        for number in self._pyplot.get_fignums():
            figure = self._pyplot.figure(number)
            stem = re.sub(r"\W+", "_", figure.get_label() or f"figure {number}").strip("_").lower()
            path = (self.out_dir or pathlib.Path()) / f"{stem}.png"
            figure.savefig(path)
            print(f"sb3-sbd: no display, so no window: saved the figure to {path}", file=sys.stderr)


def _plot_train_arguments(argv: list[str]) -> argparse.Namespace:
    """The options of ``rl_zoo3 plot_train`` that say which runs it plots and how (the rest are left alone)."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("-a", "--algo", default=None)
    parser.add_argument("-e", "--env", nargs="+", default=[])
    parser.add_argument("-f", "--exp-folder", default=None)
    parser.add_argument("-w", "--episode-window", type=int, default=100)
    parser.add_argument("-y", "--y-axis", default="reward")
    return parser.parse_known_args(argv)[0]


def plot_train_episodes(exp_folder: str, algo: str, envs: list[str]) -> dict[str, int]:
    """
    Finished episodes of each run folder that ``rl_zoo3 plot_train -a algo -e envs -f exp_folder`` plots (those of
    ``<exp_folder>/<algo>`` whose name contains an env id, as it picks them), from their Monitor files.
    """
    from stable_baselines3.common.monitor import LoadMonitorResultsError, load_results

    log_path = pathlib.Path(exp_folder) / algo
    counts: dict[str, int] = {}
    if not log_path.is_dir():
        return counts
    for entry in sorted(os.scandir(log_path), key=lambda entry: entry.name):
        if entry.is_dir() and any(env in entry.name for env in envs):
            try:
                counts[entry.path] = len(load_results(entry.path))
            except LoadMonitorResultsError:
                counts[entry.path] = 0
    return counts


def check_plot_train(argv: list[str]) -> argparse.Namespace:
    """
    What ``rl_zoo3 plot_train`` would draw nothing of, said before it draws: no run folder, or runs that all have
    fewer episodes than the moving-average window (``-w``, 100 by default), which it leaves out silently.

    :raises SystemExit: with the message and the ``-w`` that would plot the runs
    """
    args = _plot_train_arguments(argv)
    if args.algo is None or args.exp_folder is None or not args.env:
        return args  # rl_zoo3's own parser says what is missing
    counts = plot_train_episodes(args.exp_folder, args.algo, args.env)
    where = f"{pathlib.Path(args.exp_folder) / args.algo}"
    if not counts:
        raise SystemExit(f"rl_zoo3 plot_train: no run folder of {', '.join(args.env)} under {where}")
    if max(counts.values()) < args.episode_window:
        most = max(counts.values())
        runs = ", ".join(f"{pathlib.Path(path).name}: {n}" for path, n in counts.items())
        advice = f"rerun with -w {max(1, most // 5)} (at most {most})" if most else "train until an episode ends"
        raise SystemExit(
            f"rl_zoo3 plot_train: nothing to plot: every run has fewer finished episodes than the moving-average "
            f"window of {args.episode_window} (-w), which plot_train would leave out of an empty figure ({runs}); {advice}"
        )
    return args


def save_plots_without_display(plot_module: ModuleType) -> None:
    """
    Make ``rl_zoo3 plot_train`` refuse an empty figure (:func:`check_plot_train`) and, without a display, save its
    figures beside the runs (``<exp-folder>/<algo>/<figure>.png``) instead of showing them: matplotlib falls back to
    its non-interactive Agg backend there, whose ``show()`` shows nothing.
    """
    if not has_display() and not isinstance(plot_module.plt, _SavingPyplot):
        plot_module.plt = _SavingPyplot(plot_module.plt)  # type: ignore[attr-defined]
    original = getattr(plot_module, "plot_train", None)
    if original is None or getattr(original, "_sb3_sbd_patched", False):
        return

    @functools.wraps(original)
    def plot_train(*args: Any, **kwargs: Any) -> Any:
        checked = check_plot_train(sys.argv[1:])
        if isinstance(plot_module.plt, _SavingPyplot) and checked.exp_folder and checked.algo:
            plot_module.plt.out_dir = pathlib.Path(checked.exp_folder) / checked.algo
        return original(*args, **kwargs)

    plot_train._sb3_sbd_patched = True  # type: ignore[attr-defined]
    plot_module.plot_train = plot_train  # type: ignore[attr-defined]
