"""Environment wrappers of sb3-sbd."""

from sb3_sbd.latent_space import latent_observation_space
from sb3_sbd.wrappers.hierarchical import FlatHybridAction, HierarchicalSkillEnv
from sb3_sbd.wrappers.latent import LatentVecEnv

__all__ = [
    "FlatHybridAction",
    "HierarchicalSkillEnv",
    "LatentVecEnv",
    "latent_observation_space",
]
