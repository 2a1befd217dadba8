"""
The behavior embedding z and where it travels: appended to a flat observation (the input of a latent-conditioned
policy), drawn from its prior N(0, I), kept as the recurrent state of ``predict``, laid out agent by agent when each
agent has its own, and joined to skill indices in a meta policy's action (:class:`HybridBox`).

Every module that appends, splits or draws z does it with these helpers, so that the convention (z after the env
observation; agent i's z at entries ``i * d .. (i + 1) * d - 1`` of it) has one home.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces

#: an observation batch as NumPy or torch holds it (the split helpers slice either)
Array = TypeVar("Array", np.ndarray, th.Tensor)


def check_conditionable(observation_space: spaces.Space) -> spaces.Box:
    """
    Return the observation space if a behavior embedding can be appended to it, else raise ``ValueError``.

    :param observation_space: an environment's observation space
    """
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise ValueError(
            f"A behavior embedding is appended to a flat Box observation, got {observation_space}. "
            "Flatten the observation first (gymnasium.wrappers.FlattenObservation) or use a Box env."
        )
    return observation_space


def latent_observation_space(observation_space: spaces.Space, latent_dim: int) -> spaces.Box:
    """
    The observation space with ``latent_dim`` unbounded entries appended (the behavior embedding z), as float32.

    :param observation_space: a flat Box observation space
    :param latent_dim: size of z; 0 (a primitive without z) gives the observation space itself, as float32
    """
    if not isinstance(latent_dim, (int, np.integer)) or isinstance(latent_dim, bool) or latent_dim < 0:
        raise ValueError(f"latent_dim must be an integer >= 0, got {latent_dim!r}")
    box = check_conditionable(observation_space)
    inf = np.full(latent_dim, np.inf, dtype=np.float32)
    return spaces.Box(
        low=np.concatenate([box.low.astype(np.float32), -inf]),
        high=np.concatenate([box.high.astype(np.float32), inf]),
        dtype=np.float32,
    )


def append_latent(obs: np.ndarray, z: np.ndarray, dtype: type[np.floating] = np.float32) -> np.ndarray:
    """
    The observation(s) with z appended, as a latent-conditioned policy reads them.

    :param obs: shape (obs_dim,) or (n, obs_dim)
    :param z: shape (latent_dim,) or (n, latent_dim), as many rows as ``obs``
    :param dtype: of the result (float32, what the networks read; the NumPy primitives compute in float64)
    """
    return np.concatenate([np.asarray(obs, dtype=dtype), np.asarray(z, dtype=dtype)], axis=-1)


def append_latent_to_terminals(infos: list[dict[str, Any]], dones: np.ndarray, latents: np.ndarray) -> None:
    """
    Append to the ``terminal_observation`` of every env that finished an episode the z it played that episode with
    (in place: SB3 stores it as the last transition's next observation).

    :param infos: the step's infos
    :param dones: which envs finished an episode
    :param latents: z per env, of the episodes that just ended
    """
    for i in np.flatnonzero(dones):
        terminal = infos[i].get("terminal_observation")
        if terminal is not None:
            infos[i]["terminal_observation"] = append_latent(terminal, latents[i])


def split_latent(observations: Array, latent_dim: int) -> tuple[Array, Array]:
    """
    The env observation and z of observations that end with z (NumPy arrays or torch tensors, any batch shape).

    :param observations: shape (..., obs_dim + latent_dim)
    :param latent_dim: size of z (0: the observations and an empty z)
    """
    obs_dim = observations.shape[-1] - latent_dim  # not [..., :-latent_dim], which is empty for latent_dim 0
    return observations[..., :obs_dim], observations[..., obs_dim:]


def agent_latent(agent: int, agent_latent_dim: int) -> slice:
    """
    Where agent ``agent``'s own z_i lies in a z that holds one per agent (agent by agent, in the layout's order).

    :param agent: the agent's position in the layout
    :param agent_latent_dim: size of each agent's z
    """
    return slice(agent * agent_latent_dim, (agent + 1) * agent_latent_dim)


def sample_prior(n: int, latent_dim: int, rng: np.random.Generator | None = None) -> np.ndarray:
    """
    ``n`` behavior embeddings drawn from the prior N(0, I), float32, shape (n, latent_dim).

    :param n: how many
    :param latent_dim: size of z
    :param rng: the generator; None: NumPy's global one (so that seeding NumPy fixes what ``predict`` draws)
    """
    draw = np.random.standard_normal if rng is None else rng.standard_normal
    return draw((n, latent_dim)).astype(np.float32)


def latent_state(
    state: np.ndarray | tuple[np.ndarray, ...] | None, episode_start: np.ndarray | None, n: int, latent_dim: int
) -> np.ndarray:
    """
    The z of ``n`` envs when ``predict`` keeps z as its recurrent state: drawn from the prior where there is no
    state yet and for every env that starts an episode, else the z of ``state``.

    :param state: z per env as the previous call returned it, or None
    :param episode_start: which envs start an episode, or None
    :param n: number of envs
    :param latent_dim: size of z
    :return: shape (n, latent_dim), float32 (a copy: ``state`` is left as it is)
    """
    if state is None:
        return sample_prior(n, latent_dim)
    z = np.array(state, dtype=np.float32)
    if z.size != n * latent_dim:
        raise ValueError(f"state (z) must hold {n} x latent_dim={latent_dim} values, got shape {np.shape(state)}")
    z = z.reshape(n, latent_dim)
    if episode_start is not None:
        restart = np.asarray(episode_start, dtype=bool).reshape(-1)
        if restart.any():
            z[restart] = sample_prior(int(restart.sum()), latent_dim)
    return z


#: The Box bound of unbounded embedding entries in a :class:`HybridBox`: the largest finite float32
UNBOUNDED_LATENT = float(np.finfo(np.float32).max)


class HybridBox(spaces.Box):
    """
    A flat Box holding one skill index per agent followed by one behavior embedding per agent.

    Entry ``i < n_agents`` is agent i's skill index, bounded to ``[0, skill_counts[i] - 1]`` (a float: PPO samples
    and stores it as one); the remaining ``n_agents * latent_dim`` entries are the embeddings, agent by agent,
    bounded to ``[-latent_bound, latent_bound]``.

    Unbounded embeddings (``latent_bound=None`` or ``math.inf``; then ``latent_bound`` is ``math.inf``): SB3 refuses
    a Box with infinite bounds, so the Box's bounds of those entries are the largest finite float32
    (:data:`UNBOUNDED_LATENT`), which PPO's clipping leaves every finite sample within, and :meth:`split` clips
    nothing.

    :param skill_counts: number of skills of each agent (m_1, ..., m_N)
    :param latent_dim: size of each agent's behavior embedding
    :param latent_bound: bound of every embedding entry; None or ``math.inf``: unbounded
    :param seed: seed of the space's sampler
    """

    def __init__(
        self, skill_counts: Sequence[int], latent_dim: int, latent_bound: float | None = 3.0, seed: int | None = None
    ) -> None:
        counts = tuple(int(count) for count in skill_counts)
        if len(counts) == 0 or min(counts) < 1:
            raise ValueError(f"Every agent needs at least one skill, got skill counts {counts}")
        if latent_dim < 1:
            raise ValueError(f"latent_dim must be a positive integer, got {latent_dim}")
        if latent_bound is None:
            latent_bound = math.inf
        if np.isnan(latent_bound) or latent_bound <= 0:
            raise ValueError(f"latent_bound must be a positive number (None or inf: unbounded), got {latent_bound}")
        box_bound = min(float(latent_bound), UNBOUNDED_LATENT)
        n_latent = len(counts) * latent_dim
        low = np.concatenate([np.zeros(len(counts)), np.full(n_latent, -box_bound)]).astype(np.float32)
        high = np.concatenate([np.asarray(counts) - 1.0, np.full(n_latent, box_bound)]).astype(np.float32)
        super().__init__(low=low, high=high, dtype=np.float32, seed=seed)
        self.skill_counts = counts
        self.latent_dim = int(latent_dim)
        self.latent_bound = float(latent_bound)
        self._max_skill = np.asarray(counts, dtype=np.int64) - 1

    @property
    def n_agents(self) -> int:
        return len(self.skill_counts)

    @property
    def latent_bounded(self) -> bool:
        """Whether the embeddings are bounded (clipped to ``+-latent_bound``)."""
        return math.isfinite(self.latent_bound)

    def split(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Skill indices (rounded and clipped to each agent's range) and embeddings (clipped to the bound, if bounded)
        of a flat action.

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
        """A uniformly drawn skill per agent and embeddings drawn from the prior N(0, I), clipped to the bound (if any)."""
        if mask is not None or probability is not None:
            raise ValueError("HybridBox.sample() takes no mask or probability")
        skills = self.np_random.integers(self.skill_counts)
        latents = sample_prior(self.n_agents, self.latent_dim, self.np_random)
        return self.join(skills, np.clip(latents, -self.latent_bound, self.latent_bound))

    def __repr__(self) -> str:
        return f"HybridBox(skill_counts={self.skill_counts}, latent_dim={self.latent_dim}, latent_bound={self.latent_bound})"
