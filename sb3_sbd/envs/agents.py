"""The agent layout an environment publishes, so that wrappers never hard-code index ranges."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np


@dataclass(frozen=True, eq=False)
class AgentLayout:
    """
    Where one agent (an arm, an ant) lives inside an environment's observation and action vectors.

    :param name: agent name, unique within the environment (``"right"``, ``"left"``, ``"ant0"`` ...)
    :param obs_indices: indices of the agent's own observation sub-vector, in the order a primitive of
        that agent expects them
    :param action_indices: indices of the agent's action sub-vector
    :param parts: named slices of the agent's own sub-observation that analyses read (a Jaco arm's ``"hand"`` and
        ``"object"``: their positions from the arm's base); none where the env names none
    """

    name: str
    obs_indices: np.ndarray = field(repr=False)
    action_indices: np.ndarray = field(repr=False)
    parts: Mapping[str, slice] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for attr in ("obs_indices", "action_indices"):
            value = np.asarray(getattr(self, attr), dtype=np.int64)
            if value.ndim != 1 or len(value) == 0:
                raise ValueError(f"Agent {self.name!r}: {attr} must be a non-empty 1-D index array")
            value.setflags(write=False)
            object.__setattr__(self, attr, value)
        for part, where in self.parts.items():
            if not isinstance(where, slice) or not range(len(self.obs_indices))[where]:
                raise ValueError(f"Agent {self.name!r}: part {part!r} must be a non-empty slice of its observation")
        object.__setattr__(self, "parts", dict(self.parts))

    @property
    def obs_dim(self) -> int:
        return len(self.obs_indices)

    @property
    def action_dim(self) -> int:
        return len(self.action_indices)

    def observation(self, obs: np.ndarray) -> np.ndarray:
        """The agent's sub-observation of a full observation (works on batches along axis 0)."""
        return obs[..., self.obs_indices]

    @classmethod
    def contiguous(
        cls,
        name: str,
        obs_start: int,
        obs_dim: int,
        action_start: int,
        action_dim: int,
        parts: Mapping[str, slice] | None = None,
    ) -> AgentLayout:
        """An agent whose observation and action are contiguous ranges (``parts``: see the class)."""
        return cls(
            name,
            np.arange(obs_start, obs_start + obs_dim),
            np.arange(action_start, action_start + action_dim),
            dict(parts or {}),
        )


def get_agents(env: gym.Env) -> tuple[AgentLayout, ...]:
    """
    The agent layout of an environment, looked up on its unwrapped core.

    :raises TypeError: when the environment does not publish an ``agents`` attribute
    """
    agents = getattr(env.unwrapped, "agents", None)
    if agents is None:
        raise TypeError(
            f"{type(env.unwrapped).__name__} does not describe its agents: a multi-agent env must have an "
            "`agents` attribute holding a tuple of sb3_sbd.envs.agents.AgentLayout"
        )
    return tuple(agents)


def get_meta_obs_indices(env: gym.Env) -> np.ndarray:
    """
    The observation indices that a policy coordinating the agents observes: the ``meta_obs_indices`` of the
    unwrapped env where it defines them (``AntPush-v0``: the agents' features without the goal's, as the reference's
    meta policy), else the whole observation.
    """
    indices = getattr(env.unwrapped, "meta_obs_indices", None)
    if indices is None:
        return np.arange(gym.spaces.flatdim(env.observation_space))
    return np.asarray(indices, dtype=np.int64)


def check_layout(agents: Sequence[AgentLayout], obs_dim: int, action_dim: int) -> None:
    """Raise ``ValueError`` if the layout does not fit vectors of the given sizes or repeats a name."""
    names = [agent.name for agent in agents]
    if len(set(names)) != len(names):
        raise ValueError(f"Agent names must be unique, got {names}")
    for agent in agents:
        if agent.obs_indices.max() >= obs_dim or agent.obs_indices.min() < 0:
            raise ValueError(f"Agent {agent.name!r}: observation indices fall outside [0, {obs_dim})")
        if agent.action_indices.max() >= action_dim or agent.action_indices.min() < 0:
            raise ValueError(f"Agent {agent.name!r}: action indices fall outside [0, {action_dim})")
    used = np.concatenate([agent.action_indices for agent in agents])
    if len(np.unique(used)) != len(used):
        raise ValueError("Two agents share an action index")
