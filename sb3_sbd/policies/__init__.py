"""Policies of sb3-sbd."""

from sb3_sbd.latent_space import HybridBox
from sb3_sbd.policies.discriminator import Discriminator, MultiAgentDiscriminator
from sb3_sbd.policies.marl_policy import MARLPolicy, MARLSBDPolicy
from sb3_sbd.policies.meta_policy import HybridDistribution, MetaPolicy
from sb3_sbd.policies.normalizer import ObservationNormalizer
from sb3_sbd.policies.sac_policy import MlpPolicy, SACSBDPolicy

__all__ = [
    "Discriminator",
    "HybridBox",
    "HybridDistribution",
    "MARLPolicy",
    "MARLSBDPolicy",
    "MetaPolicy",
    "MlpPolicy",
    "MultiAgentDiscriminator",
    "ObservationNormalizer",
    "SACSBDPolicy",
]
