"""
The meta policy of skill composition, for stock ``stable_baselines3.PPO``.

Every T_low steps the meta policy picks, for each agent, a skill index (categorical) and a behavior embedding z
(diagonal Gaussian, no squashing). PPO only knows Box, Discrete, MultiDiscrete and MultiBinary action spaces, so the
hybrid action travels as a flat :class:`HybridBox`: one float per agent holding its skill index, then the
embeddings. SB3 asks for finite bounds on a Box, so the embeddings are bounded (by default to +-3, three standard
deviations of the prior N(0, I) the primitives were trained on); PPO clips only the action the env receives and
keeps the unclipped sample for its log-probabilities, so this bound is not a squashing of the Gaussian (an
unbounded z, the reference implementation's, is ``HierarchicalSkillEnv(latent_bound=None)``).
:class:`HybridDistribution` is a ``DiagGaussianDistribution`` whose action net outputs ``[skill logits | z means]``
(and, with a state-dependent log-std, ``| z log-stds``), so SB3's own code paths (network construction, optimizer,
``predict``, PPO's loss) serve it unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    MultiCategoricalDistribution,
    sum_independent_dims,
)
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from torch import nn
from torch.distributions import Categorical, Normal

from sb3_sbd.common.latent_space import HybridBox

#: The paper's meta policy: an MLP with three hidden layers of 64 units (ReLU), for the actor and the critic.
META_NET_ARCH: dict[str, list[int]] = {"pi": [64, 64, 64], "vf": [64, 64, 64]}
#: Bounds of a state-dependent log-std of z: the reference implementation's (``rl/policies/mlp_actor_critic.py``)
LOG_STD_BOUNDS = (-10.0, 2.0)


def _check_entropy_scale(scale: Any) -> float:
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale < 0:
        raise ValueError(f"categorical_entropy_scale must be a finite number >= 0, got {scale!r}")
    return float(scale)


class HybridDistribution(DiagGaussianDistribution):
    """
    Product of one categorical distribution per agent (its skill) and a diagonal Gaussian over all agents'
    behavior embeddings, as in the meta policy of Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via
    Skill Behavior Diversification", ICLR 2020.

    Actions are laid out as in :class:`HybridBox`. The action net outputs the concatenated skill logits followed by
    the embedding means; the log-std is a state-independent parameter of the embedding dimensions only, or, with
    ``state_dependent_log_std``, a third block of the action net's outputs (``[logits | means | log-stds]``, the
    log-stds clamped to :data:`LOG_STD_BOUNDS`), as the reference implementation's meta policy
    (``rl/policies/mlp_actor_critic.py``: a log-std head on the last hidden layer). Skill entries of an action are
    rounded to the nearest index when their log-probability is computed.

    :param skill_counts: number of skills of each agent
    :param latent_dim: size of each agent's behavior embedding
    :param state_dependent_log_std: whether the embeddings' log-std is an output of the actor (True) or a free
        parameter (False)
    :param categorical_entropy_scale: factor of the skills' categorical entropies in :meth:`entropy` (the
        reference's is 10, ``rl/policies/distributions.py``); the Gaussian's is 1
    """

    def __init__(
        self,
        skill_counts: Sequence[int],
        latent_dim: int,
        state_dependent_log_std: bool = False,
        categorical_entropy_scale: float = 1.0,
    ) -> None:
        self.skill_counts = [int(count) for count in skill_counts]
        self.n_agents = len(self.skill_counts)
        self.n_logits = sum(self.skill_counts)
        self.latent_size = self.n_agents * latent_dim
        self.state_dependent_log_std = bool(state_dependent_log_std)
        self.categorical_entropy_scale = _check_entropy_scale(categorical_entropy_scale)
        super().__init__(action_dim=self.n_agents + self.latent_size)
        self.categoricals: list[Categorical] = []

    @property
    def n_outputs(self) -> int:
        """Size of the action net's output."""
        return self.n_logits + self.latent_size * (2 if self.state_dependent_log_std else 1)

    def proba_distribution_net(self, latent_dim: int, log_std_init: float = 0.0) -> tuple[nn.Module, nn.Parameter]:
        """
        The action net (skill logits, embedding means and, state-dependent, log-stds) and the embeddings' log-std
        parameter (state-dependent: an empty one, which SB3's policy carries and this distribution ignores; the
        caller sets the log-std outputs' bias to ``log_std_init``).

        :param latent_dim: size of the policy's last hidden layer
        :param log_std_init: initial log-std of the embeddings
        """
        action_net = nn.Linear(latent_dim, self.n_outputs)
        if self.state_dependent_log_std:
            return action_net, nn.Parameter(th.zeros(0), requires_grad=False)
        log_std = nn.Parameter(th.ones(self.latent_size) * log_std_init, requires_grad=True)
        return action_net, log_std

    def proba_distribution(self, mean_actions: th.Tensor, log_std: th.Tensor) -> HybridDistribution:
        """
        :param mean_actions: output of the action net, ``[skill logits | embedding means]`` (state-dependent:
            ``| embedding log-stds`` after them)
        :param log_std: log-std of the embeddings (state-dependent: ignored)
        """
        if self.state_dependent_log_std:
            logits, means, log_std = th.split(mean_actions, [self.n_logits, self.latent_size, self.latent_size], dim=-1)
            log_std = log_std.clamp(*LOG_STD_BOUNDS)
        else:
            logits, means = th.split(mean_actions, [self.n_logits, self.latent_size], dim=-1)
        # torch's argument and sample checks cost about a quarter of each rollout step's policy call (measured: 0.84
        # against 0.64 ms with two agents, one torch thread); the logits and means come from the action net and the
        # samples from these distributions, so the checks have nothing to catch
        per_agent = th.split(logits, self.skill_counts, dim=-1)
        self.categoricals = [Categorical(logits=agent_logits, validate_args=False) for agent_logits in per_agent]
        std = log_std.exp() if self.state_dependent_log_std else th.ones_like(means) * log_std.exp()
        self.distribution = Normal(means, std, validate_args=False)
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
            entropy = entropy + self.categorical_entropy_scale * categorical.entropy()
        return entropy

    def sample(self) -> th.Tensor:
        skills = [categorical.sample().to(self.distribution.mean.dtype) for categorical in self.categoricals]
        return th.cat([th.stack(skills, dim=-1), self.distribution.rsample()], dim=-1)

    def mode(self) -> th.Tensor:
        """The most likely skill of every agent and the mean embeddings."""
        skills = [categorical.probs.argmax(dim=-1).to(self.distribution.mean.dtype) for categorical in self.categoricals]
        return th.cat([th.stack(skills, dim=-1), self.distribution.mean], dim=-1)


class ScaledMultiCategoricalDistribution(MultiCategoricalDistribution):
    """
    SB3's product of categoricals (the Modular meta policy's skills) whose :meth:`entropy` is scaled, as the
    reference implementation scales every categorical entropy (``rl/policies/distributions.py``: by 10).

    :param action_dims: number of skills of each agent
    :param entropy_scale: factor of the entropy
    """

    def __init__(self, action_dims: list[int], entropy_scale: float) -> None:
        super().__init__(action_dims)
        self.entropy_scale = _check_entropy_scale(entropy_scale)

    def entropy(self) -> th.Tensor:
        return self.entropy_scale * super().entropy()


class MetaPolicy(ActorCriticPolicy):
    """
    Actor-critic policy of the meta controller that composes frozen primitive skills (Lee, Yang, Lim, "Learning
    to Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020), for stock
    ``stable_baselines3.PPO``: ``PPO(MetaPolicy, env)``.

    On a :class:`HybridBox` action space (Modular-SBD: a skill and a behavior embedding per agent, see
    ``sb3_sbd.composition.FlatHybridAction``) the action distribution is a :class:`HybridDistribution`; on a
    MultiDiscrete action space (Modular: skills only) it is SB3's product of categoricals. Networks default to the
    paper's 3 x 64 ReLU MLP for actor and critic (the reference implementation builds 2 x 64: ``net_arch=dict(pi=[64,
    64], vf=[64, 64])``). ``predict(obs, deterministic=True)`` returns the most likely skills and the mean
    embeddings. Other arguments are those of ``ActorCriticPolicy``. The defaults are those every saved meta policy
    was trained with (SB3 rebuilds a loaded policy from its saved arguments); the AntPush-v0 entries of
    ``hyperparams/ppo.yml`` and ``ppo_modular.yml`` set the reference's values.

    :param observation_space: observation space of the hierarchical env
    :param action_space: a :class:`HybridBox` or a MultiDiscrete
    :param lr_schedule: learning rate schedule
    :param net_arch: hidden layers of actor and critic (default: three layers of 64 each)
    :param activation_fn: activation function (default: ReLU)
    :param state_dependent_log_std: on a :class:`HybridBox`, make the log-std of z an output of the actor (the
        reference's) rather than a free parameter (see :class:`HybridDistribution`); PPO's ``train/std`` log is
        then NaN (there is no free std to show). Refused on a MultiDiscrete, which has no z
    :param categorical_entropy_scale: factor of the skills' categorical entropy in the entropy PPO's loss uses
        (the reference's: 10; default 1, the plain entropy)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        state_dependent_log_std: bool = False,
        categorical_entropy_scale: float = 1.0,
        **kwargs: Any,
    ) -> None:
        if not isinstance(action_space, (HybridBox, spaces.MultiDiscrete, spaces.Discrete)):
            raise ValueError(
                f"MetaPolicy acts on a HybridBox (skills and behavior embeddings, see sb3_sbd.composition.FlatHybridAction) "
                f"or a MultiDiscrete (skills only), got {action_space}"
            )
        if isinstance(action_space, HybridBox) and kwargs.get("use_sde", False):
            raise ValueError("MetaPolicy's hybrid distribution does not support gSDE: use use_sde=False")
        if not isinstance(state_dependent_log_std, bool):
            raise ValueError(f"state_dependent_log_std must be True or False, got {state_dependent_log_std!r}")
        if categorical_entropy_scale != 1.0 and isinstance(action_space, spaces.Discrete):
            raise ValueError("categorical_entropy_scale needs a HybridBox or a MultiDiscrete action space")
        if state_dependent_log_std and not isinstance(action_space, HybridBox):
            raise ValueError(
                "state_dependent_log_std=True needs a HybridBox action space (Modular-SBD): a skills-only meta policy has "
                "no z and no log-std"
            )
        self.state_dependent_log_std = state_dependent_log_std
        self.categorical_entropy_scale = _check_entropy_scale(categorical_entropy_scale)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch={key: list(sizes) for key, sizes in META_NET_ARCH.items()} if net_arch is None else net_arch,
            activation_fn=activation_fn,
            **kwargs,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            state_dependent_log_std=self.state_dependent_log_std,
            categorical_entropy_scale=self.categorical_entropy_scale,
        )
        return data

    def _build(self, lr_schedule: Schedule) -> None:
        if isinstance(self.action_space, HybridBox):
            self.action_dist = HybridDistribution(
                self.action_space.skill_counts,
                self.action_space.latent_dim,
                state_dependent_log_std=self.state_dependent_log_std,
                categorical_entropy_scale=self.categorical_entropy_scale,
            )
        elif isinstance(self.action_space, spaces.MultiDiscrete) and self.categorical_entropy_scale != 1.0:
            nvec = [int(n) for n in self.action_space.nvec]
            self.action_dist = ScaledMultiCategoricalDistribution(nvec, self.categorical_entropy_scale)
        super()._build(lr_schedule)
        if isinstance(self.action_dist, HybridDistribution) and self.state_dependent_log_std:
            # the log-std outputs start at log_std_init (orthogonal init has set their bias to 0)
            assert isinstance(self.action_net, nn.Linear)
            with th.no_grad():
                self.action_net.bias[-self.action_dist.latent_size :] = self.log_std_init
