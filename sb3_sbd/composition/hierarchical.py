"""Skill composition: frozen primitives behind an env whose actions are a skill (and z) per agent every T_low steps."""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, SupportsFloat, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_sbd.common.checks import DEFAULT_SKILL_INTERVAL, check_flag, check_real, check_skill_interval
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition.frozen import FrozenPrimitive
from sb3_sbd.composition.resolve import as_primitive
from sb3_sbd.envs.agents import get_agents, get_meta_obs_indices

if TYPE_CHECKING:
    from sb3_sbd.sac_sbd.sac_sbd import SACSBD

PrimitiveLike = Union[str, pathlib.Path, "SACSBD", FrozenPrimitive]


def _skill_name(primitive: PrimitiveLike, index: int) -> str:
    return pathlib.Path(primitive).stem if isinstance(primitive, (str, pathlib.Path)) else f"skill {index}"


class HierarchicalSkillEnv(gym.Wrapper):
    """
    The meta-level environment of skill composition (Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills
    via Skill Behavior Diversification", ICLR 2020): every ``skill_interval`` (T_low) env steps it takes one meta
    action, a skill index per agent and, with ``behavior=True``, a behavior embedding z per agent. For T_low steps
    each agent's chosen primitive then acts deterministically on that agent's own observation and its z, and the
    actions are assembled into the joint action with the agent layout the env publishes (``env.unwrapped.agents``).

    - Action space: ``Dict(skill=MultiDiscrete([m_1, ..., m_N]), z=Box(N, latent_dim))`` with ``behavior=True``
      (Modular-SBD); ``MultiDiscrete([m_1, ..., m_N])`` with ``behavior=False`` (Modular: the primitives get
      z = 0, the prior's mean, or no z for primitives trained without it, ``latent_dim`` 0). Agents are ordered as
      in the env's layout. For PPO, wrap the Dict version with :class:`FlatHybridAction`; the MultiDiscrete version
      goes to PPO as it is.
    - Observation: what the meta policy sees, ``obs[meta_obs_indices]``: by default the env's
      ``meta_obs_indices`` where it defines them (``AntPush-v0``: its first 94 entries, the ants' and the box's
      features without the goal's, as the reference's meta policy), else the full observation. The primitives still
      act on their own agents' sub-vectors of the full observation.
    - Reward: the sum of env rewards over the interval. An episode that ends inside an interval ends the meta step.
    - ``info``: the env's info of the last step (``is_success`` and the reward terms), plus ``skills`` (the chosen
      index per agent), ``skill_names``, ``z`` (with ``behavior=True``: the behavior embedding the meta policy chose
      for each agent, clipped to the bound if there is one, shape ``(n_agents, latent_dim)``) and ``env_steps`` (env
      steps this meta step took).

    Primitives are given per agent name, as saved SACSBD zips, ``.npz`` files of ``FrozenPrimitive.save``,
    SACSBD models or ``FrozenPrimitive`` objects; a skill's index is its position in the agent's list. They run in
    the env process, on CPU, without gradients. A primitive whose observation or action shape does not fit its
    agent is refused with an error naming agent, skill, expected and actual shapes.

    :param env: a multi-agent env with a flat Box observation, a Box action and an ``agents`` layout
    :param primitives: skill list per agent name, e.g. ``{"right": [pick, place], "left": [push]}``; every agent of
        the env needs at least one skill
    :param skill_interval: T_low, env steps per meta step (the paper: 1 for Jaco, 5 for Ant)
    :param behavior: whether the meta policy chooses the behavior embeddings (False: the Modular baseline, whose
        primitives may be trained without z; True needs primitives that take z)
    :param latent_bound: bound of every entry of z in the action space (z is clipped to it); 3 is three standard
        deviations of the prior N(0, I) the primitives were trained with. None (or ``math.inf``): z is unbounded
        and reaches the primitives unclipped, as in the reference implementation, where each primitive's own input
        normalisation clips it (``FrozenPrimitive``'s normalisation: the raw input to +-200, the normalised one to
        +-5); the ``z`` space is then ``Box(-inf, inf)`` and :class:`FlatHybridAction` makes an unbounded
        :class:`HybridBox` of it
    :param allow_other_agents: let a primitive act for another agent of the env than the one it was trained for
        (a right-arm primitive on the left arm). By default a primitive whose metadata names an agent of this env
        (``metadata["agent"]``, written by ``python -m sb3_sbd ship`` and kept in the manifest) is refused on the others; a
        primitive of an agent the env does not have (``"ant"`` in a two-ant env) is accepted for any agent.
    :param meta_obs_indices: the observation entries the meta policy sees (default:
        ``sb3_sbd.envs.get_meta_obs_indices(env)``)
    :param zero_z: give the primitives z = 0 whatever the meta policy chose (the action space is unchanged): the
        stage analysis's test of whether a Modular-SBD meta policy uses z. True: every agent's primitive; a list of
        agent names: those agents' only, the others keep the chosen z (whose z matters). Also settable later with
        :meth:`set_zero_z`, e.g. ``vec_env.env_method("set_zero_z", ["right"])``
    :param timeout_as_terminal: end an episode that the env truncates (its time limit) as terminated instead, so
        that PPO does not bootstrap the last meta step from the value of the last observation: the reference
        implementation's meta policy treats the time limit as a terminal state. ``info["TimeLimit.truncated"]`` of
        such a step is False
    """

    def __init__(
        self,
        env: gym.Env,
        primitives: Mapping[str, Sequence[PrimitiveLike]],
        skill_interval: int = DEFAULT_SKILL_INTERVAL,
        behavior: bool = True,
        latent_bound: float | None = 3.0,
        allow_other_agents: bool = False,
        meta_obs_indices: Sequence[int] | np.ndarray | None = None,
        zero_z: bool | Sequence[str] = False,
        timeout_as_terminal: bool = False,
    ) -> None:
        super().__init__(env)
        check_skill_interval(skill_interval)
        if not isinstance(env.observation_space, spaces.Box) or len(env.observation_space.shape) != 1:
            raise ValueError(f"HierarchicalSkillEnv needs a flat Box observation space, got {env.observation_space}")
        if not isinstance(env.action_space, spaces.Box) or len(env.action_space.shape) != 1:
            raise ValueError(f"HierarchicalSkillEnv needs a flat Box action space, got {env.action_space}")
        self.agents = get_agents(env)
        names = [agent.name for agent in self.agents]
        unknown = sorted(set(primitives) - set(names))
        missing = [name for name in names if not primitives.get(name)]
        if unknown or missing:
            raise ValueError(
                f"Primitives are given per agent of {type(env.unwrapped).__name__}, whose agents are {names}: "
                + (f"unknown agent(s) {unknown}" if unknown else "")
                + ("; " if unknown and missing else "")
                + (f"no primitive for agent(s) {missing}" if missing else "")
            )
        self.skill_interval = int(skill_interval)
        self.behavior = check_flag(behavior, "behavior", "HierarchicalSkillEnv: ")
        self.allow_other_agents = check_flag(allow_other_agents, "allow_other_agents", "HierarchicalSkillEnv: ")
        self.timeout_as_terminal = check_flag(timeout_as_terminal, "timeout_as_terminal", "HierarchicalSkillEnv: ")
        self.set_zero_z(zero_z)
        # 0 would clip every z to 0; NaN would pass every z through NaN; None or inf: unbounded
        latent_bound = check_real(
            math.inf if latent_bound is None else latent_bound,
            "latent_bound",
            "HierarchicalSkillEnv: ",
            minimum=0.0,
            strict=True,
            allow_inf=True,
        )
        self.skills: tuple[tuple[FrozenPrimitive, ...], ...] = tuple(
            tuple(as_primitive(p) for p in primitives[name]) for name in names
        )
        self.skill_names: tuple[tuple[str, ...], ...] = tuple(
            tuple(_skill_name(p, k) for k, p in enumerate(primitives[name])) for name in names
        )
        self._check_primitives()
        self.skill_counts = tuple(len(agent_skills) for agent_skills in self.skills)
        skill_space = spaces.MultiDiscrete(list(self.skill_counts))
        if self.behavior:
            self.latent_dim = self.skills[0][0].latent_dim
            self.action_space = spaces.Dict(
                {
                    "skill": skill_space,
                    "z": spaces.Box(-latent_bound, latent_bound, (len(self.agents), self.latent_dim), dtype=np.float32),
                }
            )
        else:
            self.latent_dim = 0
            self.action_space = skill_space
        self.latent_bound = float(latent_bound)
        self._clip_z = math.isfinite(self.latent_bound)
        self.meta_obs_indices = self._meta_indices(env, meta_obs_indices)
        # the whole observation in order (every env but AntPush): hand it on without a copy at every step
        self._sees_all = np.array_equal(self.meta_obs_indices, np.arange(env.observation_space.shape[0]))  # type: ignore[index]
        full = env.observation_space
        self.observation_space = spaces.Box(
            full.low[self.meta_obs_indices],
            full.high[self.meta_obs_indices],
            dtype=full.dtype,  # type: ignore[arg-type]
        )
        self._action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        self._obs: np.ndarray | None = None

    @staticmethod
    def _meta_indices(env: gym.Env, indices: Sequence[int] | np.ndarray | None) -> np.ndarray:
        size = int(env.observation_space.shape[0])  # type: ignore[index]
        chosen = get_meta_obs_indices(env) if indices is None else np.asarray(indices)
        if chosen.ndim != 1 or len(chosen) == 0 or chosen.dtype.kind not in "iu":
            raise ValueError(f"meta_obs_indices must be a non-empty list of integers, got {chosen!r}")
        if chosen.min() < 0 or chosen.max() >= size or len(np.unique(chosen)) != len(chosen):
            raise ValueError(f"meta_obs_indices must be distinct indices in [0, {size}), got {chosen.tolist()}")
        return chosen.astype(np.int64)

    def _meta_obs(self, obs: np.ndarray) -> np.ndarray:
        return obs if self._sees_all else obs[self.meta_obs_indices]

    def set_zero_z(self, zero_z: bool | Sequence[str]) -> None:
        """
        Give the primitives z = 0 from now on: every agent's (True), the named agents' (a list of names), or none,
        the meta policy's z (False or an empty list); see ``zero_z``. ``self.zero_z`` holds the bool or the names.
        """
        names = [agent.name for agent in self.agents]
        if isinstance(zero_z, (bool, np.bool_)):
            self.zero_z: bool | tuple[str, ...] = bool(zero_z)
            self._zeroed = tuple(bool(zero_z) for _ in names)
            return
        if isinstance(zero_z, str) or not isinstance(zero_z, Sequence) or not all(isinstance(n, str) for n in zero_z):
            raise ValueError(
                f"HierarchicalSkillEnv: zero_z must be True, False or a list of agent names of {names}, got {zero_z!r}"
            )
        unknown = sorted(set(zero_z) - set(names))
        if unknown:
            raise ValueError(f"HierarchicalSkillEnv: zero_z names unknown agent(s) {unknown}; the env's agents are {names}")
        self.zero_z = tuple(zero_z)
        self._zeroed = tuple(name in zero_z for name in names)

    def _check_primitives(self) -> None:
        reference = self.skills[0][0].latent_dim
        agent_names = {agent.name for agent in self.agents}
        for agent, agent_skills, names in zip(self.agents, self.skills, self.skill_names, strict=True):
            for k, (primitive, name) in enumerate(zip(agent_skills, names, strict=True)):
                where = f"Agent {agent.name!r}, skill {k} ({name})"
                if self.behavior and primitive.latent_dim == 0:
                    raise ValueError(
                        f"{where}: the primitive was trained without a behavior embedding z (latent_dim 0); "
                        "Modular-SBD (behavior=True) needs primitives that take z. Use behavior=False (Modular)"
                    )
                trained_for = primitive.metadata.get("agent")
                if trained_for in agent_names and trained_for != agent.name and not self.allow_other_agents:
                    raise ValueError(
                        f"{where}: the primitive was trained for agent {trained_for!r}; pass allow_other_agents=True "
                        "to let it act for another agent"
                    )
                for what, expected, actual in (
                    ("observation", (agent.obs_dim,), primitive.observation_space.shape),
                    ("action", (agent.action_dim,), primitive.action_space.shape),
                ):
                    if tuple(actual) != expected:
                        raise ValueError(
                            f"{where}: the primitive's {what} shape is {tuple(actual)}, the agent's is {expected}"
                        )
                if self.behavior and primitive.latent_dim != reference:
                    raise ValueError(
                        f"{where}: the primitive's behavior embedding has size {primitive.latent_dim}, expected {reference} "
                        f"(that of agent {self.agents[0].name!r}, skill 0): the meta policy gives every agent a z of one size"
                    )

    def _parse(self, action: Any) -> tuple[list[int], np.ndarray | None]:
        n_agents = len(self.agents)
        if self.behavior:
            if not isinstance(action, Mapping) or not {"skill", "z"} <= set(action):
                raise ValueError(f"The meta action is a dict of 'skill' and 'z' (behavior=True), got {action!r}")
            skills = _skill_indices(action["skill"], self.skill_counts)
            latents = np.asarray(action["z"], dtype=np.float32)
            if latents.size != n_agents * self.latent_dim:
                raise ValueError(
                    f"The meta action's z has shape {latents.shape}, expected ({n_agents}, {self.latent_dim}): one z of "
                    f"{self.latent_dim} per agent"
                )
            latents = latents.reshape(n_agents, self.latent_dim)
            if not np.isfinite(latents).all():
                raise ValueError(f"The behavior embeddings z of the meta action hold NaN or infinite values: {latents}")
            if self._clip_z:
                latents = np.minimum(np.maximum(latents, -self.latent_bound), self.latent_bound)
        else:
            skills, latents = _skill_indices(action, self.skill_counts), None
        return skills, latents

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        return self._meta_obs(obs), info

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("Call reset() before step()")
        skills, latents = self._parse(action)
        primitives = [agent_skills[skill] for agent_skills, skill in zip(self.skills, skills, strict=True)]
        if latents is None:
            zs = [np.zeros(primitive.latent_dim, dtype=np.float32) for primitive in primitives]
        else:
            zs = [np.zeros_like(z) if zeroed else z for z, zeroed in zip(latents, self._zeroed, strict=True)]
        chosen = [
            (agent.obs_indices, agent.action_indices, primitive.act, z)
            for agent, primitive, z in zip(self.agents, primitives, zs, strict=True)
        ]
        total = 0.0
        terminated = truncated = False
        info: dict[str, Any] = {}
        obs = self._obs
        env_steps = 0
        while env_steps < self.skill_interval and not (terminated or truncated):
            joint = self._action.copy()
            for obs_indices, action_indices, act, z in chosen:
                joint[action_indices] = act(obs[obs_indices], z)
            obs, reward, terminated, truncated, info = self.env.step(joint)
            if not (np.isfinite(obs).all() and math.isfinite(float(reward))):
                raise ValueError(f"The environment returned a NaN or infinite observation or reward (reward {reward})")
            total += float(reward)
            env_steps += 1
        self._obs = obs
        info = dict(info)
        if self.timeout_as_terminal and truncated and not terminated:
            terminated, truncated = True, False
            if "TimeLimit.truncated" in info:  # RL Zoo's patch of TimeLimit adds it; it would read as a truncation
                info["TimeLimit.truncated"] = False
        info["skills"] = np.array(skills)
        info["skill_names"] = tuple(names[skill] for names, skill in zip(self.skill_names, skills, strict=True))
        if latents is not None:
            info["z"] = latents  # what the meta policy chose, also under zero_z
        info["env_steps"] = env_steps
        return self._meta_obs(obs), total, terminated, truncated, info


def _skill_indices(skill: Any, counts: tuple[int, ...]) -> list[int]:
    """
    Skill indices as ints, one per agent; NaN, infinite or fractional entries are refused rather than truncated, and
    entries outside the skill counts before they are cast (1e20 would become -9223372036854775808).
    """
    values = np.asarray(skill)
    if values.size != len(counts):
        raise ValueError(f"The meta action holds {values.size} skill indices, expected {len(counts)} (one per agent)")
    values = values.reshape(len(counts))
    if values.dtype.kind not in "iu" and (
        values.dtype.kind != "f" or not np.isfinite(values).all() or (values != np.round(values)).any()
    ):
        raise ValueError(f"Skill indices must be integers, got {values.tolist()}")
    # plain Python on a few entries: cheaper than numpy, and this runs at every meta step
    listed = values.tolist()
    if not all(0 <= skill < count for skill, count in zip(listed, counts, strict=True)):
        raise ValueError(f"Skill indices {listed} outside the skill counts {list(counts)}")
    return [int(skill) for skill in listed]


class FlatHybridAction(gym.ActionWrapper):
    """
    Presents the ``Dict(skill, z)`` action space of :class:`HierarchicalSkillEnv` (``behavior=True``) to stock
    Stable-Baselines3 as a flat :class:`~sb3_sbd.common.latent_space.HybridBox`: the skill index of each agent
    (a float, rounded and clipped here; NaN or infinite entries are refused), then each agent's behavior embedding.
    Use it with :class:`~sb3_sbd.composition.meta_policy.MetaPolicy`, whose distribution is categorical on the skill
    entries and Gaussian on the rest (Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill Behavior
    Diversification", ICLR 2020).

    :param env: an env with a ``Dict(skill=MultiDiscrete, z=Box(n_agents, latent_dim))`` action space
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.action_space
        if not (
            isinstance(space, spaces.Dict)
            and isinstance(space.spaces.get("skill"), spaces.MultiDiscrete)
            and isinstance(space.spaces.get("z"), spaces.Box)
        ):
            raise ValueError(
                f"FlatHybridAction flattens a Dict(skill=MultiDiscrete, z=Box) action space, got {space}. "
                "A HierarchicalSkillEnv with behavior=False already has a MultiDiscrete action space that PPO takes as is."
            )
        skill_space, z_space = space["skill"], space["z"]
        assert isinstance(skill_space, spaces.MultiDiscrete) and isinstance(z_space, spaces.Box)
        if z_space.shape != (len(skill_space.nvec), z_space.shape[-1]):
            raise ValueError(f"z must have shape (n_agents, latent_dim) = ({len(skill_space.nvec)}, d), got {z_space.shape}")
        self.action_space = HybridBox(skill_space.nvec.tolist(), z_space.shape[-1], latent_bound=float(np.max(z_space.high)))

    def action(self, action: np.ndarray) -> dict[str, np.ndarray]:
        assert isinstance(self.action_space, HybridBox)
        if not np.isfinite(action).all():  # rounding and clipping would turn a NaN skill into skill 0
            raise ValueError(f"The flat meta action holds NaN or infinite values: {np.asarray(action).tolist()}")
        skills, latents = self.action_space.split(action)
        return {"skill": skills, "z": latents}
