"""
SB3's tanh-squashed Gaussian actor sample and its log-probability, written out on tensors for the SAC update.

``Actor.action_log_prob`` builds a ``torch.distributions.Normal`` at every call and evaluates its log-density from
the sampled action; at batch 256 on the CPU that object and its argument checks cost as much as the actor's layers.
:func:`sample_with_log_prob` draws the same noise in the same order and returns the same values up to float
rounding (``tests/test_fast_update.py`` compares them).
"""

from __future__ import annotations

import math

import torch as th
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor
from torch import nn

#: SB3's epsilon of the squash correction (``SquashedDiagGaussianDistribution``)
SQUASH_EPSILON = 1e-6
_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def supports_fast_sample(actor: nn.Module) -> bool:
    """Whether :func:`sample_with_log_prob` computes what ``actor.action_log_prob`` does (no gSDE, flat features)."""
    return isinstance(actor, Actor) and not actor.use_sde and type(actor.features_extractor) is FlattenExtractor


def sample_with_log_prob(actor: Actor, observations: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """
    A reparameterised squashed-Gaussian action for every row of ``observations`` (flat, as the actor reads them) and
    its log-probability, shape (n,): what ``actor.action_log_prob(observations)`` returns.
    """
    latent = actor.latent_pi(observations.flatten(1))
    mean = actor.mu(latent)
    log_std = actor.log_std(latent).clamp(LOG_STD_MIN, LOG_STD_MAX)  # type: ignore[operator]
    noise = th.randn_like(mean)
    actions = th.tanh(mean + log_std.exp() * noise)
    log_prob = -(0.5 * noise.square() + log_std + _HALF_LOG_2PI).sum(dim=1)
    return actions, log_prob - th.log(1 - actions.square() + SQUASH_EPSILON).sum(dim=1)


__all__ = ["SQUASH_EPSILON", "sample_with_log_prob", "supports_fast_sample"]
