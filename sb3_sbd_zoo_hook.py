"""
Import hook that plugs sb3-sbd into RL Zoo (``rl_zoo3 train/enjoy --algo sac_sbd``), loaded at interpreter start by
``sb3_sbd_zoo.pth``. It imports only the standard library; sb3_sbd itself is imported once rl_zoo3 is. Errors are
not swallowed: if sb3_sbd fails to import, importing rl_zoo3 fails with the cause. Set ``SB3_SBD_NO_ZOO_HOOK=1`` to
turn the hook off. What it does to each module is in ``sb3_sbd.experiments.zoo`` and
``sb3_sbd.experiments.zoo_headless`` (``_TARGETS``): register the algorithms, make their yml the default config,
check ``rl_zoo3 train``'s env id and resume path before RL Zoo reads them and, without a display, keep ``enjoy`` from
opening a window for sb3-sbd's envs and make ``plot_train`` save its figure.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import os
import sys
from types import ModuleType
from typing import Any

# Module rl_zoo3 imports -> the functions (module.function) called with it right after it ran.
_TARGETS = {
    "rl_zoo3.utils": ("sb3_sbd.experiments.zoo.register_algos", "sb3_sbd.experiments.zoo_headless.render_without_display"),
    "rl_zoo3.exp_manager": ("sb3_sbd.experiments.zoo.patch_experiment_manager",),
    "rl_zoo3.train": ("sb3_sbd.experiments.zoo.patch_train",),
    "rl_zoo3.plots.plot_train": ("sb3_sbd.experiments.zoo_headless.save_plots_without_display",),
}


class _PostImportLoader(importlib.abc.Loader):
    """
    The module's own loader, plus the actions of sb3_sbd.experiments.zoo after the module ran. Everything else
    (``get_source``, ``get_code``, ``is_package``, ``get_filename``, ``get_resource_reader`` ...) is the own
    loader's, so that tracebacks, ``inspect`` and ``importlib.resources`` see the module as without the hook.
    """

    def __init__(self, loader: importlib.abc.Loader, actions: tuple[str, ...]) -> None:
        self._loader = loader
        self._actions = actions

    def __getattr__(self, name: str) -> Any:
        if name in ("_loader", "_actions"):  # not set yet (copy, pickle): no recursion through self._loader
            raise AttributeError(name)
        return getattr(self._loader, name)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        for action in self._actions:
            module_name, _, function = action.rpartition(".")
            try:
                actions = importlib.import_module(module_name)
            except ImportError as e:
                raise ImportError(f"sb3-sbd's RL Zoo hook could not import {module_name}: {e}") from e
            getattr(actions, function)(module)


class _ZooFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path, target=None):  # type: ignore[no-untyped-def]
        if fullname not in _TARGETS:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None and spec.loader is not None:
                spec.loader = _PostImportLoader(spec.loader, _TARGETS[fullname])  # type: ignore[arg-type]
                return spec
        return None


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once)."""
    if os.environ.get("SB3_SBD_NO_ZOO_HOOK") or any(isinstance(f, _ZooFinder) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _ZooFinder())


install()
