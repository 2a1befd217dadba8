"""
PettingZoo ``ParallelEnv`` views of sb3-sbd's multi-agent tasks and of their composed meta-level env, so that
multi-agent RL libraries can train and benchmark on them (``pip install "sb3-sbd[pettingzoo]"``)::

    from sb3_sbd.experiments.pettingzoo import composed_parallel_env, parallel_env

    env = parallel_env("JacoPickPushPlace-v0")            # agents "right" and "left", 44-d observations, 9-d actions
    observations, infos = env.reset(seed=0)
    actions = {agent: env.action_space(agent).sample() for agent in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)

    meta = composed_parallel_env("JacoBarMoving-v0", "modular-sbd")  # a skill and a z per agent every T_low steps

Both are built from the layout the gymnasium env publishes (``env.unwrapped.agents``: the observation and action
indices of each agent), as :class:`~sb3_sbd.composition.HierarchicalSkillEnv` is. The tasks are cooperative: every
agent gets the team's reward, and an episode ends for all agents at once. Each agent's ``infos`` entry is the
env's ``info`` (the reward terms, ``is_success``, ``physics_unstable``); ``state()`` is the full observation, for
centralised critics.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

try:
    from pettingzoo import ParallelEnv
except ImportError as e:  # an optional extra
    raise ImportError(f"{e}: sb3_sbd.experiments.pettingzoo needs PettingZoo: pip install 'sb3-sbd[pettingzoo]'") from e

from sb3_sbd.composition.hierarchical import HierarchicalSkillEnv
from sb3_sbd.envs.agents import AgentLayout, get_agents
from sb3_sbd.experiments.composed_env import make_composed_env

Observation = Literal["agent", "shared"]


def _check_observation(observation: str) -> None:
    if observation not in ("agent", "shared"):
        raise ValueError(f"observation must be 'agent' (each agent its own features) or 'shared', got {observation!r}")


def _sub_box(space: spaces.Box, indices: np.ndarray) -> spaces.Box:
    return spaces.Box(space.low[indices], space.high[indices], dtype=space.dtype)  # type: ignore[arg-type]


class _CooperativeParallelEnv(ParallelEnv[str, np.ndarray, Any]):
    """
    What both views share: agents named by the layout, the team's reward for every agent, one episode end for all,
    the env's ``info`` for every agent, rendering and closing through the gymnasium env.
    """

    def __init__(self, env: gym.Env, layouts: tuple[AgentLayout, ...], name: str) -> None:
        self.env = env
        self.layouts = layouts
        self.possible_agents: list[str] = [agent.name for agent in layouts]
        self.agents: list[str] = []
        self.render_mode = env.render_mode
        self.metadata = {
            "name": name,
            "render_modes": list(env.metadata.get("render_modes", [])),
            "render_fps": env.metadata.get("render_fps"),
            "is_parallelizable": True,
        }
        self.observation_spaces: dict[str, spaces.Space] = {}
        self.action_spaces: dict[str, spaces.Space] = {}
        self._state: np.ndarray | None = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def state(self) -> np.ndarray:
        """The full observation (of the task; of the meta policy for the composed env), a copy."""
        if self._state is None:
            raise RuntimeError("Call reset() before state()")
        return self._state.copy()

    def render(self) -> Any:
        return self.env.render()

    def close(self) -> None:
        self.env.close()

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _check_actions(self, actions: Mapping[str, Any]) -> None:
        if not self.agents:
            raise RuntimeError("The episode has ended (no live agents): call reset() before step()")
        missing = [agent for agent in self.agents if agent not in actions]
        unknown = sorted(set(actions) - set(self.agents))
        if missing or unknown:
            problems = ([f"no action for {missing}"] if missing else []) + ([f"unknown agents {unknown}"] if unknown else [])
            raise ValueError(f"step() takes one action per live agent {self.agents}: {'; '.join(problems)}")

    def _reset_options(self, options: dict[str, Any] | None) -> None:
        """
        The tasks take no reset options and refuse any given (``reset(options=...)`` raises); PettingZoo's API
        accepts them, and its ``parallel_api_test`` resets with ``{"options": 1}``, so the views drop them with a
        warning instead.
        """
        if options:
            warnings.warn(f"{type(self).__name__}: the tasks take no reset options; {options!r} ignored", stacklevel=3)

    def _reset(self, obs: np.ndarray, info: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        self.agents = list(self.possible_agents)
        self._state = np.asarray(obs)
        return self._split(self._state), {agent: dict(info) for agent in self.agents}

    def _step(
        self, obs: np.ndarray, reward: Any, terminated: bool, truncated: bool, infos: dict[str, dict[str, Any]]
    ) -> tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]]:
        agents = self.agents
        self._state = np.asarray(obs)
        observations = self._split(self._state)
        rewards = dict.fromkeys(agents, float(reward))
        terminations = dict.fromkeys(agents, bool(terminated))
        truncations = dict.fromkeys(agents, bool(truncated))
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos


class TaskParallelEnv(_CooperativeParallelEnv):
    """
    A PettingZoo ``ParallelEnv`` of one of sb3-sbd's multi-agent gymnasium envs (``JacoPickPushPlace-v0``,
    ``JacoBarMoving-v0``, ``AntPush-v0``; any env of the package with an agent layout).

    - Agents: the names of the env's layout, in its order (``"right"``, ``"left"``; ``"ant0"``, ``"ant1"``).
    - Observation of an agent: with ``observation="agent"`` its own sub-vector of the env's observation (its
      ``obs_indices``: what a primitive of that agent observes), with ``"shared"`` the whole observation.
    - Action of an agent: its sub-vector of the joint action (``action_indices``), ``Box(-1, 1)``.
    - Reward, terminations, truncations: the env's, the same for every agent (the tasks are cooperative); the
      time limit of the registration truncates.
    - ``infos[agent]``: the env's ``info`` (the ``reward_*`` terms, ``is_success``, ``physics_unstable``).
    - ``state()`` / ``state_space``: the env's full observation.

    :param env: the gymnasium env (``gym.make(env_id)``), whose unwrapped core publishes ``agents``
    :param observation: ``"agent"`` or ``"shared"`` (see above)
    """

    def __init__(self, env: gym.Env, observation: Observation = "agent") -> None:
        _check_observation(observation)
        if not isinstance(env.observation_space, spaces.Box) or len(env.observation_space.shape) != 1:
            raise ValueError(f"TaskParallelEnv needs a flat Box observation space, got {env.observation_space}")
        if not isinstance(env.action_space, spaces.Box) or len(env.action_space.shape) != 1:
            raise ValueError(f"TaskParallelEnv needs a flat Box action space, got {env.action_space}")
        spec_id = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
        super().__init__(env, get_agents(env), f"sb3_sbd/{spec_id}")
        self.observation = observation
        full, joint = env.observation_space, env.action_space
        self.state_space = full
        for agent in self.layouts:
            indices = agent.obs_indices if observation == "agent" else np.arange(full.shape[0])
            self.observation_spaces[agent.name] = _sub_box(full, indices)
            self.action_spaces[agent.name] = _sub_box(joint, agent.action_indices)
        self._joint_action = np.zeros(joint.shape, dtype=joint.dtype)

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        if self.observation == "shared":
            return {agent.name: obs.copy() for agent in self.layouts}
        return {agent.name: obs[agent.obs_indices] for agent in self.layouts}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        self._reset_options(options)
        obs, info = self.env.reset(seed=seed)
        return self._reset(obs, info)

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]]:
        self._check_actions(actions)
        joint = self._joint_action.copy()
        for agent in self.layouts:
            action = np.asarray(actions[agent.name], dtype=joint.dtype)
            if action.shape != (agent.action_dim,):
                raise ValueError(
                    f"Agent {agent.name!r}: expected an action of shape ({agent.action_dim},), got {action.shape}"
                )
            joint[agent.action_indices] = action
        obs, reward, terminated, truncated, info = self.env.step(joint)
        infos = {agent: dict(info) for agent in self.agents}
        return self._step(obs, reward, terminated, truncated, infos)


class ComposedParallelEnv(_CooperativeParallelEnv):
    """
    A PettingZoo ``ParallelEnv`` of the composed meta-level env (:class:`~sb3_sbd.composition.HierarchicalSkillEnv`,
    Lee, Yang, Lim, ICLR 2020): at every step each agent picks one of its skills and, for Modular-SBD, the behavior
    embedding z its primitive runs with for the next T_low env steps.

    - Action of an agent: ``Dict(skill=Discrete(m), z=Box(-bound, bound, (latent_dim,)))`` where the hierarchical
      env takes z (``behavior=True``, Modular-SBD), ``Discrete(m)`` where it does not (Modular).
    - Observation of an agent: the meta observation (``HierarchicalSkillEnv.observation_space``: on ``AntPush-v0``
      without the goal's features, as the reference's meta policy); with ``observation="agent"`` only the entries
      of it that are the agent's own features (those of its ``obs_indices`` that the meta observation holds).
    - Reward: the team's, summed over the T_low env steps; terminations and truncations as the hierarchical env's.
    - ``infos[agent]``: the hierarchical env's ``info`` with the agent's own ``skill`` (index), ``skill_name`` and
      ``z`` (with ``behavior=True``) in place of the joint ``skills``, ``skill_names`` and ``z``.
    - ``state()`` / ``state_space``: the meta observation.

    :param env: a :class:`~sb3_sbd.composition.HierarchicalSkillEnv`, or a wrapper of one (``FlatHybridAction``, as
        :func:`sb3_sbd.make_composed_env` returns it for Modular-SBD: the view acts on the hierarchical env under it)
    :param observation: ``"agent"`` or ``"shared"`` (see above)
    """

    def __init__(self, env: gym.Env, observation: Observation = "agent") -> None:
        _check_observation(observation)
        hierarchical = _find_hierarchical(env)
        spec = hierarchical.unwrapped.spec
        super().__init__(hierarchical, hierarchical.agents, f"sb3_sbd/composed/{spec.id if spec else 'env'}")
        self.hierarchical = hierarchical
        self.observation = observation
        meta_space = hierarchical.observation_space
        assert isinstance(meta_space, spaces.Box)
        self.state_space = meta_space
        meta_indices = hierarchical.meta_obs_indices
        self._positions: dict[str, np.ndarray] = {}
        for agent, count in zip(self.layouts, hierarchical.skill_counts, strict=True):
            if observation == "agent":
                positions = np.flatnonzero(np.isin(meta_indices, agent.obs_indices))
                if len(positions) == 0:
                    raise ValueError(f"Agent {agent.name!r}: the meta observation holds none of its own features")
            else:
                positions = np.arange(meta_space.shape[0])
            self._positions[agent.name] = positions
            self.observation_spaces[agent.name] = _sub_box(meta_space, positions)
            skill = spaces.Discrete(count)
            if hierarchical.behavior:
                bound = hierarchical.latent_bound
                z = spaces.Box(-bound, bound, (hierarchical.latent_dim,), dtype=np.float32)
                self.action_spaces[agent.name] = spaces.Dict({"skill": skill, "z": z})
            else:
                self.action_spaces[agent.name] = skill

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {name: obs[positions] for name, positions in self._positions.items()}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        self._reset_options(options)
        obs, info = self.hierarchical.reset(seed=seed)
        return self._reset(obs, info)

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]]:
        self._check_actions(actions)
        names = self.possible_agents
        if self.hierarchical.behavior:
            for name in names:
                if not isinstance(actions[name], Mapping) or not {"skill", "z"} <= set(actions[name]):
                    raise ValueError(f"Agent {name!r}: the action is a dict with 'skill' and 'z', got {actions[name]!r}")
            meta_action: Any = {
                "skill": np.array([np.asarray(actions[name]["skill"]).item() for name in names]),
                "z": np.stack([np.asarray(actions[name]["z"], dtype=np.float32) for name in names]),
            }
        else:
            meta_action = np.array([np.asarray(actions[name]).item() for name in names])
        obs, reward, terminated, truncated, info = self.hierarchical.step(meta_action)
        # Monitor's "episode" entry is left out: its wall-clock time differs between two runs of the same seed
        shared = {key: value for key, value in info.items() if key not in ("skills", "skill_names", "z", "episode")}
        infos = {}
        for i, name in enumerate(self.agents):
            own = {"skill": int(info["skills"][i]), "skill_name": info["skill_names"][i]}
            if "z" in info:
                own["z"] = info["z"][i]
            infos[name] = {**shared, **own}
        return self._step(obs, reward, terminated, truncated, infos)


def _find_hierarchical(env: gym.Env) -> HierarchicalSkillEnv:
    layer: Any = env
    while not isinstance(layer, HierarchicalSkillEnv):
        if not isinstance(layer, gym.Wrapper):
            raise ValueError(f"ComposedParallelEnv needs a HierarchicalSkillEnv (or a wrapper of one), got {env}")
        layer = layer.env
    return layer


def parallel_env(
    env_id: str, observation: Observation = "agent", render_mode: str | None = None, **env_kwargs: Any
) -> TaskParallelEnv:
    """
    The PettingZoo view of a task: :class:`TaskParallelEnv` of ``gym.make(env_id, render_mode=render_mode,
    **env_kwargs)``.

    :param env_id: a registered sb3-sbd env, e.g. ``"JacoPickPushPlace-v0"``, ``"JacoBarMoving-v0"``, ``"AntPush-v0"``
    :param observation: ``"agent"``: each agent its own features; ``"shared"``: every agent the whole observation
    :param render_mode: ``"rgb_array"``, ``"depth_array"``, ``"human"`` or None
    :param env_kwargs: the env's own arguments
    """
    _check_observation(observation)
    return TaskParallelEnv(gym.make(env_id, render_mode=render_mode, **env_kwargs), observation)


def composed_parallel_env(
    task: str, method: str = "modular-sbd", observation: Observation = "agent", render_mode: str | None = None
) -> ComposedParallelEnv:
    """
    The PettingZoo view of a task composed from its primitives as the package's yml entry of a modular method
    composes it (``hyperparams/ppo.yml`` for Modular-SBD, ``ppo_modular.yml`` for Modular; the same env as
    :func:`sb3_sbd.make_composed_env`, with ``render_mode`` passed to the task env).

    :param task: ``"JacoPickPushPlace-v0"``, ``"JacoBarMoving-v0"`` or ``"AntPush-v0"``
    :param method: ``"modular-sbd"`` (a skill and a z per agent) or ``"modular"`` (a skill per agent)
    :param observation: ``"agent"`` or ``"shared"`` (see :class:`ComposedParallelEnv`)
    :param render_mode: the task env's render mode
    :raises FileNotFoundError: when the entry's primitives are neither shipped nor on disk
    :raises ValueError: for a task or method that is not one of the paper's modular ones
    """
    _check_observation(observation)
    return ComposedParallelEnv(make_composed_env(task, method, render_mode=render_mode), observation)


__all__ = ["ComposedParallelEnv", "TaskParallelEnv", "composed_parallel_env", "parallel_env"]
