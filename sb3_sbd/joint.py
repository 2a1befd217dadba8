"""
Joint two-level training for the RL-SBD and MARL-SBD baselines: a PPO meta policy that outputs behavior embeddings
every T_low steps, and latent-conditioned SAC (SACSBD) that acts on them, trained together.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn
from torch import nn

from sb3_sbd.policies.marl_policy import MARLSBDPolicy
from sb3_sbd.policies.meta_policy import META_NET_ARCH
from sb3_sbd.policies.sac_policy import SACSBDPolicy
from sb3_sbd.sac_sbd import SACSBD
from sb3_sbd.wrappers.latent import latent_observation_space


class _MetaLogger(Logger):
    """Forwards the meta policy's ``train/*`` records to the main logger as ``meta/*``, so they do not overwrite SAC's."""

    def __init__(self, target: Logger) -> None:
        super().__init__(folder=None, output_formats=[])
        self.target = target

    def record(self, key: str, value: Any, exclude: str | tuple[str, ...] | None = None) -> None:
        self.target.record("meta/" + key.split("/", 1)[-1], value, exclude)


class MetaLatentVecEnv(VecEnvWrapper):
    """
    Appends to every observation the behavior embedding z that a PPO meta policy chooses every ``skill_interval``
    (T_low) env steps, and runs the meta level of PPO as ``collect_rollouts`` would: each meta step (its
    observation, its unclipped action, value and log-probability, and the sum of the env rewards over its
    interval, bootstrapped at a time limit) goes to the meta model's rollout buffer, and when the buffer is full the
    meta model is trained with PPO's own ``train``. An episode that ends inside an interval ends the meta step.
    When an env auto-resets, its ``terminal_observation`` carries the finished episode's z.

    :param venv: the composite task's VecEnv (one env)
    :param meta: a PPO model whose observation space is the env's and whose action space is the z Box
    :param skill_interval: T_low, env steps per meta step
    """

    def __init__(self, venv: VecEnv, meta: PPO, skill_interval: int) -> None:
        if venv.num_envs != 1:
            raise ValueError(f"Joint two-level training runs one env (the meta level steps in lockstep), got {venv.num_envs}")
        z_space = meta.action_space
        assert isinstance(z_space, spaces.Box)
        super().__init__(venv, observation_space=latent_observation_space(venv.observation_space, z_space.shape[0]))
        self.meta = meta
        self.skill_interval = skill_interval
        self.latents = np.zeros((1, z_space.shape[0]), dtype=np.float32)
        self._pending: tuple[np.ndarray, np.ndarray, th.Tensor, th.Tensor, np.ndarray] | None = None
        self._meta_reward = np.zeros(1, dtype=np.float32)
        self._steps = 0

    def _decide(self, obs: np.ndarray, episode_start: np.ndarray) -> None:
        self.meta.policy.set_training_mode(False)
        with th.no_grad():
            actions, values, log_probs = self.meta.policy(obs_as_tensor(obs, self.meta.device))
        actions = actions.cpu().numpy()
        z_space = self.meta.action_space
        self.latents = np.clip(actions, z_space.low, z_space.high).astype(np.float32)  # type: ignore[attr-defined]
        self._pending = (np.array(obs), actions, values, log_probs, np.array(episode_start, dtype=bool))
        self._meta_reward[:] = 0.0
        self._steps = 0

    def _with_latents(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([obs.astype(np.float32, copy=False), self.latents], axis=-1)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._decide(obs, np.ones(1, dtype=bool))  # type: ignore[arg-type]
        return self._with_latents(obs)  # type: ignore[arg-type]

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._meta_reward += rewards
        self._steps += 1
        if dones[0] or self._steps >= self.skill_interval:
            self._end_meta_step(obs, dones, infos)  # type: ignore[arg-type]
            terminal = infos[0].get("terminal_observation")
            if dones[0] and terminal is not None:
                infos[0]["terminal_observation"] = np.concatenate([terminal.astype(np.float32), self.latents[0]])
            self._decide(obs, dones)  # type: ignore[arg-type]
        return self._with_latents(obs), rewards, dones, infos  # type: ignore[arg-type]

    def _end_meta_step(self, obs: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
        assert self._pending is not None
        meta_obs, actions, values, log_probs, episode_start = self._pending
        reward = self._meta_reward.copy()
        terminal = infos[0].get("terminal_observation")
        if dones[0] and infos[0].get("TimeLimit.truncated", False) and terminal is not None:
            with th.no_grad():
                terminal_value = self.meta.policy.predict_values(obs_as_tensor(terminal[None], self.meta.device))
            reward[0] += self.meta.gamma * terminal_value.item()
        buffer = self.meta.rollout_buffer
        buffer.add(meta_obs, actions, reward, episode_start, values, log_probs)
        self.meta.num_timesteps += 1
        if buffer.full:
            with th.no_grad():
                last_values = self.meta.policy.predict_values(obs_as_tensor(obs, self.meta.device))
            buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)
            self.meta.train()
            buffer.reset()


class JointSBD(SACSBD):
    """
    The RL-SBD and MARL-SBD baselines of Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill
    Behavior Diversification", ICLR 2020: a PPO meta policy sees the composite task's observation and outputs a
    behavior embedding every ``skill_interval`` (T_low) env steps; a latent-conditioned SAC policy (SACSBD, with its
    discriminator and diversity bonus) acts on the observation with that embedding appended. Both are trained
    jointly, in one env:

    - SAC stores every env step in its replay buffer (reward: env reward + diversity bonus) and trains as SB3's
      SAC does (``train_freq=(1, "episode")`` and ``gradient_steps=50``: after every episode, the paper's schedule);
      the discriminator trains with it (SACSBD);
    - PPO collects one meta step per interval (reward: the env rewards of the interval) and trains with its own
      ``train`` every ``n_steps`` meta steps (set ``n_steps`` to an episode's meta steps: after every episode).

    RL-SBD: ``policy="MlpPolicy"`` (one actor on everything), ``latent_dim`` = N_z, one z for the system.
    MARL-SBD: ``policy=MARLSBDPolicy`` (one actor per agent, a centralised critic, a discriminator per agent),
    ``latent_dim`` = n_agents x N_z, one z per agent (agent by agent, in the layout's order).

    ``predict`` runs both levels: the meta policy picks z (its mean when ``deterministic``) at an episode start and
    every T_low calls, and the state it returns, ``[z, steps since z was chosen]``, goes back in as ``state``.
    The num_timesteps of the algorithm count env steps; those of ``meta`` count meta steps.

    :param policy: the low-level policy (``"MlpPolicy"``, ``"MARLSBDPolicy"`` or a ``SACSBDPolicy`` subclass)
    :param env: the composite task env (one env, flat Box observation and action)
    :param skill_interval: T_low, env steps per meta step (the paper: 1 for Jaco, 5 for Ant)
    :param latent_bound: bound of every entry of the z the meta policy outputs (3 = three prior standard deviations)
    :param meta_kwargs: arguments of the meta ``PPO`` (``n_steps``, ``batch_size``, ``n_epochs``, ``learning_rate``,
        ``clip_range``, ``gae_lambda``, ``vf_coef``, ``policy``, ``policy_kwargs``, ...); its policy defaults to an
        MLP of 3 x 64 ReLU for actor and critic with a diagonal Gaussian over z, as the paper's meta policy
    :param kwargs: every argument of ``SACSBD`` (latent_dim, diversity_coef, learning_rate, buffer_size, ...)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {**SACSBD.policy_aliases, "MARLSBDPolicy": MARLSBDPolicy}
    meta: PPO

    def __init__(
        self,
        policy: str | type[SACSBDPolicy],
        env: GymEnv | str,
        skill_interval: int = 1,
        latent_bound: float = 3.0,
        meta_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        if not isinstance(skill_interval, (int, np.integer)) or skill_interval < 1:
            raise ValueError(f"skill_interval must be a positive integer, got {skill_interval!r}")
        self.skill_interval = int(skill_interval)
        self.latent_bound = float(latent_bound)
        self.meta_kwargs = dict(meta_kwargs or {})
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        self.meta = self._make_meta()
        super()._setup_model()

    def _make_meta(self) -> PPO:
        kwargs = dict(self.meta_kwargs)
        policy = kwargs.pop("policy", "MlpPolicy")
        policy_kwargs = {"net_arch": dict(META_NET_ARCH), "activation_fn": nn.ReLU, **kwargs.pop("policy_kwargs", {})}
        kwargs.update(policy_kwargs=policy_kwargs, seed=self.seed, device=self.device, _init_setup_model=False)
        meta = PPO(policy, None, **kwargs)  # type: ignore[arg-type]
        # The meta level has no env of its own (MetaLatentVecEnv drives it): give it its spaces as SB3's load() does.
        meta.observation_space = self.observation_space
        meta.action_space = spaces.Box(-self.latent_bound, self.latent_bound, (self.latent_dim,), dtype=np.float32)
        meta.n_envs = 1
        meta._setup_model()
        return meta

    _latent_wrapper = MetaLatentVecEnv

    def _latent_env(self, env: VecEnv) -> VecEnv:
        """z comes from the meta policy, every ``skill_interval`` steps."""
        return MetaLatentVecEnv(env, self.meta, self.skill_interval)

    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        result = super()._setup_learn(*args, **kwargs)
        self.meta.set_logger(_MetaLogger(self.logger))
        return result

    def _update_current_progress_remaining(self, num_timesteps: int, total_timesteps: int) -> None:
        super()._update_current_progress_remaining(num_timesteps, total_timesteps)
        self.meta._current_progress_remaining = self._current_progress_remaining

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """
        Action of both levels for an env observation (single or batched).

        :param observation: the env observation (an observation with z appended is passed to SACSBD's ``predict``)
        :param state: ``[z, steps since z was chosen]`` per env, as returned by the previous call; None at the start
        :param episode_start: which envs start an episode (the meta policy picks their z anew)
        :param deterministic: mean z and mean action
        :return: the action and the new state
        """
        obs = np.asarray(observation, dtype=np.float32)
        obs_dim = self.observation_space.shape[0]  # type: ignore[index]
        if obs.shape[-1:] != (obs_dim,) or obs.ndim not in (1, 2):
            return super().predict(observation, state, episode_start, deterministic)
        batch = obs.reshape(-1, obs_dim)
        n = batch.shape[0]
        if state is None:
            current = np.zeros((n, self.latent_dim + 1), dtype=np.float32)
            current[:, -1] = self.skill_interval
        else:
            current = np.array(state, dtype=np.float32).reshape(n, self.latent_dim + 1)
        if episode_start is not None:
            current[np.asarray(episode_start, dtype=bool).reshape(-1), -1] = self.skill_interval
        decide = current[:, -1] >= self.skill_interval
        if decide.any():
            latents, _ = self.meta.predict(batch[decide], deterministic=deterministic)
            current[decide, :-1] = latents
            current[decide, -1] = 0
        actions, _ = self.policy.predict(np.concatenate([batch, current[:, :-1]], axis=1), deterministic=deterministic)
        current[:, -1] += 1
        if obs.ndim == 1:
            return actions[0], current[0]
        return actions, current

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "meta"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "meta.policy", "meta.policy.optimizer"], variables


__all__ = ["JointSBD", "MetaLatentVecEnv"]
