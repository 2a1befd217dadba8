"""The latent-conditioned SAC policy of SAC-SBD: actor and critics read (s, z), a discriminator reads s."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.sac.policies import SACPolicy
from torch import nn

from sb3_sbd.latent_space import check_conditionable, latent_observation_space
from sb3_sbd.policies.discriminator import Discriminator

# Paper, appendix B.2: actor 3 x 64, critics 2 x 128.
DEFAULT_NET_ARCH = {"pi": [64, 64, 64], "qf": [128, 128]}


class SACSBDPolicy(SACPolicy):
    """
    SAC policy conditioned on a behavior embedding z (Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills
    via Skill Behavior Diversification", ICLR 2020). The actor and the twin critics see the environment
    observation with z appended; the discriminator q_phi(z | s) sees the observation alone.

    ``observation_space`` is the environment's own (without z); ``self.observation_space`` is the one the networks
    read, with ``latent_dim`` entries appended.

    :param observation_space: the environment's observation space (a flat Box)
    :param action_space: action space
    :param lr_schedule: learning rate schedule (the discriminator uses it too)
    :param latent_dim: size of the behavior embedding z
    :param net_arch: actor and critic layers; default the paper's ``{"pi": [64, 64, 64], "qf": [128, 128]}``
    :param discriminator_arch: hidden layers of q_phi (the paper: ``[64, 64]``)
    :param kwargs: passed on to SB3's ``SACPolicy``
    """

    discriminator: Discriminator

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        latent_dim: int = 5,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        discriminator_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        **kwargs: Any,
    ) -> None:
        self.env_observation_space = check_conditionable(observation_space)
        self.latent_dim = latent_dim
        self.discriminator_arch = list(discriminator_arch) if discriminator_arch is not None else [64, 64]
        super().__init__(
            latent_observation_space(observation_space, latent_dim),
            action_space,
            lr_schedule,
            net_arch=net_arch if net_arch is not None else DEFAULT_NET_ARCH,
            activation_fn=activation_fn,
            **kwargs,
        )

    def make_discriminator(self) -> Discriminator:
        """Build q_phi (subclasses with another discriminator, e.g. one per agent, override this)."""
        return Discriminator(self.env_observation_space.shape[0], self.latent_dim, self.discriminator_arch, self.activation_fn)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.discriminator = self.make_discriminator().to(self.device)
        self.discriminator.optimizer = self.optimizer_class(
            self.discriminator.parameters(),
            lr=lr_schedule(1),  # type: ignore[call-arg]
            **self.optimizer_kwargs,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            observation_space=self.env_observation_space,
            latent_dim=self.latent_dim,
            discriminator_arch=self.discriminator_arch,
        )
        return data

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)
        self.discriminator.train(mode)

    def split(self, observations: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Split observations with z appended into (states, z)."""
        return observations[..., : -self.latent_dim], observations[..., -self.latent_dim :]


MlpPolicy = SACSBDPolicy
