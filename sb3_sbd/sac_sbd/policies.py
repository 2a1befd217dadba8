"""The latent-conditioned SAC policy of SAC-SBD: actor and critics read (s, z), a discriminator reads s."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.sac.policies import Actor, SACPolicy
from torch import nn

from sb3_sbd.common.latent_space import check_conditionable, latent_observation_space, split_latent
from sb3_sbd.common.normalizer import ObservationNormalizer
from sb3_sbd.sac_sbd.discriminator import Discriminator

#: SAC-SBD's networks as the reference code builds them (``rl/policies/mlp_actor_critic.py``, ``rl_hid_size`` 64):
#: an actor of two hidden layers of 64 before its mean and log-std heads, twin critics of two hidden layers of 64.
DEFAULT_NET_ARCH = {"pi": [64, 64], "qf": [64, 64]}
#: the reference's initialisation of output layers: weights and biases uniform in +-1e-3
OUTPUT_INIT_BOUND = 1e-3
#: torch runs a fused Adam on the CPU from 2.4 on.
_FUSED_ADAM_ON_CPU = tuple(int(part) for part in th.__version__.split(".")[:2]) >= (2, 4)


def use_fused_adam(optimizer: th.optim.Optimizer) -> None:
    """
    Let an Adam (or AdamW) optimizer on the CPU take its step as one fused kernel per parameter group: the same
    element-wise update as SB3's default (a loop of some ten tensor operations per parameter), which at the SAC
    update's small tensors costs a quarter of the gradient step (measured: docs/sac_sbd.md). Other optimizers, and
    a torch without the fused CPU Adam (before 2.4), are left as they are. Before the first step or after loading a
    state: the flag lives in the parameter groups, which ``load_state_dict`` replaces.
    """
    if not _FUSED_ADAM_ON_CPU or type(optimizer) not in (th.optim.Adam, th.optim.AdamW):
        return
    for group in optimizer.param_groups:
        if not group.get("foreach") and not group.get("differentiable"):
            group["fused"] = True


def check_discriminator_obs_indices(indices: Any, obs_dim: int) -> list[int] | None:
    """``discriminator_obs_indices`` as a list of ints, refused where it is not a non-empty set of indices of the obs."""
    if indices is None:
        return None
    values = list(indices) if isinstance(indices, (list, tuple, range, np.ndarray)) else None
    if (
        not values
        or not all(isinstance(i, (int, np.integer)) and not isinstance(i, bool) for i in values)
        or len(set(values)) != len(values)
        or not all(0 <= i < obs_dim for i in values)
    ):
        raise ValueError(
            f"discriminator_obs_indices must be distinct indices into the observation of size {obs_dim}, got {indices!r}"
        )
    return [int(i) for i in values]


#: The paper's (appendix B.2: actor "3-layer MLP with hidden layer size 64", critics 2 x 128); the RL and MARL
#: baselines' default.
PAPER_NET_ARCH = {"pi": [64, 64, 64], "qf": [128, 128]}


class SACSBDPolicy(SACPolicy):
    """
    SAC policy conditioned on a behavior embedding z (Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills
    via Skill Behavior Diversification", ICLR 2020). The actor and the twin critics see the environment
    observation with z appended; the discriminator q_phi(z | s) sees the observation alone.

    ``observation_space`` is the environment's own (without z); ``self.observation_space`` is the one the networks
    read, with ``latent_dim`` entries appended.

    ``latent_dim=0`` is a policy without z (the reference's ``--diayn False``, the Modular baseline's primitives):
    actor and critics read the observation alone, and there is no discriminator (``discriminator`` is None).

    With ``normalize_observations`` (the reference's default), every network reads its input normalised by the
    running statistics of ``obs_normalizer`` (:class:`ObservationNormalizer`, over the observation with z): the
    actor and the critics (s, z), the discriminator s (its target is the raw z). ``predict`` and ``forward``
    normalise raw observations; ``actor``, ``critic`` and ``discriminator`` expect normalised ones
    (:meth:`normalize`). The statistics are buffers of the policy, saved and loaded with its ``state_dict``;
    SACSBD updates them from finished episodes.

    :param observation_space: the environment's observation space (a flat Box)
    :param action_space: action space
    :param lr_schedule: learning rate schedule (the discriminator uses it too)
    :param latent_dim: size of the behavior embedding z (0: none, and no discriminator)
    :param net_arch: actor and critic layers; default the reference code's ``{"pi": [64, 64], "qf": [64, 64]}``
    :param discriminator_arch: hidden layers of q_phi (the paper: ``[64, 64]``; unused with ``latent_dim=0``)
    :param normalize_observations: normalise the inputs of every network with running statistics
    :param normalizer_kwargs: arguments of :class:`ObservationNormalizer` (``obs_clip`` 200, ``normalized_clip`` 5,
        ``std_floor`` 1e-2, the reference's)
    :param near_zero_output_init: draw the weights and biases of the output layers of the actor (mean and log-std
        heads) and of the discriminator uniformly from +-1e-3, as the reference initialises every output layer
        (``rl/policies/utils.py``): the first actions are near tanh(0) with std 1, and the first q_phi is N(0, I),
        the prior, so that the first bonus is 0. False keeps PyTorch's default initialisation of those layers.
    :param discriminator_obs_indices: the indices of the observation (without z) that the discriminator reads, or
        None for all of it (the reference). Leaving out features that are constant through an episode but differ
        between episodes (AntMove's block heading) keeps the discriminator from recognising the episode instead of
        the behaviour (docs/sac_sbd.md).
    :param discriminator_weight_decay: L2 penalty on the discriminator's weights and biases (Adam's coupled
        ``weight_decay`` on its parameter group; 0, the reference, adds none): a regulariser against a q_phi that
        memorises the episodes of its replay buffer instead of reading z from behaviour (docs/diversity.md)
    :param kwargs: passed on to SB3's ``SACPolicy``
    """

    discriminator: Discriminator | None
    obs_normalizer: ObservationNormalizer | None

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        latent_dim: int = 5,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        discriminator_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_observations: bool = True,
        normalizer_kwargs: dict[str, float] | None = None,
        near_zero_output_init: bool = True,
        discriminator_obs_indices: list[int] | None = None,
        discriminator_weight_decay: float = 0.0,
        **kwargs: Any,
    ) -> None:
        self.env_observation_space = check_conditionable(observation_space)
        self.latent_dim = latent_dim
        self.discriminator_arch = list(discriminator_arch) if discriminator_arch is not None else [64, 64]
        if not isinstance(normalize_observations, (bool, np.bool_)):  # "no" is truthy
            raise ValueError(f"normalize_observations must be True or False, got {normalize_observations!r}")
        self.normalize_observations = bool(normalize_observations)
        self.normalizer_kwargs = dict(normalizer_kwargs or {})
        if not isinstance(near_zero_output_init, bool):
            raise ValueError(f"near_zero_output_init must be True or False, got {near_zero_output_init!r}")
        self.near_zero_output_init = near_zero_output_init
        self.discriminator_obs_indices = check_discriminator_obs_indices(
            discriminator_obs_indices, self.env_observation_space.shape[0]
        )
        if not isinstance(discriminator_weight_decay, (int, float)) or not 0 <= discriminator_weight_decay < np.inf:
            raise ValueError(f"discriminator_weight_decay must be a finite number >= 0, got {discriminator_weight_decay!r}")
        self.discriminator_weight_decay = float(discriminator_weight_decay)
        if latent_dim == 0 and (self.discriminator_obs_indices is not None or self.discriminator_weight_decay != 0):
            raise ValueError(
                "discriminator_obs_indices and discriminator_weight_decay set a discriminator, which a policy of "
                "latent_dim 0 (no behavior embedding z) does not have; leave them out"
            )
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
        indices = self.discriminator_obs_indices
        size = len(indices) if indices is not None else self.env_observation_space.shape[0]  # type: ignore[index]
        return Discriminator(size, self.latent_dim, self.discriminator_arch, self.activation_fn)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        size = self.observation_space.shape[0]  # type: ignore[index]
        self.obs_normalizer = ObservationNormalizer(size, **self.normalizer_kwargs) if self.normalize_observations else None
        # without z (latent_dim 0) there is nothing to discriminate: no q_phi, no parameters for it to train
        self.discriminator = self.make_discriminator().to(self.device) if self.latent_dim > 0 else None
        if self.near_zero_output_init:
            actors = [module for module in self.actor.modules() if isinstance(module, Actor)]  # MARL: one per agent
            heads = [layer for actor in actors for layer in (actor.mu, actor.log_std)]
            if self.discriminator is not None:
                heads += [module.head for module in self.discriminator.modules() if isinstance(module, Discriminator)]
            with th.no_grad():
                for layer in heads:
                    if isinstance(layer, nn.Linear):  # gSDE's log_std is a parameter, not a layer
                        layer.weight.uniform_(-OUTPUT_INIT_BOUND, OUTPUT_INIT_BOUND)
                        layer.bias.uniform_(-OUTPUT_INIT_BOUND, OUTPUT_INIT_BOUND)
        # As the reference's, the discriminator is a part of the actor's optimizer (its loss joins the actor's).
        if self.discriminator is not None:
            self.actor.optimizer.add_param_group(
                {"params": list(self.discriminator.parameters()), "weight_decay": self.discriminator_weight_decay}
            )
        if not {"fused", "foreach"} & self.optimizer_kwargs.keys():
            use_fused_adam(self.actor.optimizer)
            use_fused_adam(self.critic.optimizer)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            observation_space=self.env_observation_space,
            latent_dim=self.latent_dim,
            discriminator_arch=self.discriminator_arch,
            normalize_observations=self.normalize_observations,
            normalizer_kwargs=self.normalizer_kwargs,
            near_zero_output_init=self.near_zero_output_init,
            discriminator_obs_indices=self.discriminator_obs_indices,
            discriminator_weight_decay=self.discriminator_weight_decay,
        )
        return data

    def normalize(self, observations: th.Tensor) -> th.Tensor:
        """Observations (with z) as the networks read them: normalised, or unchanged without normalisation."""
        return observations if self.obs_normalizer is None else self.obs_normalizer(observations)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.actor(self.normalize(observation), deterministic)  # type: ignore[arg-type]

    def discriminator_inputs(
        self, observations: th.Tensor, normalized: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor]:
        """
        What the discriminator reads and what it predicts: the normalised state and the raw z.

        :param observations: raw observations with z appended
        :param normalized: ``normalize(observations)`` when the caller has it already
        :raises ValueError: for a policy without z (``latent_dim=0``), which has no discriminator
        """
        self.require_discriminator()
        if normalized is None:
            normalized = self.normalize(observations)
        states = split_latent(normalized, self.latent_dim)[0]
        if self.discriminator_obs_indices is not None:
            states = states[..., self.discriminator_obs_indices]
        return states, split_latent(observations, self.latent_dim)[1]

    def diversity_bonus(self, observations: th.Tensor, coef: float) -> th.Tensor:
        """
        ``coef * (clamp(log q_phi(z | s)) - clamp(log p(z)))`` for raw observations that end with z, one per row.

        :param observations: raw observations with z appended, shape (n, obs_dim + latent_dim)
        :param coef: the diversity coefficient lambda_2
        :raises ValueError: for a policy without z (``latent_dim=0``), which has no discriminator
        """
        return coef * self.require_discriminator().bonus(*self.discriminator_inputs(observations))

    def require_discriminator(self) -> Discriminator:
        """
        The discriminator q_phi.

        :raises ValueError: for a policy without z (``latent_dim=0``), which has none
        """
        if self.discriminator is None:
            raise ValueError(
                "This policy has latent_dim 0: no behavior embedding z, so no discriminator q_phi(z | s) and no "
                "diversity bonus"
            )
        return self.discriminator

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)
        if self.discriminator is not None and self.discriminator.training != mode:  # predict() calls this every step
            self.discriminator.train(mode)


MlpPolicy = SACSBDPolicy
