"""
RL Zoo's scripts on a machine without a display, for sb3-sbd's envs: ``rl_zoo3 enjoy`` runs without a window
(:func:`render_without_display`) and ``rl_zoo3 plot_train`` writes its figure to a file
(:func:`save_plots_without_display`). ``sb3_sbd_zoo_hook`` calls them right after rl_zoo3 imports the modules they
change; with a display they change nothing.
"""

from __future__ import annotations

import functools
import inspect
import pathlib
import re
import sys
import warnings
from types import ModuleType
from typing import Any

from sb3_sbd.envs import ENV_IDS
from sb3_sbd.rendering import has_display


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
