"""SACSBD: SAC with a behavior embedding z and a diversity bonus from a discriminator (the primitives' algorithm)."""

from sb3_sbd.sac_sbd.discriminator import Discriminator
from sb3_sbd.sac_sbd.policies import MlpPolicy, SACSBDPolicy
from sb3_sbd.sac_sbd.sac_sbd import SACSBD

__all__ = ["SACSBD", "Discriminator", "MlpPolicy", "SACSBDPolicy"]
