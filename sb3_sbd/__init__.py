"""sb3-sbd: skill behavior diversification and skill composition on Stable-Baselines3."""

from sb3_sbd.envs import register_envs

register_envs()

__version__ = "0.1.0"
