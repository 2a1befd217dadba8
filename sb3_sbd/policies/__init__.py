"""Policies of sb3-sbd."""

from sb3_sbd.policies.discriminator import Discriminator
from sb3_sbd.policies.sac_policy import MlpPolicy, SACSBDPolicy

__all__ = ["Discriminator", "MlpPolicy", "SACSBDPolicy"]
