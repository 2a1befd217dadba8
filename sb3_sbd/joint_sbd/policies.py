"""
Decentralised actors and a centralised critic for stock SB3 ``SAC``: the MARL and MARL-SBD baselines.

Each agent has its own SAC actor on its own sub-observation; one twin critic reads the joint observation and the
joint action; the joint action's log-probability is the sum of the agents' (their Gaussians are independent), so
SAC's single entropy coefficient, with its default target entropy -|A|, tunes the entropy of the joint action.

The policy learns the agent layout from ``policy_kwargs["agents"]``, one of:

- an env id (``"JacoPickPushPlace-v0"``, or ``"module:EnvId"``): the env is made once and its
  ``env.unwrapped.agents`` is read;
- a list of ``AgentLayout`` or of dicts ``{"name": ..., "obs_indices": [...], "action_indices": [...]}``.

Both fit in an RL Zoo yml: ``policy_kwargs: "dict(agents='JacoPickPushPlace-v0')"``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, TypeAlias, cast

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.sac.policies import Actor, SACPolicy
from torch import nn

from sb3_sbd.common.latent_space import agent_latent
from sb3_sbd.envs.agents import AgentLayout, check_layout, get_agents
from sb3_sbd.sac_sbd.discriminator import MultiAgentDiscriminator
from sb3_sbd.sac_sbd.policies import PAPER_NET_ARCH, SACSBDPolicy

AgentsSpec: TypeAlias = str | Sequence[AgentLayout | Mapping[str, Any]]


def resolve_agents(agents: AgentsSpec | None) -> tuple[AgentLayout, ...]:
    """
    The agent layout given by an env id, ``AgentLayout`` objects or dicts (see the module docstring).

    :param agents: the layout, or where to read it
    """
    if agents is None:
        raise ValueError(
            "A multi-agent policy needs the agent layout: policy_kwargs=dict(agents='JacoPickPushPlace-v0') (an env id "
            "whose env publishes `agents`) or a list of AgentLayout / dict(name=..., obs_indices=..., action_indices=...)"
        )
    if isinstance(agents, str):
        env = gym.make(agents)
        try:
            return get_agents(env)
        finally:
            env.close()
    return tuple(
        agent if isinstance(agent, AgentLayout) else AgentLayout(agent["name"], agent["obs_indices"], agent["action_indices"])
        for agent in agents
    )


def layout_as_dicts(agents: Sequence[AgentLayout]) -> list[dict[str, Any]]:
    """The layout as plain dicts of lists (what a saved policy stores)."""
    return [
        {"name": a.name, "obs_indices": a.obs_indices.tolist(), "action_indices": a.action_indices.tolist()} for a in agents
    ]


class AgentObservation(BaseFeaturesExtractor):
    """
    Features extractor that keeps an agent's own sub-observation.

    :param observation_space: the joint (flat Box) observation space
    :param obs_indices: indices of the agent's entries
    """

    obs_indices: th.Tensor

    def __init__(self, observation_space: spaces.Box, obs_indices: Sequence[int] | np.ndarray) -> None:
        super().__init__(observation_space, features_dim=len(obs_indices))
        self.register_buffer("obs_indices", th.as_tensor(np.array(obs_indices), dtype=th.long), persistent=False)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return observations.index_select(-1, self.obs_indices)


class DecentralizedActor(BasePolicy):
    """
    One SB3 SAC ``Actor`` per agent, each on its own sub-observation and action sub-space, assembled into the
    joint action; ``action_log_prob`` sums the agents' log-probabilities. It stands where SAC expects its actor.

    :param observation_space: the joint observation space
    :param action_space: the joint action space
    :param agents: the agent layout (see :func:`resolve_agents`); every action index must belong to exactly one agent
    :param net_arch: hidden layers of every agent's actor
    :param activation_fn: activation function
    :param normalize_images: passed to SB3's actors (observation preprocessing)
    """

    action_space: spaces.Box
    _joint_order: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        agents: AgentsSpec,
        net_arch: list[int],
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
    ) -> None:
        super().__init__(observation_space, action_space, squash_output=True, normalize_images=normalize_images)
        self.agents = resolve_agents(agents)
        self.net_arch = net_arch
        self.activation_fn = activation_fn
        self.actors = nn.ModuleList(
            Actor(
                observation_space,
                spaces.Box(action_space.low[agent.action_indices], action_space.high[agent.action_indices], dtype=np.float32),
                net_arch,
                AgentObservation(observation_space, agent.obs_indices),
                agent.obs_dim,
                activation_fn=activation_fn,
                normalize_images=normalize_images,
            )
            for agent in self.agents
        )
        order = np.concatenate([agent.action_indices for agent in self.agents])
        self.register_buffer("_joint_order", th.as_tensor(np.argsort(order), dtype=th.long), persistent=False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(agents=layout_as_dicts(self.agents), net_arch=self.net_arch, activation_fn=self.activation_fn)
        return data

    @property
    def agent_actors(self) -> list[Actor]:
        """The agents' SAC actors, in the layout's order."""
        return [cast(Actor, actor) for actor in self.actors]

    def _joint(self, parts: list[th.Tensor]) -> th.Tensor:
        return th.cat(parts, dim=-1).index_select(-1, self._joint_order)

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._joint([actor(obs, deterministic) for actor in self.agent_actors])

    def action_log_prob(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        """Joint action and its log-probability, the sum of the agents'."""
        actions, log_probs = zip(*(actor.action_log_prob(obs) for actor in self.agent_actors), strict=True)
        return self._joint(list(actions)), th.stack(log_probs, dim=0).sum(dim=0)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self(observation, deterministic)


class MARLPolicy(SACPolicy):
    """
    SAC policy of the MARL baseline of Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill
    Behavior Diversification", ICLR 2020: one actor per agent on its own sub-observation, a centralised twin critic
    on the joint observation and action, for stock ``stable_baselines3.SAC``::

        SAC(MARLPolicy, "JacoPickPushPlace-v0", policy_kwargs=dict(agents="JacoPickPushPlace-v0"))

    SAC's one entropy coefficient and its default target entropy -|A| then apply to the joint action.

    :param observation_space: the joint observation space (a flat Box)
    :param action_space: the joint action space
    :param lr_schedule: learning rate schedule
    :param agents: the agent layout: an env id, ``AgentLayout`` objects or dicts (see the module docstring)
    :param net_arch: actor layers (each agent's) and critic layers; default the paper's
        ``{"pi": [64, 64, 64], "qf": [128, 128]}``
    :param activation_fn: activation function
    :param kwargs: other arguments of SB3's ``SACPolicy`` (gSDE and a shared features extractor are not supported)
    """

    actor: DecentralizedActor  # type: ignore[assignment]

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        agents: AgentsSpec | None = None,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        **kwargs: Any,
    ) -> None:
        if kwargs.get("use_sde", False):
            raise ValueError(f"{type(self).__name__} does not support gSDE: use use_sde=False")
        if kwargs.get("share_features_extractor", False):
            raise ValueError(f"{type(self).__name__}: the agents' actors cannot share a features extractor with the critic")
        self.agents = resolve_agents(agents)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=PAPER_NET_ARCH if net_arch is None else net_arch,
            activation_fn=activation_fn,
            **kwargs,
        )

    def actor_agents(self) -> tuple[AgentLayout, ...]:
        """The layout the actors read, in the observation the networks receive."""
        return self.agents

    def _check_agents(self, agents: Sequence[AgentLayout]) -> None:
        obs_dim, action_dim = self.observation_space.shape[0], self.action_space.shape[0]  # type: ignore[index]
        check_layout(agents, obs_dim, action_dim)
        covered = sum(agent.action_dim for agent in agents)
        if covered != action_dim:
            raise ValueError(
                f"The agents {[a.name for a in agents]} drive {covered} of the {action_dim} action entries: "
                "every action entry must belong to one agent"
            )

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> DecentralizedActor:  # type: ignore[override]
        agents = self.actor_agents()
        self._check_agents(agents)
        return DecentralizedActor(
            self.observation_space,  # type: ignore[arg-type]
            self.action_space,  # type: ignore[arg-type]
            agents,
            self.actor_kwargs["net_arch"],  # type: ignore[arg-type]
            activation_fn=self.activation_fn,
            normalize_images=self.normalize_images,
        ).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(agents=layout_as_dicts(self.agents))
        return data


class MARLSBDPolicy(MARLPolicy, SACSBDPolicy):
    """
    The low-level policy of MARL-SBD (Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill
    Behavior Diversification", ICLR 2020), for ``SACSBD`` and ``JointSBD``: as :class:`MARLPolicy`, with one
    behavior embedding per agent appended to the observation. Agent i's actor reads its sub-observation and z_i,
    the centralised critic reads everything, and one discriminator per agent recovers z_i from the agent's own
    sub-observation (:class:`MultiAgentDiscriminator`).

    ``latent_dim`` is the size of all agents' embeddings together (n_agents x N_z, agent by agent, in the order
    of the layout).

    :param observation_space: the env observation space (without z)
    :param action_space: the joint action space
    :param lr_schedule: learning rate schedule
    :param agents: the agent layout in the env observation (see :class:`MARLPolicy`)
    :param latent_dim: n_agents x the size of each agent's embedding
    :param kwargs: other arguments of :class:`MARLPolicy` and ``SACSBDPolicy``
    """

    discriminator: MultiAgentDiscriminator  # type: ignore[assignment]

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        agents: AgentsSpec | None = None,
        latent_dim: int = 10,
        **kwargs: Any,
    ) -> None:
        layout = resolve_agents(agents)
        if latent_dim < 1:
            raise ValueError(
                f"MARLSBDPolicy gives each agent its own z_i, so latent_dim must be >= 1, got {latent_dim}; a policy "
                "without z is MARLPolicy"
            )
        if latent_dim % len(layout) != 0:
            raise ValueError(f"latent_dim={latent_dim} must be n_agents ({len(layout)}) x the size of each agent's z")
        super().__init__(observation_space, action_space, lr_schedule, agents=layout, latent_dim=latent_dim, **kwargs)

    @property
    def agent_latent_dim(self) -> int:
        return self.latent_dim // len(self.agents)

    def actor_agents(self) -> tuple[AgentLayout, ...]:
        """Agent i reads its own sub-observation and its own z_i, which follows the env observation."""
        start = self.env_observation_space.shape[0]  # type: ignore[index]
        latent_indices = start + np.arange(self.latent_dim)
        return tuple(
            AgentLayout(
                agent.name,
                np.concatenate([agent.obs_indices, latent_indices[agent_latent(i, self.agent_latent_dim)]]),
                agent.action_indices,
            )
            for i, agent in enumerate(self.agents)
        )

    def make_discriminator(self) -> MultiAgentDiscriminator:  # type: ignore[override]
        """One discriminator per agent, each on its own sub-observation and its own z_i."""
        return MultiAgentDiscriminator(
            self.agents,
            self.env_observation_space.shape[0],  # type: ignore[index]
            self.agent_latent_dim,
            self.discriminator_arch,
            self.activation_fn,
        )
