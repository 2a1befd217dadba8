"""
Two-level training for the RL-SBD and MARL-SBD baselines: a PPO meta policy that outputs behavior embeddings
every T_low steps (:class:`MetaController`), and latent-conditioned SAC (SACSBD) that acts on them, trained together
by :class:`JointSBD`, whose ``collect_rollouts`` runs both levels.

Two private members of SB3's ``PPO`` are used, for want of a public path: ``_setup_model()``, which builds a PPO
without an env from its spaces as SB3's own ``load`` does, and ``_current_progress_remaining``, which ``PPO.train``
reads its learning-rate and clip-range schedules from and which only ``learn`` sets otherwise.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, RolloutReturn, TrainFreq
from stable_baselines3.common.utils import obs_as_tensor, should_collect_more_steps
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn
from torch import nn

from sb3_sbd.common.checks import DEFAULT_SKILL_INTERVAL, check_skill_interval
from sb3_sbd.common.latent_env import check_finite, check_step
from sb3_sbd.common.latent_space import append_latent, append_latent_to_terminals
from sb3_sbd.composition.meta_policy import META_NET_ARCH
from sb3_sbd.joint_sbd.policies import MARLSBDPolicy
from sb3_sbd.sac_sbd.policies import SACSBDPolicy
from sb3_sbd.sac_sbd.sac_sbd import SACSBD


class _MetaLogger(Logger):
    """Forwards the meta policy's ``train/*`` records to the main logger as ``meta/*``, so they do not overwrite SAC's."""

    def __init__(self, target: Logger) -> None:
        super().__init__(folder=None, output_formats=[])
        self.target = target

    def record(self, key: str, value: Any, exclude: str | tuple[str, ...] | None = None) -> None:
        self.target.record("meta/" + key.split("/", 1)[-1], value, exclude)


class MetaController:
    """
    The meta level of two-level training: a PPO model without an env of its own, which chooses the behavior
    embedding z at every episode start and every ``skill_interval`` (T_low) env steps, and is trained as PPO's
    ``learn`` would train it. The algorithm calls :meth:`start` after the env resets and :meth:`step` after every
    env step. A meta step (its observation, its unclipped action, value and log-probability, and the sum of the env
    rewards over its interval, bootstrapped with gamma V(s_T) at a time limit) ends after T_low env steps or with
    the episode, and goes to PPO's rollout buffer; when the buffer is full, PPO computes GAE and runs its ``train``.
    The z the low level receives is the action clipped to the action space; a NaN or infinite z is refused.

    :param meta: a PPO model whose observation space is the env's and whose action space is the z Box
    :param skill_interval: T_low, env steps per meta step
    """

    def __init__(self, meta: PPO, skill_interval: int) -> None:
        if not isinstance(meta.action_space, spaces.Box):
            raise ValueError(f"The meta policy outputs z in a Box, got {meta.action_space}")
        self.meta = meta
        self.skill_interval = skill_interval
        self.z_space = meta.action_space
        #: the z of the current meta step, one row (a new array at every choice: the old one stays as it was)
        self.latents = np.zeros((1, self.z_space.shape[0]), dtype=np.float32)
        self._pending: tuple[np.ndarray, np.ndarray, th.Tensor, th.Tensor, np.ndarray] | None = None
        self._reward = np.zeros(1, dtype=np.float32)
        self._steps = 0

    def start(self, obs: np.ndarray) -> np.ndarray:
        """
        Choose the z of the episode that starts with ``obs`` (after a reset) and return it.

        :param obs: the env observation, shape (1, obs_dim)
        """
        self._choose(obs, np.ones(1, dtype=bool))
        return self.latents

    def step(
        self, obs: np.ndarray, rewards: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]], progress_remaining: float
    ) -> bool:
        """
        Count an env step; where it ends the meta step, record that step, train PPO if its rollout is full, and
        choose the next z (for the observation ``obs``, the first of the next episode where the episode ended).

        :param obs: the env observations the step returned (without z)
        :param rewards: its rewards
        :param dones: whether the episode ended
        :param infos: its infos (``terminal_observation`` without z, ``TimeLimit.truncated``)
        :param progress_remaining: the algorithm's remaining progress, from 1 to 0 (PPO's schedules read it)
        :return: whether a new z was chosen
        """
        self._reward += rewards
        self._steps += 1
        if not (dones[0] or self._steps >= self.skill_interval):
            return False
        self._record(obs, dones, infos)
        if self.meta.rollout_buffer.full:
            self._train(obs, dones, progress_remaining)
        self._choose(obs, dones)
        return True

    def _choose(self, obs: np.ndarray, episode_start: np.ndarray) -> None:
        # only where PPO's train (or a new policy) left it in training mode: setting it walks every module, which cost
        # about a quarter of this call at every meta step
        if self.meta.policy.training:
            self.meta.policy.set_training_mode(False)
        with th.no_grad():
            try:
                actions, values, log_probs = self.meta.policy(obs_as_tensor(obs, self.meta.device))
            except ValueError as error:  # torch refuses a Gaussian whose mean or std is NaN
                if all(th.isfinite(p).all() for p in self.meta.policy.parameters()):
                    raise
                raise ValueError(self._bad_z("its parameters hold NaN or infinite values")) from error
        actions = actions.cpu().numpy()
        if not np.isfinite(actions).all():
            raise ValueError(self._bad_z(f"it sampled z = {actions[0].tolist()}"))
        self.latents = np.clip(actions, self.z_space.low, self.z_space.high).astype(np.float32)
        self._pending = (np.array(obs), actions, values, log_probs, np.array(episode_start, dtype=bool))
        self._reward[:] = 0.0
        self._steps = 0

    def _bad_z(self, problem: str) -> str:
        return (
            f"The meta policy cannot give a finite behavior embedding z at meta step {self.meta.num_timesteps}: "
            f"{problem} (its training has diverged; a lower meta learning rate or max_grad_norm may help)"
        )

    def _record(self, obs: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
        assert self._pending is not None
        meta_obs, actions, values, log_probs, episode_start = self._pending
        reward = self._reward.copy()
        terminal = infos[0].get("terminal_observation")
        if dones[0] and infos[0].get("TimeLimit.truncated", False) and terminal is not None:
            with th.no_grad():
                terminal_value = self.meta.policy.predict_values(obs_as_tensor(terminal[None], self.meta.device))
            reward[0] += self.meta.gamma * terminal_value.item()
        self.meta.rollout_buffer.add(meta_obs, actions, reward, episode_start, values, log_probs)
        self.meta.num_timesteps += 1

    def _train(self, obs: np.ndarray, dones: np.ndarray, progress_remaining: float) -> None:
        buffer = self.meta.rollout_buffer
        with th.no_grad():
            last_values = self.meta.policy.predict_values(obs_as_tensor(obs, self.meta.device))
        buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)
        self.meta._current_progress_remaining = progress_remaining  # private: see the module docstring
        self.meta.train()
        buffer.reset()


class JointSBD(SACSBD):
    """
    The RL-SBD and MARL-SBD baselines of Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill
    Behavior Diversification", ICLR 2020: a PPO meta policy sees the composite task's observation and outputs a
    behavior embedding every ``skill_interval`` (T_low) env steps; a latent-conditioned SAC policy (SACSBD, with its
    discriminator and diversity bonus) acts on the observation with that embedding appended. Both are trained
    jointly, in one env, by ``collect_rollouts``:

    - SAC stores every env step in its replay buffer (reward: env reward + diversity bonus) and trains as SB3's
      SAC does (``train_freq=(1, "episode")`` and ``gradient_steps=50``: after every episode, the paper's schedule);
      the discriminator trains with it (SACSBD);
    - the meta level (:class:`MetaController`, ``meta_controller``) collects one meta step per interval (reward:
      the env rewards of the interval) and trains PPO with its own ``train`` every ``n_steps`` meta steps (set
      ``n_steps`` to an episode's meta steps: after every episode).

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
    meta_controller: MetaController

    def __init__(
        self,
        policy: str | type[SACSBDPolicy],
        env: GymEnv | str,
        skill_interval: int = DEFAULT_SKILL_INTERVAL,
        latent_bound: float = 3.0,
        meta_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        check_skill_interval(skill_interval)
        self.skill_interval = int(skill_interval)
        self.latent_bound = float(latent_bound)
        self.meta_kwargs = dict(meta_kwargs or {})
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        if self.latent_dim == 0:
            raise ValueError("JointSBD's meta policy outputs the behavior embedding z, so latent_dim must be >= 1, got 0")
        self.meta = self._make_meta()
        self.meta_controller = MetaController(self.meta, self.skill_interval)
        super()._setup_model()

    def _make_meta(self) -> PPO:
        kwargs = dict(self.meta_kwargs)
        policy = kwargs.pop("policy", "MlpPolicy")
        policy_kwargs = {"net_arch": dict(META_NET_ARCH), "activation_fn": nn.ReLU, **kwargs.pop("policy_kwargs", {})}
        kwargs.update(policy_kwargs=policy_kwargs, seed=self.seed, device=self.device, _init_setup_model=False)
        meta = PPO(policy, None, **kwargs)  # type: ignore[arg-type]
        # The meta level has no env of its own (the controller drives it): give it its spaces as SB3's load() does.
        meta.observation_space = self.observation_space
        meta.action_space = spaces.Box(-self.latent_bound, self.latent_bound, (self.latent_dim,), dtype=np.float32)
        meta.n_envs = 1
        meta._setup_model()  # private: see the module docstring
        return meta

    def _latent_env(self, env: VecEnv) -> VecEnv:
        """The env as it is: ``collect_rollouts`` appends the meta policy's z. One env (both levels step together)."""
        if env.num_envs != 1:
            raise ValueError(f"Joint two-level training runs one env (the meta level steps in lockstep), got {env.num_envs}")
        return env

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        env_reset = reset_num_timesteps or self._last_obs is None  # SB3 then resets the env
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        if env_reset:
            obs = self._last_obs
            assert isinstance(obs, np.ndarray)
            check_finite(obs, "observation", "reset()")
            self._last_obs = append_latent(obs, self.meta_controller.start(obs))
        self.meta.set_logger(_MetaLogger(self.logger))
        return result

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        train_freq: TrainFreq,
        replay_buffer: ReplayBuffer,
        action_noise: ActionNoise | None = None,
        learning_starts: int = 0,
        log_interval: int | None = None,
    ) -> RolloutReturn:
        """
        SB3's off-policy rollout (``OffPolicyAlgorithm.collect_rollouts``, one env) with the meta level in it: each
        env step goes to :meth:`_step_both_levels`, which returns the observations with z, before the callbacks,
        the replay buffer and SAC's schedule see it.
        """
        self.update_observation_statistics()  # as SACSBD, before the rollout
        self.policy.set_training_mode(False)
        num_collected_steps, num_collected_episodes = 0, 0
        if self.use_sde:
            self.actor.reset_noise(env.num_envs)
        callback.on_rollout_start()
        continue_training = True
        while should_collect_more_steps(train_freq, num_collected_steps, num_collected_episodes):
            if self.use_sde and self.sde_sample_freq > 0 and num_collected_steps % self.sde_sample_freq == 0:
                self.actor.reset_noise(env.num_envs)
            actions, buffer_actions = self._sample_action(learning_starts, action_noise, env.num_envs)
            new_obs, rewards, dones, infos = self._step_both_levels(env, actions)
            self.num_timesteps += env.num_envs
            num_collected_steps += 1
            callback.update_locals(locals())
            if not callback.on_step():
                return RolloutReturn(num_collected_steps * env.num_envs, num_collected_episodes, continue_training=False)
            self._update_info_buffer(infos, dones)
            self._store_transition(replay_buffer, buffer_actions, new_obs, rewards, dones, infos)  # type: ignore[arg-type]
            self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
            self._on_step()
            if dones[0]:
                num_collected_episodes += 1
                self._episode_num += 1
                if action_noise is not None:
                    action_noise.reset()
                if log_interval is not None and self._episode_num % log_interval == 0:
                    self.dump_logs()
        callback.on_rollout_end()
        return RolloutReturn(num_collected_steps * env.num_envs, num_collected_episodes, continue_training)

    def _step_both_levels(self, env: VecEnv, actions: np.ndarray) -> VecEnvStepReturn:
        """
        One env step, then the meta level's (which may end the meta step, train PPO and choose the next z); the
        observations come back with the z they will be acted on with, ``terminal_observation`` with the z of the
        episode it ended, as ``LatentVecEnv`` returns them.
        """
        obs, rewards, dones, infos = env.step(actions)
        check_step(obs, rewards, dones, infos)  # type: ignore[arg-type]
        played = self.meta_controller.latents
        self.meta_controller.step(obs, rewards, dones, infos, self._current_progress_remaining)  # type: ignore[arg-type]
        append_latent_to_terminals(infos, dones, played)
        return append_latent(obs, self.meta_controller.latents), rewards, dones, infos  # type: ignore[arg-type]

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
        actions, _ = self.policy.predict(append_latent(batch, current[:, :-1]), deterministic=deterministic)
        current[:, -1] += 1
        if obs.ndim == 1:
            return actions[0], current[0]
        return actions, current

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "meta", "meta_controller"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "meta.policy", "meta.policy.optimizer"], variables


__all__ = ["JointSBD", "MetaController"]
