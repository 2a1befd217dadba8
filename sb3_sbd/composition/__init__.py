"""
Skill composition: frozen primitives in NumPy (``frozen``, ``resolve``, the shipped ones in ``shipped``), the
meta-level env that runs them (``hierarchical``), the meta policy over its hybrid actions (``meta_policy``), its
frozen NumPy copy (``frozen_meta``) and the per-episode advantage normalisation of its PPO (``advantages``).
"""

from sb3_sbd.composition.advantages import EpisodeAdvantageNormalization
from sb3_sbd.composition.frozen import FrozenPrimitive, InputNormalization
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy, load_meta_policy, save_meta_policy
from sb3_sbd.composition.hierarchical import FlatHybridAction, HierarchicalSkillEnv
from sb3_sbd.composition.meta_policy import HybridDistribution, MetaPolicy
from sb3_sbd.composition.resolve import as_primitive
from sb3_sbd.composition.shipped import load_primitive, primitive_path, read_manifest, shipped_primitives

__all__ = [
    "EpisodeAdvantageNormalization",
    "FlatHybridAction",
    "FrozenMetaPolicy",
    "FrozenPrimitive",
    "HierarchicalSkillEnv",
    "HybridDistribution",
    "InputNormalization",
    "MetaPolicy",
    "as_primitive",
    "load_meta_policy",
    "load_primitive",
    "primitive_path",
    "read_manifest",
    "save_meta_policy",
    "shipped_primitives",
]
