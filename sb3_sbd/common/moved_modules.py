"""
The module paths of sb3-sbd 0.1 that saved files name, resolved to the modules that hold their classes now.

SB3 zips pickle the policy class, the replay buffer class and spaces by module path
(``sb3_sbd.policies.sac_policy.SACSBDPolicy``, ``sb3_sbd.buffers.LatentReplayBuffer``,
``sb3_sbd.latent_space.HybridBox``), and RL Zoo run folders name wrappers, callbacks and policies in their
``config.yml`` (``sb3_sbd.wrappers.HierarchicalSkillEnv``, ``sb3_sbd.checkpoints.ResumableCheckpointCallback``).
``import sb3_sbd`` puts :class:`MovedModuleFinder` first on ``sys.meta_path``: importing an old path gives the new
module itself, so an old file's classes are the package's own. New code imports the new paths.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
from collections.abc import Sequence

#: Old module path -> the module holding its contents now (None: an old package kept only as its modules' parent).
MOVED_MODULES: dict[str, str | None] = {
    "sb3_sbd.buffers": "sb3_sbd.sac_sbd.buffers",
    "sb3_sbd.callbacks": "sb3_sbd.analysis.callbacks",
    "sb3_sbd.checkpoints": "sb3_sbd.common.checkpoints",
    "sb3_sbd.demonstrations": "sb3_sbd.sac_sbd.demonstrations",
    "sb3_sbd.diversity": "sb3_sbd.analysis.diversity",
    "sb3_sbd.latent_space": "sb3_sbd.common.latent_space",
    "sb3_sbd.policies": None,
    "sb3_sbd.policies.discriminator": "sb3_sbd.sac_sbd.discriminator",
    "sb3_sbd.policies.marl_policy": "sb3_sbd.joint_sbd.policies",
    "sb3_sbd.policies.meta_policy": "sb3_sbd.composition.meta_policy",
    "sb3_sbd.policies.normalizer": "sb3_sbd.common.normalizer",
    "sb3_sbd.policies.sac_policy": "sb3_sbd.sac_sbd.policies",
    "sb3_sbd.primitives": "sb3_sbd.composition",
    "sb3_sbd.two_level": "sb3_sbd.joint_sbd.joint_sbd",
    "sb3_sbd.wrappers": "sb3_sbd.composition",
    "sb3_sbd.wrappers.hierarchical": "sb3_sbd.composition.hierarchical",
}


class _MovedModuleLoader(importlib.abc.Loader):
    """
    Gives the module an old path names: the new module (imported on first use), or an empty package.

    :param target: the new module's path, or None for an old package that only parents moved modules
    """

    def __init__(self, target: str | None) -> None:
        self.target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        if self.target is not None:
            return importlib.import_module(self.target)
        package = types.ModuleType(spec.name, f"{spec.name}, a package of sb3-sbd 0.1: see {__name__}.")
        package.__path__ = []
        return package

    def exec_module(self, module: types.ModuleType) -> None:
        """Nothing to run: the new module ran when it was imported."""


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths of :data:`MOVED_MODULES` (before the path finder, which would load a file twice)."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED_MODULES:
            return None
        return importlib.machinery.ModuleSpec(fullname, _MovedModuleLoader(MOVED_MODULES[fullname]))


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())
