"""
The skill discriminator q_phi(z | s) of skill behavior diversification and the diversity bonus it gives,
``clamp(log q_phi(z | s)) - clamp(log p(z))``: one diagonal Gaussian over z (:class:`Discriminator`), or one per
agent, each on its own sub-observation and its own z_i (:class:`MultiAgentDiscriminator`). The log-densities they
use are written once here, for the policies and for the NumPy primitives (``FrozenPrimitive`` calls them on
float64 tensors).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import cast

import torch as th
from torch import nn
from torch.distributions import Normal

from sb3_sbd.common.latent_space import agent_latent
from sb3_sbd.envs.agents import AgentLayout

# Bounds of the reference implementation: log-std of q_phi, and each log-density of the bonus.
LOG_STD_MIN, LOG_STD_MAX = -10.0, 2.0
LOG_PROB_CLAMP = 20.0

#: the prior p(z) = N(0, I), one entry at a time (no argument checks: they would cost a sync per call)
_STANDARD_NORMAL = Normal(0.0, 1.0, validate_args=False)


def prior_log_prob(z: th.Tensor) -> th.Tensor:
    """log N(z; 0, I), summed over the last dimension."""
    return _STANDARD_NORMAL.log_prob(z).sum(dim=-1)


def gaussian_parameters(head_output: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """
    Mean and log-std of q_phi from the output of the discriminator's last layer, ``[mean | log-std]``, the log-std
    clamped to the reference's ``[-10, 2]``.
    """
    mean, log_std = head_output.chunk(2, dim=-1)
    return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)


def gaussian_log_prob(x: th.Tensor, mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
    """
    log N(x; mean, diag(exp(log_std))^2), summed over the last dimension: what
    ``Independent(Normal(mean, log_std.exp()), 1).log_prob(x)`` returns, written out on the log-std because it runs
    at every SAC gradient step: the discriminator's update (forward and backward, batch 256, CPU) takes a fifth less
    time than with ``Normal``, which would also take ``log(exp(log_std))``.
    """
    scaled = (x - mean) * th.exp(-log_std)
    # -(log_std + scaled^2 / 2) - log(2 pi) / 2 per dimension, in few operations
    return -th.addcmul(log_std, scaled, scaled, value=0.5).sum(dim=-1) - 0.5 * x.shape[-1] * math.log(2 * math.pi)


def clamp_log_prob(log_prob: th.Tensor) -> th.Tensor:
    """A log-density clamped to [-20, 20], as the reference implementation clamps each of log q and log p."""
    return log_prob.clamp(-LOG_PROB_CLAMP, LOG_PROB_CLAMP)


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
        return gaussian_parameters(self.head(self.body(states)))

    def log_prob(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """log q_phi(z | s), summed over the latent dimensions (unclamped)."""
        return gaussian_log_prob(z, *self(states))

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


class MultiAgentDiscriminator(nn.Module):
    """
    One discriminator q_phi_i(z_i | s_i) per agent, on the agent's own sub-observation and its own behavior
    embedding; log-probabilities and diversity bonuses are summed over the agents. It has the interface of
    :class:`Discriminator` on the joint observation and the agents' embeddings concatenated, so SACSBD's
    discriminator training and diversity bonus use it unchanged.

    :param agents: the agent layout (indices into the env observation, without z)
    :param state_dim: size of the env observation
    :param agent_latent_dim: size of each agent's behavior embedding
    :param net_arch: hidden layers of every agent's discriminator
    :param activation_fn: activation function
    """

    def __init__(
        self,
        agents: Sequence[AgentLayout],
        state_dim: int,
        agent_latent_dim: int,
        net_arch: Sequence[int] = (64, 64),
        activation_fn: type[nn.Module] = nn.ReLU,
    ) -> None:
        super().__init__()
        self.state_dim = state_dim
        self.agent_latent_dim = agent_latent_dim
        self.latent_dim = len(agents) * agent_latent_dim
        self.discriminators = nn.ModuleList(
            Discriminator(agent.obs_dim, agent_latent_dim, tuple(net_arch), activation_fn) for agent in agents
        )
        for i, agent in enumerate(agents):  # not saved: the layout is a constructor argument of the policy
            self.register_buffer(f"obs_indices_{i}", th.tensor(agent.obs_indices, dtype=th.long), persistent=False)

    def _per_agent(self, states: th.Tensor, z: th.Tensor) -> Iterator[tuple[Discriminator, th.Tensor, th.Tensor]]:
        for i, discriminator in enumerate(self.discriminators):
            agent_states = states.index_select(-1, self.get_buffer(f"obs_indices_{i}"))
            yield cast(Discriminator, discriminator), agent_states, z[..., agent_latent(i, self.agent_latent_dim)]

    def log_prob(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """Sum over agents of log q_phi_i(z_i | s_i)."""
        return th.stack([d.log_prob(s, agent_z) for d, s, agent_z in self._per_agent(states, z)]).sum(dim=0)

    def clamped_log_prob(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """Sum over agents of each agent's clamped log q_phi_i(z_i | s_i)."""
        return th.stack([d.clamped_log_prob(s, agent_z) for d, s, agent_z in self._per_agent(states, z)]).sum(dim=0)

    def clamped_prior_log_prob(self, z: th.Tensor) -> th.Tensor:
        """Sum over agents of each agent's clamped log p(z_i)."""
        per_agent = [z[..., agent_latent(i, self.agent_latent_dim)] for i in range(len(self.discriminators))]
        return th.stack([clamp_log_prob(prior_log_prob(agent_z)) for agent_z in per_agent]).sum(dim=0)

    def bonus(self, states: th.Tensor, z: th.Tensor) -> th.Tensor:
        """Sum over agents of each agent's diversity bonus (before its coefficient)."""
        return self.clamped_log_prob(states, z) - self.clamped_prior_log_prob(z)
