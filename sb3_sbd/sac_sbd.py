"""SAC with skill behavior diversification (SAC-SBD)."""

from __future__ import annotations

import pathlib
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from sb3_sbd.buffers import LatentReplayBuffer
from sb3_sbd.latent_space import check_conditionable, latent_observation_space
from sb3_sbd.policies.discriminator import Discriminator, bonus_from_log_q
from sb3_sbd.policies.sac_policy import SACSBDPolicy
from sb3_sbd.save_util import read_sacsbd_metadata
from sb3_sbd.wrappers.diversity import DiversityReward, diversity_bonus
from sb3_sbd.wrappers.latent import LatentVecEnv

SelfSACSBD = TypeVar("SelfSACSBD", bound="SACSBD")
BonusMode = Literal["collection", "relabel"]


class SACSBD(SAC):
    """
    Soft Actor-Critic with skill behavior diversification, from Lee, Yang, Lim, "Learning to Coordinate
    Manipulation Skills via Skill Behavior Diversification", ICLR 2020 (https://openreview.net/forum?id=ryxB2lBtvH).

    A behavior embedding z ~ N(0, I) is drawn per env at every episode start and appended to the observation that
    actor and critics read (``LatentVecEnv``). A discriminator q_phi(z | s) learns on replay batches to recover z
    from the observation, and the reward gets the diversity bonus ``diversity_coef * (log q_phi(z | s') - log p(z))``
    so that different z give distinguishable variants of the skill. ``diversity_coef=0`` is plain
    latent-conditioned SAC (the primitives of the paper's Modular baseline).

    Two ways to give the bonus (``bonus_mode``):

    - ``"collection"`` (default, as the paper's reference implementation): the ``DiversityReward`` wrapper adds the
      bonus of the discriminator of the moment when the step is taken; the replay buffer stores the sum.
    - ``"relabel"`` (as DIAYN): the buffer stores the environment reward and the bonus is recomputed with the
      current discriminator every time a batch is sampled (``LatentReplayBuffer``).

    ``model.observation_space`` is the environment's; the replay buffer and the networks hold observations with z
    appended. ``predict`` treats z as a recurrent state (see :meth:`predict`).

    :param policy: the policy model (``"MlpPolicy"`` or a subclass of ``SACSBDPolicy``)
    :param env: the environment (flat Box observations, Box actions)
    :param latent_dim: size of the behavior embedding z (the paper: 5)
    :param diversity_coef: lambda_2, the weight of the diversity bonus (the paper: 0.01 for pick, 0.1 elsewhere)
    :param bonus_mode: ``"collection"`` or ``"relabel"``, see above
    :param discriminator_gradient_steps: discriminator updates per SAC gradient step, each on its own batch;
        a fraction trains it less often (0.2: 10 updates per 50 SAC steps), which cuts SACSBD's overhead over SAC
    :param kwargs: every other argument of SB3's ``SAC`` (learning_rate, buffer_size, batch_size, train_freq, ...)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": SACSBDPolicy}
    policy: SACSBDPolicy
    discriminator: Discriminator
    replay_buffer: ReplayBuffer | None

    def __init__(
        self,
        policy: str | type[SACSBDPolicy],
        env: GymEnv | str,
        latent_dim: int = 5,
        diversity_coef: float = 0.1,
        bonus_mode: BonusMode = "collection",
        discriminator_gradient_steps: float = 1.0,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 100_000,
        batch_size: int = 256,
        policy_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        if not isinstance(latent_dim, (int, np.integer)) or isinstance(latent_dim, bool) or latent_dim < 1:
            raise ValueError(f"latent_dim must be a positive integer, got {latent_dim!r}")
        if bonus_mode not in ("collection", "relabel"):
            raise ValueError(f"bonus_mode must be 'collection' or 'relabel', got {bonus_mode!r}")
        if not isinstance(diversity_coef, (int, float, np.number)) or isinstance(diversity_coef, bool):
            raise ValueError(f"diversity_coef must be a number, got {type(diversity_coef).__name__} {diversity_coef!r}")
        if not np.isfinite(diversity_coef) or diversity_coef < 0:
            raise ValueError(f"diversity_coef must be a finite number >= 0, got {diversity_coef!r}")
        if not discriminator_gradient_steps > 0:
            raise ValueError(f"discriminator_gradient_steps must be > 0, got {discriminator_gradient_steps!r}")
        if kwargs.get("n_steps", 1) != 1:
            raise ValueError("SACSBD does not support n-step returns (n_steps must be 1)")
        if hasattr(env, "observation_space"):
            check_conditionable(env.observation_space)  # before SB3 suggests a policy SACSBD does not have
        self.latent_dim = int(latent_dim)
        self.diversity_coef = float(diversity_coef)
        self.bonus_mode = bonus_mode
        self.discriminator_gradient_steps = discriminator_gradient_steps
        policy_kwargs = dict(policy_kwargs or {})
        if policy_kwargs.setdefault("latent_dim", self.latent_dim) != self.latent_dim:
            raise ValueError(
                f"policy_kwargs['latent_dim']={policy_kwargs['latent_dim']} contradicts latent_dim={self.latent_dim}"
            )
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            batch_size=batch_size,
            policy_kwargs=policy_kwargs,
            _init_setup_model=False,
            **kwargs,
        )
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------ setup

    def _setup_model(self) -> None:
        check_conditionable(self.observation_space)
        self.latent_observation_space = latent_observation_space(self.observation_space, self.latent_dim)
        if self.replay_buffer is None:
            self.replay_buffer_class = self.replay_buffer_class or LatentReplayBuffer
            if self.bonus_mode == "relabel" and not issubclass(self.replay_buffer_class, LatentReplayBuffer):
                raise ValueError(
                    f"bonus_mode='relabel' needs a LatentReplayBuffer (sub)class, got {self.replay_buffer_class.__name__}"
                )
            # The buffer holds observations with z, so it is built here rather than by SB3 from observation_space.
            self.replay_buffer = self.replay_buffer_class(
                self.buffer_size,
                self.latent_observation_space,
                self.action_space,
                device=self.device,
                n_envs=self.n_envs,
                optimize_memory_usage=self.optimize_memory_usage,
                **self.replay_buffer_kwargs,
            )
        super()._setup_model()
        self._attach_bonus()
        if self.env is not None:
            self.env = self._wrap_latent(self.env)

    def _create_aliases(self) -> None:
        super()._create_aliases()
        self.discriminator = self.policy.discriminator

    def _attach_bonus(self) -> None:
        if isinstance(self.replay_buffer, LatentReplayBuffer):
            relabel = self.bonus_mode == "relabel" and self.diversity_coef > 0
            self.replay_buffer.bonus_fn = self._bonus if relabel else None

    def _bonus(self, observations: th.Tensor) -> th.Tensor:
        return diversity_bonus(self.discriminator, observations, self.diversity_coef)

    def _wrap_latent(self, env: VecEnv) -> VecEnv:
        """Wrap the training VecEnv: z per episode, and the bonus at collection time in ``"collection"`` mode."""
        if self._vec_normalize_env is not None:
            raise ValueError(
                "SACSBD does not support VecNormalize: the replay buffer must store z with every observation and the "
                "bonus with every reward. Normalise inside the environment instead."
            )
        wrapped = self._latent_env(env)
        if self.bonus_mode == "collection" and self.diversity_coef > 0:
            wrapped = DiversityReward(wrapped, self.discriminator, self.diversity_coef)
        return wrapped

    #: the class of the wrapper :meth:`_latent_env` returns
    _latent_wrapper: ClassVar[type[VecEnvWrapper]] = LatentVecEnv

    def _latent_env(self, env: VecEnv) -> VecEnv:
        """The wrapper that gives every episode its z (here drawn from the prior; JointSBD's meta policy picks it)."""
        return LatentVecEnv(env, self.latent_dim, seed=self.seed)

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """Set a new environment (with the environment's own observation space; z is added here)."""
        super().set_env(env, force_reset=force_reset)
        assert self.env is not None
        self.env = self._wrap_latent(self.env)

    def get_env(self) -> VecEnv | None:
        """
        The training env as it was given, without the wrappers :meth:`_wrap_latent` adds (z, the bonus): it emits
        the env's own observations, which :meth:`predict` takes, and it is what SB3's ``EvalCallback`` compares
        with its eval env, which stays plain since ``predict`` draws z itself.
        """
        env = self.env
        while isinstance(env, VecEnvWrapper):  # SACSBD's own wrappers are the outermost, down to the one adding z
            if isinstance(env, self._latent_wrapper):
                return env.venv
            env = env.venv
        return self.env

    def learn(  # type: ignore[override]
        self: SelfSACSBD,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfSACSBD:
        """SAC's ``learn``; TensorBoard runs are named after the class (``SACSBD_1``, ``JointSBD_1``) by default."""
        return super().learn(
            total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def load_replay_buffer(self, path: Any, truncate_last_traj: bool = True) -> None:
        super().load_replay_buffer(path, truncate_last_traj)
        expected = self.latent_observation_space.shape
        assert self.replay_buffer is not None
        if self.replay_buffer.obs_shape != expected:
            raise ValueError(
                f"Replay buffer holds observations of shape {self.replay_buffer.obs_shape}, this model needs {expected} "
                "(environment observation + z)"
            )
        self._attach_bonus()

    # ------------------------------------------------------------------ training

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        super().train(gradient_steps, batch_size)
        self._train_discriminator(max(1, round(gradient_steps * self.discriminator_gradient_steps)), batch_size)

    def _train_discriminator(self, gradient_steps: int, batch_size: int) -> None:
        assert self.replay_buffer is not None
        self._update_learning_rate(self.discriminator.optimizer)
        losses, bonuses = [], []
        for _ in range(gradient_steps):
            states, z = self.policy.split(self.replay_buffer.sample(batch_size).next_observations)
            log_q = self.discriminator.log_prob(states, z)
            loss = -log_q.mean()
            self.discriminator.optimizer.zero_grad()
            loss.backward()
            self.discriminator.optimizer.step()
            # Logged as tensors and read once at the end: one sync instead of two per step.
            losses.append(loss.detach())
            bonuses.append(bonus_from_log_q(log_q.detach(), z).mean())
        if losses:
            loss_mean = th.stack(losses).mean().item()
            self.logger.record("train/discriminator_loss", loss_mean)
            self.logger.record("train/discriminator_log_likelihood", -loss_mean)
            # the bonus of each batch under the discriminator before that batch's update
            self.logger.record("train/diversity_bonus", self.diversity_coef * th.stack(bonuses).mean().item())

    # ------------------------------------------------------------------ acting

    def sample_latents(self, n: int) -> np.ndarray:
        """Draw ``n`` behavior embeddings from the prior N(0, I)."""
        return np.random.standard_normal((n, self.latent_dim)).astype(np.float32)

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """
        Get the action for an observation, with the behavior embedding z as the recurrent state.

        - ``observation`` of the environment's shape (single or batched): z comes from ``state``; where ``state`` is
          None, and for every env whose ``episode_start`` is True, a new z is drawn from N(0, I) (as a recurrent
          policy resets its hidden state). To keep one z for a whole run, pass ``state=z`` and no ``episode_start``.
        - an observation that already ends with z (as the training env emits it): used as it is.

        :param observation: the input observation
        :param state: z, shape (latent_dim,) for one observation or (n_envs, latent_dim)
        :param episode_start: which envs start an episode (they get a new z)
        :param deterministic: whether to return the mean action
        :return: the action and the z used (pass it back as ``state``)
        """
        obs = np.asarray(observation, dtype=np.float32)
        obs_dim = self.observation_space.shape[0]  # type: ignore[index]
        if obs.shape[-1:] == (obs_dim + self.latent_dim,) and obs.ndim in (1, 2):
            actions, _ = self.policy.predict(obs, deterministic=deterministic)
            return actions, obs[..., obs_dim:]
        if obs.shape[-1:] != (obs_dim,) or obs.ndim not in (1, 2):
            raise ValueError(
                f"Observation of shape {obs.shape} does not fit the observation space of shape ({obs_dim},) "
                f"(or ({obs_dim + self.latent_dim},) with z appended)"
            )
        single = obs.ndim == 1
        batch = obs.reshape(-1, obs_dim)
        n = batch.shape[0]
        if state is None:
            z = self.sample_latents(n)
        else:
            z = np.array(state, dtype=np.float32).reshape(-1)
            if z.size != n * self.latent_dim:
                raise ValueError(f"state (z) must hold {n} x latent_dim={self.latent_dim} values, got shape {np.shape(state)}")
            z = z.reshape(n, self.latent_dim)
            if episode_start is not None:
                restart = np.asarray(episode_start, dtype=bool).reshape(-1)
                if restart.any():
                    z[restart] = self.sample_latents(int(restart.sum()))
        actions, _ = self.policy.predict(np.concatenate([batch, z], axis=1), deterministic=deterministic)
        if single:
            return actions[0], z[0]
        return actions, z

    # ------------------------------------------------------------------ persistence

    @classmethod
    def load(cls: type[SelfSACSBD], path: Any, env: GymEnv | None = None, **kwargs: Any) -> SelfSACSBD:  # type: ignore[override]
        """Load a saved SACSBD model (see SB3's ``load``); a corrupt or foreign file raises ``ValueError``."""
        if isinstance(path, (str, pathlib.Path)):
            read_sacsbd_metadata(path)
        return super().load(path, env=env, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "discriminator", "latent_observation_space"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "discriminator.optimizer"], variables


__all__ = ["SACSBD", "BonusMode"]
