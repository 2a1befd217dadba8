"""sb3-sbd: skill behavior diversification and skill composition on Stable-Baselines3."""

from sb3_sbd.rendering import choose_gl_backend

choose_gl_backend()  # before the envs import mujoco, which reads MUJOCO_GL once: offscreen when there is no display

from sb3_sbd.composed_env import make_composed_env
from sb3_sbd.envs import register_envs
from sb3_sbd.evaluate_meta import evaluate_shipped_meta
from sb3_sbd.evaluation import evaluate_success
from sb3_sbd.frozen_meta import FrozenMetaPolicy, load_meta_policy, save_meta_policy
from sb3_sbd.policies import MetaPolicy
from sb3_sbd.primitives import FrozenPrimitive, as_primitive, load_primitive, shipped_primitives
from sb3_sbd.sac_sbd import SACSBD
from sb3_sbd.shipped_meta import load_shipped_meta_policy, shipped_meta_policies
from sb3_sbd.two_level import JointSBD
from sb3_sbd.wrappers import FlatHybridAction, HierarchicalSkillEnv

register_envs()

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
