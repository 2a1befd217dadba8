"""Environment wrappers of sb3-sbd."""

from sb3_sbd.wrappers.diversity import DiversityReward, diversity_bonus
from sb3_sbd.wrappers.hierarchical import FlatHybridAction, HierarchicalSkillEnv
from sb3_sbd.wrappers.latent import LatentVecEnv, latent_observation_space

__all__ = [
    "DiversityReward",
    "FlatHybridAction",
    "HierarchicalSkillEnv",
    "LatentVecEnv",
    "diversity_bonus",
    "latent_observation_space",
]
