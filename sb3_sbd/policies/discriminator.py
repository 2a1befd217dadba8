"""The skill discriminator q_phi(z | s) of skill behavior diversification."""

from __future__ import annotations

import math

import torch as th
from torch import nn

# Bounds of the reference implementation (SPEC 2): log-std of q_phi, and each log-density of the bonus.
LOG_STD_MIN, LOG_STD_MAX = -10.0, 2.0
LOG_PROB_CLAMP = 20.0


def prior_log_prob(z: th.Tensor) -> th.Tensor:
    """log N(z; 0, I), summed over the last dimension."""
    return -0.5 * (z.pow(2) + math.log(2 * math.pi)).sum(dim=-1)


class Discriminator(nn.Module):
    """
    Diagonal-Gaussian discriminator q_phi(z | s): an MLP maps the agent's observation (without z) to the mean
    and log-std of a Gaussian over the behavior embedding z.

    :param state_dim: size of the observation it reads (the env observation, not the one with z appended)
    :param latent_dim: size of the behavior embedding z
    :param net_arch: hidden layer sizes (the paper: two layers of 64)
    :param activation_fn: activation between hidden layers
    """

    def __init__(
        self,
        state_dim: int,
        latent_dim: int,
        net_arch: list[int] | tuple[int, ...] = (64, 64),
        activation_fn: type[nn.Module] = nn.ReLU,
    ) -> None:
        super().__init__()
        if state_dim < 1 or latent_dim < 1:
            raise ValueError(f"Discriminator needs state_dim >= 1 and latent_dim >= 1, got {state_dim} and {latent_dim}")
        self.state_dim = state_dim
        self.latent_dim = latent_dim
        layers: list[nn.Module] = []
        last = state_dim
        for width in net_arch:
            layers += [nn.Linear(last, width), activation_fn()]
            last = width
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(last, 2 * latent_dim)

    def forward(self, states: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Mean and clamped log-std of q_phi(. | s)."""
        if states.shape[-1] != self.state_dim:
            raise ValueError(
                f"Discriminator input has {states.shape[-1]} features, expected the observation size {self.state_dim}"
            )
        mean, log_std = self.head(self.body(states)).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def log_prob(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """log q_phi(z | s), summed over the latent dimensions (unclamped)."""
        mean, log_std = self(states)
        scaled = (z - mean) * th.exp(-log_std)
        # -(log_std + scaled^2 / 2) - log(2 pi) / 2 per dimension, in few operations (this runs every SAC step)
        return -th.addcmul(log_std, scaled, scaled, value=0.5).sum(dim=-1) - 0.5 * self.latent_dim * math.log(2 * math.pi)

    def clamped_log_prob(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """
        log q_phi(z | s) clamped to [-20, 20] as the reference clamps it: what the discriminator maximises (no
        gradient where it is clamped) and the first term of the bonus.
        """
        return clamp_log_prob(self.log_prob(states, z))

    def clamped_prior_log_prob(self, z: th.Tensor) -> th.Tensor:
        """log p(z) clamped to [-20, 20]: the second term of the bonus."""
        return clamp_log_prob(prior_log_prob(z))

    def bonus(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """The diversity bonus before its coefficient: clamp(log q_phi(z|s)) - clamp(log p(z)), one per row."""
        return self.clamped_log_prob(states, z) - self.clamped_prior_log_prob(z)


def clamp_log_prob(log_prob: th.Tensor) -> th.Tensor:
    """A log-density clamped to [-20, 20], as the reference implementation clamps each of log q and log p."""
    return log_prob.clamp(-LOG_PROB_CLAMP, LOG_PROB_CLAMP)
