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

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution, sum_independent_dims
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from torch import nn
from torch.distributions import Categorical, Normal

from sb3_sbd.common.latent_space import HybridBox

#: The paper's meta policy: an MLP with three hidden layers of 64 units (ReLU), for the actor and the critic.
META_NET_ARCH: dict[str, list[int]] = {"pi": [64, 64, 64], "vf": [64, 64, 64]}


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
        # torch's argument and sample checks cost about a quarter of each rollout step's policy call (measured: 0.84
        # against 0.64 ms with two agents, one torch thread); the logits and means come from the action net and the
        # samples from these distributions, so the checks have nothing to catch
        per_agent = th.split(logits, self.skill_counts, dim=-1)
        self.categoricals = [Categorical(logits=agent_logits, validate_args=False) for agent_logits in per_agent]
        self.distribution = Normal(means, th.ones_like(means) * log_std.exp(), validate_args=False)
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
    ``sb3_sbd.composition.FlatHybridAction``) the action distribution is a :class:`HybridDistribution`; on a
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
                f"MetaPolicy acts on a HybridBox (skills and behavior embeddings, see sb3_sbd.composition.FlatHybridAction) "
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
