"""
sb3-sbd: skill behavior diversification and skill composition on Stable-Baselines3.

``import sb3_sbd`` registers the envs and gives the public names of :data:`__all__` (docs/api.md describes each),
each imported from its sub-package on first use: ``from sb3_sbd import SACSBD`` imports SACSBD's modules and not
composition's, and the names of the paper's layer (:func:`make_composed_env`, :func:`evaluate_shipped_meta`,
:func:`load_shipped_meta_policy`, :func:`shipped_meta_policies`) leave the command modules unimported until used
(``python -m sb3_sbd.experiments.methods`` would then warn that runpy found the module already imported). The
module paths of sb3-sbd 0.1 that saved models name keep resolving (:mod:`sb3_sbd.common.moved_modules`).
"""

import importlib
from typing import TYPE_CHECKING, Any

from sb3_sbd.common.rendering import choose_gl_backend

choose_gl_backend()  # before the envs import mujoco, which reads MUJOCO_GL once: offscreen when there is no display

from sb3_sbd.common import moved_modules
from sb3_sbd.envs import register_envs

if TYPE_CHECKING:
    from sb3_sbd.analysis.evaluation import evaluate_success
    from sb3_sbd.composition import (
        FlatHybridAction,
        FrozenMetaPolicy,
        FrozenPrimitive,
        HierarchicalSkillEnv,
        MetaPolicy,
        as_primitive,
        load_meta_policy,
        load_primitive,
        save_meta_policy,
        shipped_primitives,
    )
    from sb3_sbd.experiments.composed_env import make_composed_env
    from sb3_sbd.experiments.evaluate_meta import evaluate_shipped_meta
    from sb3_sbd.experiments.shipped_meta import load_shipped_meta_policy, shipped_meta_policies
    from sb3_sbd.joint_sbd import JointSBD
    from sb3_sbd.sac_sbd import SACSBD

register_envs()
moved_modules.install()

#: Public names, imported on first use (see the module docstring): name -> the module that gives it.
_PUBLIC = {
    "SACSBD": "sb3_sbd.sac_sbd",
    "JointSBD": "sb3_sbd.joint_sbd",
    "evaluate_success": "sb3_sbd.analysis.evaluation",
    **dict.fromkeys(
        [
            "FlatHybridAction",
            "FrozenMetaPolicy",
            "FrozenPrimitive",
            "HierarchicalSkillEnv",
            "MetaPolicy",
            "as_primitive",
            "load_meta_policy",
            "load_primitive",
            "save_meta_policy",
            "shipped_primitives",
        ],
        "sb3_sbd.composition",
    ),
    "make_composed_env": "sb3_sbd.experiments.composed_env",
    "evaluate_shipped_meta": "sb3_sbd.experiments.evaluate_meta",
    "load_shipped_meta_policy": "sb3_sbd.experiments.shipped_meta",
    "shipped_meta_policies": "sb3_sbd.experiments.shipped_meta",
}


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sb3_sbd' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})


__version__ = "0.1.0"

__all__ = [
    "SACSBD",
    "FlatHybridAction",
    "FrozenMetaPolicy",
    "FrozenPrimitive",
    "HierarchicalSkillEnv",
    "JointSBD",
    "MetaPolicy",
    "__version__",
    "as_primitive",
    "evaluate_shipped_meta",
    "evaluate_success",
    "load_meta_policy",
    "load_primitive",
    "load_shipped_meta_policy",
    "make_composed_env",
    "register_envs",
    "save_meta_policy",
    "shipped_meta_policies",
    "shipped_primitives",
]
