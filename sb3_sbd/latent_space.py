"""The observation space of a latent-conditioned policy: the environment's, with the behavior embedding z appended."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def check_conditionable(observation_space: spaces.Space) -> spaces.Box:
    """
    Return the observation space if a behavior embedding can be appended to it, else raise ``ValueError``.

    :param observation_space: an environment's observation space
    """
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise ValueError(
            f"A behavior embedding is appended to a flat Box observation, got {observation_space}. "
            "Flatten the observation first (gymnasium.wrappers.FlattenObservation) or use a Box env."
        )
    return observation_space


def latent_observation_space(observation_space: spaces.Space, latent_dim: int) -> spaces.Box:
    """
    The observation space with ``latent_dim`` unbounded entries appended (the behavior embedding z).

    :param observation_space: a flat Box observation space
    :param latent_dim: size of z
    """
    if not isinstance(latent_dim, (int, np.integer)) or latent_dim < 1:
        raise ValueError(f"latent_dim must be a positive integer, got {latent_dim!r}")
    box = check_conditionable(observation_space)
    inf = np.full(latent_dim, np.inf, dtype=np.float32)
    return spaces.Box(
        low=np.concatenate([box.low.astype(np.float32), -inf]),
        high=np.concatenate([box.high.astype(np.float32), inf]),
        dtype=np.float32,
    )
