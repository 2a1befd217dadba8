"""
The meta policy of skill composition, for stock ``stable_baselines3.PPO``.

Every T_low steps the meta policy picks, for each agent, a skill index (categorical) and a behavior embedding z
(diagonal Gaussian, no squashing). PPO only knows Box, Discrete, MultiDiscrete and MultiBinary action spaces, so the
hybrid action travels as a flat :class:`HybridBox`: one float per agent holding its skill index, then the
embeddings. SB3 asks for finite bounds on a Box, so the embeddings are bounded (by default to +-3, three standard
deviations of the prior N(0, I) the primitives were trained on); PPO clips only the action the env receives and
keeps the unclipped sample for its log-probabilities, so this bound is not a squashing of the Gaussian.
:class:`HybridDistribution` is a ``DiagGaussianDistribution`` whose action net outputs ``[skill logits | z means]``,
so SB3's own code paths (network construction, optimizer, ``predict``, PPO's loss) serve it unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution, sum_independent_dims
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from torch import nn
from torch.distributions import Categorical, Normal

#: The paper's meta policy: an MLP with three hidden layers of 64 units (ReLU), for the actor and the critic.
META_NET_ARCH: dict[str, list[int]] = {"pi": [64, 64, 64], "vf": [64, 64, 64]}


class HybridBox(spaces.Box):
    """
    A flat Box holding one skill index per agent followed by one behavior embedding per agent.

    Entry ``i < n_agents`` is agent i's skill index, bounded to ``[0, skill_counts[i] - 1]`` (a float: PPO samples
    and stores it as one); the remaining ``n_agents * latent_dim`` entries are the embeddings, agent by agent,
    bounded to ``[-latent_bound, latent_bound]``.

    :param skill_counts: number of skills of each agent (m_1, ..., m_N)
    :param latent_dim: size of each agent's behavior embedding
    :param latent_bound: bound of every embedding entry
    :param seed: seed of the space's sampler
    """

    def __init__(
        self, skill_counts: Sequence[int], latent_dim: int, latent_bound: float = 3.0, seed: int | None = None
    ) -> None:
        counts = tuple(int(count) for count in skill_counts)
        if len(counts) == 0 or min(counts) < 1:
            raise ValueError(f"Every agent needs at least one skill, got skill counts {counts}")
        if latent_dim < 1:
            raise ValueError(f"latent_dim must be a positive integer, got {latent_dim}")
        if not np.isfinite(latent_bound) or latent_bound <= 0:
            raise ValueError(f"latent_bound must be a finite positive number, got {latent_bound}")
        n_latent = len(counts) * latent_dim
        low = np.concatenate([np.zeros(len(counts)), np.full(n_latent, -latent_bound)]).astype(np.float32)
        high = np.concatenate([np.asarray(counts) - 1.0, np.full(n_latent, latent_bound)]).astype(np.float32)
        super().__init__(low=low, high=high, dtype=np.float32, seed=seed)
        self.skill_counts = counts
        self.latent_dim = int(latent_dim)
        self.latent_bound = float(latent_bound)
        self._max_skill = np.asarray(counts, dtype=np.int64) - 1

    @property
    def n_agents(self) -> int:
        return len(self.skill_counts)

    def split(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Skill indices (rounded and clipped to each agent's range) and embeddings (clipped to the bound) of a flat
        action.

        :param action: flat action(s), shape ``(..., n_agents * (1 + latent_dim))``
        :return: skills of shape ``(..., n_agents)`` (int64) and embeddings of shape ``(..., n_agents, latent_dim)``
        """
        action = np.asarray(action, dtype=np.float32)
        if action.shape[-1] != self.shape[0]:
            raise ValueError(f"A hybrid action has {self.shape[0]} entries, got shape {action.shape}")
        # np.minimum / np.maximum rather than np.clip: this runs at every meta step, and np.clip costs more
        skills = np.minimum(np.maximum(np.rint(action[..., : self.n_agents]).astype(np.int64), 0), self._max_skill)
        latents = np.minimum(np.maximum(action[..., self.n_agents :], -self.latent_bound), self.latent_bound)
        return skills, latents.reshape(*action.shape[:-1], self.n_agents, self.latent_dim)

    def join(self, skills: np.ndarray, latents: np.ndarray) -> np.ndarray:
        """
        The flat action of skill indices ``(..., n_agents)`` and embeddings ``(..., n_agents, latent_dim)``.

        :param skills: skill index of every agent
        :param latents: behavior embedding of every agent
        """
        skills = np.asarray(skills, dtype=np.float32)
        latents = np.asarray(latents, dtype=np.float32)
        flat = latents.reshape(*latents.shape[:-2], self.n_agents * self.latent_dim)
        return np.concatenate([skills, flat], axis=-1)

    def sample(self, mask: None = None, probability: None = None) -> np.ndarray:
        """A uniformly drawn skill per agent and embeddings drawn from the prior N(0, I), clipped to the bound."""
        if mask is not None or probability is not None:
            raise ValueError("HybridBox.sample() takes no mask or probability")
        skills = self.np_random.integers(self.skill_counts)
        latents = np.clip(
            self.np_random.standard_normal((self.n_agents, self.latent_dim)), -self.latent_bound, self.latent_bound
        )
        return self.join(skills, latents)

    def __repr__(self) -> str:
        return f"HybridBox(skill_counts={self.skill_counts}, latent_dim={self.latent_dim}, latent_bound={self.latent_bound})"


class HybridDistribution(DiagGaussianDistribution):
    """
    Product of one categorical distribution per agent (its skill) and a diagonal Gaussian over all agents'
    behavior embeddings, as in the meta policy of Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via
    Skill Behavior Diversification", ICLR 2020.

    Actions are laid out as in :class:`HybridBox`. The action net outputs the concatenated skill logits followed by
    the embedding means; the log-std is a state-independent parameter of the embedding dimensions only.
    Skill entries of an action are rounded to the nearest index when their log-probability is computed.

    :param skill_counts: number of skills of each agent
    :param latent_dim: size of each agent's behavior embedding
    """

    def __init__(self, skill_counts: Sequence[int], latent_dim: int) -> None:
        self.skill_counts = [int(count) for count in skill_counts]
        self.n_agents = len(self.skill_counts)
        self.n_logits = sum(self.skill_counts)
        self.latent_size = self.n_agents * latent_dim
        super().__init__(action_dim=self.n_agents + self.latent_size)
        self.categoricals: list[Categorical] = []

    def proba_distribution_net(self, latent_dim: int, log_std_init: float = 0.0) -> tuple[nn.Module, nn.Parameter]:
        """
        The action net (skill logits and embedding means) and the embeddings' log-std parameter.

        :param latent_dim: size of the policy's last hidden layer
        :param log_std_init: initial log-std of the embeddings
        """
        action_net = nn.Linear(latent_dim, self.n_logits + self.latent_size)
        log_std = nn.Parameter(th.ones(self.latent_size) * log_std_init, requires_grad=True)
        return action_net, log_std

    def proba_distribution(self, mean_actions: th.Tensor, log_std: th.Tensor) -> HybridDistribution:
        """
        :param mean_actions: output of the action net, ``[skill logits | embedding means]``
        :param log_std: log-std of the embeddings
        """
        logits, means = th.split(mean_actions, [self.n_logits, self.latent_size], dim=-1)
        self.categoricals = [Categorical(logits=agent_logits) for agent_logits in th.split(logits, self.skill_counts, dim=-1)]
        self.distribution = Normal(means, th.ones_like(means) * log_std.exp())
        return self

    def _skills(self, actions: th.Tensor) -> th.Tensor:
        skills = actions[..., : self.n_agents].round().long()
        upper = th.as_tensor(self.skill_counts, device=actions.device) - 1
        return th.minimum(skills.clamp(min=0), upper)

    def log_prob(self, actions: th.Tensor) -> th.Tensor:
        skills = self._skills(actions)
        log_prob = sum_independent_dims(self.distribution.log_prob(actions[..., self.n_agents :]))
        for i, categorical in enumerate(self.categoricals):
            log_prob = log_prob + categorical.log_prob(skills[..., i])
        return log_prob

    def entropy(self) -> th.Tensor:
        entropy = sum_independent_dims(self.distribution.entropy())
        for categorical in self.categoricals:
            entropy = entropy + categorical.entropy()
        return entropy

    def sample(self) -> th.Tensor:
        skills = [categorical.sample().to(self.distribution.mean.dtype) for categorical in self.categoricals]
        return th.cat([th.stack(skills, dim=-1), self.distribution.rsample()], dim=-1)

    def mode(self) -> th.Tensor:
        """The most likely skill of every agent and the mean embeddings."""
        skills = [categorical.probs.argmax(dim=-1).to(self.distribution.mean.dtype) for categorical in self.categoricals]
        return th.cat([th.stack(skills, dim=-1), self.distribution.mean], dim=-1)


class MetaPolicy(ActorCriticPolicy):
    """
    Actor-critic policy of the meta controller that composes frozen primitive skills (Lee, Yang, Lim, "Learning
    to Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020), for stock
    ``stable_baselines3.PPO``: ``PPO(MetaPolicy, env)``.

    On a :class:`HybridBox` action space (Modular-SBD: a skill and a behavior embedding per agent, see
    ``sb3_sbd.wrappers.FlatHybridAction``) the action distribution is a :class:`HybridDistribution`; on a
    MultiDiscrete action space (Modular: skills only) it is SB3's product of categoricals. Networks default to the
    paper's 3 x 64 ReLU MLP for actor and critic. ``predict(obs, deterministic=True)`` returns the most likely
    skills and the mean embeddings. Other arguments are those of ``ActorCriticPolicy``.

    :param observation_space: observation space of the hierarchical env
    :param action_space: a :class:`HybridBox` or a MultiDiscrete
    :param lr_schedule: learning rate schedule
    :param net_arch: hidden layers of actor and critic (default: three layers of 64 each)
    :param activation_fn: activation function (default: ReLU)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        **kwargs: Any,
    ) -> None:
        if not isinstance(action_space, (HybridBox, spaces.MultiDiscrete, spaces.Discrete)):
            raise ValueError(
                f"MetaPolicy acts on a HybridBox (skills and behavior embeddings, see sb3_sbd.wrappers.FlatHybridAction) "
                f"or a MultiDiscrete (skills only), got {action_space}"
            )
        if isinstance(action_space, HybridBox) and kwargs.get("use_sde", False):
            raise ValueError("MetaPolicy's hybrid distribution does not support gSDE: use use_sde=False")
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch={key: list(sizes) for key, sizes in META_NET_ARCH.items()} if net_arch is None else net_arch,
            activation_fn=activation_fn,
            **kwargs,
        )

    def _build(self, lr_schedule: Schedule) -> None:
        if isinstance(self.action_space, HybridBox):
            self.action_dist = HybridDistribution(self.action_space.skill_counts, self.action_space.latent_dim)
        super()._build(lr_schedule)
