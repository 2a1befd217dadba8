"""SAC with skill behavior diversification (SAC-SBD)."""

from __future__ import annotations

import math
import pathlib
import warnings
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import (
    GymEnv,
    MaybeCallback,
    ReplayBufferSamples,
    RolloutReturn,
    Schedule,
    TrainFreq,
)
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from torch.nn import functional as F

from sb3_sbd.common.checks import MAX_LATENT_DIM, is_integer, is_real
from sb3_sbd.common.latent_env import LatentVecEnv
from sb3_sbd.common.latent_space import (
    append_latent,
    check_conditionable,
    latent_observation_space,
    latent_state,
    split_latent,
)
from sb3_sbd.common.normalizer import EpisodeSums
from sb3_sbd.common.save_util import read_sacsbd_metadata
from sb3_sbd.sac_sbd.buffers import LatentReplayBuffer
from sb3_sbd.sac_sbd.discriminator import Discriminator
from sb3_sbd.sac_sbd.policies import SACSBDPolicy, use_fused_adam
from sb3_sbd.sac_sbd.squashed_gaussian import sample_with_log_prob, supports_fast_sample

SelfSACSBD = TypeVar("SelfSACSBD", bound="SACSBD")
BonusMode = Literal["collection", "relabel"]
BonusOn = Literal["state", "next_state"]
OnDivergence = Literal["raise", "warn"]
#: the share of a batch's critic targets at the clamp above which ``SACSBD`` warns (once) that the clamp pins them
PINNED_TARGET_SHARE = 0.5


class TrainingDivergedError(FloatingPointError):
    """A training loss of SACSBD became NaN or infinite (``on_divergence="raise"``)."""


def check_sbd_arguments(
    latent_dim: Any,
    diversity_coef: Any,
    bonus_mode: Any,
    bonus_on: Any,
    discriminator_gradient_steps: Any,
    discriminator_loss_weight: Any,
    clamp_target_q: Any,
    n_steps: Any = 1,
    on_divergence: Any = "raise",
) -> None:
    """
    Refuse SACSBD arguments it cannot train with, with a message that names the argument. The constructor calls it,
    and so does ``_setup_model`` for values that ``load(path, **kwargs)`` (and ``rl_zoo3 train -i ... -params``) set.

    :raises ValueError: for the first argument out of its range
    """
    if not isinstance(latent_dim, (int, np.integer)) or isinstance(latent_dim, bool) or not 0 <= latent_dim <= MAX_LATENT_DIM:
        raise ValueError(
            f"latent_dim must be an integer in [0, {MAX_LATENT_DIM}] (the paper's is 5; 0: no z), got {latent_dim!r}"
        )
    if bonus_mode not in ("collection", "relabel"):
        raise ValueError(f"bonus_mode must be 'collection' or 'relabel', got {bonus_mode!r}")
    if bonus_on not in ("state", "next_state"):
        raise ValueError(f"bonus_on must be 'state' (s_t, the reference) or 'next_state' (s'), got {bonus_on!r}")
    if not is_real(diversity_coef) or not np.isfinite(diversity_coef) or diversity_coef < 0:
        raise ValueError(f"diversity_coef must be a finite number >= 0, got {diversity_coef!r}")
    if latent_dim == 0 and diversity_coef != 0:
        raise ValueError(
            f"latent_dim 0 is a primitive without a behavior embedding z, so without discriminator and diversity bonus; "
            f"diversity_coef must be 0 with it, got {diversity_coef!r} (SACSBD's default is 0.1: pass diversity_coef=0)"
        )
    if not is_real(discriminator_gradient_steps) or not 0 < discriminator_gradient_steps <= 1:
        raise ValueError(
            "discriminator_gradient_steps must be in (0, 1]: the discriminator trains inside the actor's update, at "
            f"most once per SAC gradient step, got {discriminator_gradient_steps!r}"
        )
    if not is_real(discriminator_loss_weight) or not np.isfinite(discriminator_loss_weight) or discriminator_loss_weight <= 0:
        raise ValueError(f"discriminator_loss_weight must be a finite number > 0, got {discriminator_loss_weight!r}")
    if not isinstance(clamp_target_q, (bool, np.bool_)):
        raise ValueError(f"clamp_target_q must be True or False, got {clamp_target_q!r}")
    if n_steps != 1:
        raise ValueError("SACSBD does not support n-step returns (n_steps must be 1)")
    if on_divergence not in ("raise", "warn"):
        raise ValueError(f"on_divergence must be 'raise' or 'warn', got {on_divergence!r}")


def check_sac_arguments(
    gamma: Any, buffer_size: Any, batch_size: Any, ent_coef: Any, policy_kwargs: Any, clamp_target_q: bool = True
) -> None:
    """
    Refuse the arguments of SB3's SAC that SB3 accepts and then trains on wrongly or fails on late: a discount
    outside [0, 1] (or 1 with the target clamp ``+-1 / (1 - gamma)``), an empty or negative replay buffer (SB3 makes
    it one row), an empty batch, a negative entropy coefficient, layers of no units in ``net_arch`` or
    ``discriminator_arch``. Called with :func:`check_sbd_arguments`.

    :raises ValueError: for the first argument out of its range, naming it
    """
    if not is_real(gamma) or not 0 <= gamma <= 1:
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    if clamp_target_q and gamma == 1:
        raise ValueError("gamma must be < 1 with clamp_target_q=True: the critics' targets are clamped to +-1 / (1 - gamma)")
    for name, value in (("buffer_size", buffer_size), ("batch_size", batch_size)):
        if not is_integer(value) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if isinstance(ent_coef, str):
        if not ent_coef.startswith("auto"):
            raise ValueError(f"ent_coef must be a number >= 0, 'auto' or 'auto_<initial value>', got {ent_coef!r}")
        if "_" in ent_coef:
            try:
                initial = float(ent_coef.split("_", 1)[1])
            except ValueError:
                raise ValueError(f"ent_coef {ent_coef!r}: 'auto_<initial value>' needs a number after auto_") from None
            if not initial > 0:
                raise ValueError("The initial value of ent_coef must be greater than 0")  # SB3's message
    elif not is_real(ent_coef) or not math.isfinite(ent_coef) or ent_coef < 0:
        raise ValueError(f"ent_coef must be a finite number >= 0, 'auto' or 'auto_<initial value>', got {ent_coef!r}")
    kwargs = policy_kwargs or {}
    if not isinstance(kwargs, dict):
        raise ValueError(f"policy_kwargs must be a dict, got {policy_kwargs!r}")
    net_arch = kwargs.get("net_arch")
    if net_arch is not None:
        arches = net_arch.items() if isinstance(net_arch, dict) else [("", net_arch)]
        if isinstance(net_arch, dict) and not set(net_arch) <= {"pi", "qf"}:
            raise ValueError(f"net_arch as a dict holds 'pi' (actor) and 'qf' (critics) layer sizes, got {net_arch!r}")
        for key, layers in arches:
            if not _layer_sizes(layers):
                where = f"net_arch[{key!r}]" if key else "net_arch"
                raise ValueError(f"{where} must be a list of positive layer sizes, got {layers!r}")
    discriminator_arch = kwargs.get("discriminator_arch")
    if discriminator_arch is not None and (not _layer_sizes(discriminator_arch) or not discriminator_arch):
        raise ValueError(
            "discriminator_arch must be a non-empty list of positive layer sizes (the paper's: [64, 64]), got "
            f"{discriminator_arch!r}"
        )


def _layer_sizes(layers: Any) -> bool:
    return isinstance(layers, (list, tuple)) and all(is_integer(n) and n >= 1 for n in layers)


class SACSBD(SAC):
    """
    Soft Actor-Critic with skill behavior diversification, from Lee, Yang, Lim, "Learning to Coordinate
    Manipulation Skills via Skill Behavior Diversification", ICLR 2020 (https://openreview.net/forum?id=ryxB2lBtvH).

    A behavior embedding z ~ N(0, I) is drawn per env at every episode start and appended to the observation that
    actor and critics read (``LatentVecEnv``). A discriminator q_phi(z | s) learns on replay batches to recover z
    from the state, and the reward gets the diversity bonus ``diversity_coef * (log q_phi(z | s_t) - log p(z))``
    so that different z give distinguishable variants of the skill. ``diversity_coef=0`` is plain
    latent-conditioned SAC; ``latent_dim=0`` (with ``diversity_coef=0``) is SAC without z and without discriminator,
    as the reference trains the primitives of the paper's Modular baseline (``--diayn False``).

    Trained as the paper's reference implementation trains it (docs/sac_sbd.md lists each choice):

    - every network reads its input normalised by running statistics of the observation with z, updated from
      finished episodes (``policy_kwargs=dict(normalize_observations=False)`` turns this off); the replay buffer
      keeps raw observations;
    - the discriminator's loss ``-log q_phi(z | s)`` is added, times ``discriminator_loss_weight``, to the actor's
      loss of each SAC gradient step, on the actor's batch, and both take their optimizer step after one backward;
    - target Q values are clamped to ``+-1 / (1 - gamma)`` (``clamp_target_q``);
    - the time limit is a terminal state (``timeout_as_terminal``);
    - the policy acts from the first step (``learning_starts=0``, no uniform-random warm-up).

    Two ways to give the bonus (``bonus_mode``):

    - ``"collection"`` (default, as the reference): each transition gets the bonus of the discriminator that was
      current when the step was taken, stored in the replay buffer with the reward (``LatentReplayBuffer`` computes
      it for a rollout's transitions in one batch before they are first sampled);
    - ``"relabel"`` (as DIAYN): the buffer stores the environment reward and the bonus is recomputed with the
      current discriminator every time a batch is sampled.

    ``model.observation_space`` is the environment's; the replay buffer and the networks hold observations with z
    appended. ``predict`` treats z as a recurrent state (see :meth:`predict`).

    :param policy: the policy model (``"MlpPolicy"`` or a subclass of ``SACSBDPolicy``)
    :param env: the environment (flat Box observations, Box actions)
    :param latent_dim: size of the behavior embedding z (the paper: 5); 0: no z, no discriminator, no bonus (the
        reference's Modular primitives), which needs ``diversity_coef=0`` and makes the discriminator's arguments
        (``bonus_mode``, ``bonus_on``, ``discriminator_gradient_steps``, ``discriminator_loss_weight``) unused
    :param diversity_coef: lambda_2, the weight of the diversity bonus (the paper: 0.01 for pick, 0.1 elsewhere)
    :param bonus_mode: ``"collection"`` or ``"relabel"``, see above
    :param bonus_on: the state the discriminator reads, for the bonus and for its training: ``"state"`` (s_t, the one
        the action was taken in, the reference) or ``"next_state"`` (s', the one it led to)
    :param discriminator_gradient_steps: fraction of the SAC gradient steps whose actor update also trains the
        discriminator, in (0, 1] (1: every step, the reference; 0.2: 10 of every 50, spread evenly)
    :param discriminator_loss_weight: weight of the discriminator's loss in the actor's loss (the reference: 10 for
        the Jaco pick, place-to-center and push primitives, 1 elsewhere). With Adam a constant weight changes the
        update only through Adam's epsilon.
    :param clamp_target_q: clamp the critics' target to ``+-1 / (1 - gamma)`` (the reference: +-100 at gamma 0.99)
    :param timeout_as_terminal: treat the end of an episode by its time limit as a terminal state (no bootstrapping
        through it), as the reference does (default); False bootstraps through truncation as SB3 does. It sets the
        replay buffer's ``handle_timeout_termination`` to its negation. Models saved before this option existed
        load with False, the semantics they were trained with.
    :param learning_starts: steps before the first update; before it SB3 acts uniformly at random (default 0: the
        policy acts from the first step and trains after the first rollout, as the reference)
    :param on_divergence: what a training loss that turns NaN or infinite does: ``"raise"`` (default) stops the
        training with :class:`TrainingDivergedError`, naming the loss and the step; ``"warn"`` warns once and trains
        on. Separately, a clamp that pins most of a batch's critic targets (``clamp_target_q``) warns once.
    :param kwargs: every other argument of SB3's ``SAC`` (learning_rate, buffer_size, batch_size, train_freq, ...)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": SACSBDPolicy}
    policy: SACSBDPolicy
    discriminator: Discriminator | None  # None with latent_dim 0
    replay_buffer: ReplayBuffer | None

    def __init__(
        self,
        policy: str | type[SACSBDPolicy],
        env: GymEnv | str,
        latent_dim: int = 5,
        diversity_coef: float = 0.1,
        bonus_mode: BonusMode = "collection",
        bonus_on: BonusOn = "state",
        discriminator_gradient_steps: float = 1.0,
        discriminator_loss_weight: float = 1.0,
        clamp_target_q: bool = True,
        timeout_as_terminal: bool = True,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 100_000,
        learning_starts: int = 0,
        batch_size: int = 256,
        policy_kwargs: dict[str, Any] | None = None,
        on_divergence: OnDivergence = "raise",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        check_sbd_arguments(
            latent_dim,
            diversity_coef,
            bonus_mode,
            bonus_on,
            discriminator_gradient_steps,
            discriminator_loss_weight,
            clamp_target_q,
            kwargs.get("n_steps", 1),
            on_divergence,
        )
        check_sac_arguments(
            kwargs.get("gamma", 0.99), buffer_size, batch_size, kwargs.get("ent_coef", "auto"), policy_kwargs, clamp_target_q
        )
        if hasattr(env, "observation_space"):
            check_conditionable(env.observation_space)  # before SB3 suggests a policy SACSBD does not have
        self.latent_dim = int(latent_dim)
        self.diversity_coef = float(diversity_coef)
        self.bonus_mode = bonus_mode
        self.bonus_on = bonus_on
        self.discriminator_gradient_steps = float(discriminator_gradient_steps)
        self.discriminator_loss_weight = float(discriminator_loss_weight)
        self.clamp_target_q = bool(clamp_target_q)
        self.timeout_as_terminal = timeout_as_terminal
        self.on_divergence = on_divergence
        self._warned: set[str] = set()  # the warnings of _check_losses given (each once)
        self._unclamped_target_q: th.Tensor | None = None  # the last batch's critic targets before the clamp
        # Fraction of a discriminator update owed (discriminator_gradient_steps < 1), carried across train() calls.
        self._discriminator_credit = 0.0
        self._episode_sums: EpisodeSums | None = None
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
            learning_starts=learning_starts,
            batch_size=batch_size,
            policy_kwargs=policy_kwargs,
            _init_setup_model=False,
            **kwargs,
        )
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------ setup

    def _setup_model(self) -> None:
        # load(path, **kwargs) sets attributes without the constructor: check them here too.
        check_sbd_arguments(
            self.latent_dim,
            self.diversity_coef,
            self.bonus_mode,
            self.bonus_on,
            self.discriminator_gradient_steps,
            self.discriminator_loss_weight,
            self.clamp_target_q,
            getattr(self, "n_steps", 1),
            self.on_divergence,
        )
        check_sac_arguments(
            self.gamma, self.buffer_size, self.batch_size, self.ent_coef, self.policy_kwargs, self.clamp_target_q
        )
        check_conditionable(self.observation_space)
        self.latent_observation_space = latent_observation_space(self.observation_space, self.latent_dim)
        self._apply_timeout_semantics()
        if self.replay_buffer is None:
            self.replay_buffer_class = self.replay_buffer_class or LatentReplayBuffer
            if self.diversity_coef > 0 and not issubclass(self.replay_buffer_class, LatentReplayBuffer):
                raise ValueError(
                    "diversity_coef > 0 needs a LatentReplayBuffer (sub)class, which gives transitions their bonus; got "
                    f"{self.replay_buffer_class.__name__}"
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
        self._use_fused_adam()
        self._attach_bonus()
        if self.env is not None:
            self.env = self._wrap_latent(self.env)

    def _apply_timeout_semantics(self) -> None:
        """Set the replay buffer's ``handle_timeout_termination`` from ``timeout_as_terminal``, refusing a contradiction."""
        if not isinstance(self.timeout_as_terminal, (bool, np.bool_)):
            raise ValueError(f"timeout_as_terminal must be True or False, got {self.timeout_as_terminal!r}")
        handle = not self.timeout_as_terminal
        kwargs = dict(self.replay_buffer_kwargs or {})
        if kwargs.setdefault("handle_timeout_termination", handle) != handle:
            raise ValueError(
                f"replay_buffer_kwargs handle_timeout_termination={kwargs['handle_timeout_termination']} contradicts "
                f"timeout_as_terminal={self.timeout_as_terminal} (the buffer bootstraps through a time limit exactly "
                "when the time limit is not terminal); set timeout_as_terminal only"
            )
        self.replay_buffer_kwargs = kwargs

    def _use_fused_adam(self) -> None:
        """The optimizers' steps as fused kernels (:func:`use_fused_adam`), unless ``policy_kwargs`` chose otherwise."""
        if not {"fused", "foreach"} & self.policy.optimizer_kwargs.keys():
            for optimizer in (self.actor.optimizer, self.critic.optimizer):
                use_fused_adam(optimizer)
        if self.ent_coef_optimizer is not None:
            use_fused_adam(self.ent_coef_optimizer)

    def set_parameters(
        self, load_path_or_dict: str | dict[str, Any], exact_match: bool = True, device: str | th.device = "auto"
    ) -> None:  # type: ignore[override]
        super().set_parameters(load_path_or_dict, exact_match, device)
        self._use_fused_adam()  # a loaded optimizer state brings the parameter groups of the file that saved it

    def _create_aliases(self) -> None:
        super()._create_aliases()
        self.discriminator = self.policy.discriminator

    def _attach_bonus(self) -> None:
        if isinstance(self.replay_buffer, LatentReplayBuffer):
            self.replay_buffer.bonus_fn = self._bonus if self.diversity_coef > 0 else None
            self.replay_buffer.relabel = self.bonus_mode == "relabel"
            self.replay_buffer.bonus_on_next_state = self.bonus_on == "next_state"

    def _bonus(self, observations: th.Tensor) -> th.Tensor:
        return self.policy.diversity_bonus(observations, self.diversity_coef)

    def _wrap_latent(self, env: VecEnv) -> VecEnv:
        """Wrap the training VecEnv so that its observations carry z."""
        if self._vec_normalize_env is not None:
            raise ValueError(
                "SACSBD does not support VecNormalize: the replay buffer must store z with every observation. SACSBD "
                "normalises observations inside its policy (policy_kwargs normalize_observations, on by default)."
            )
        return self._latent_env(env)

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

    # ------------------------------------------------------------------ collection

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        episodes_restart = reset_num_timesteps or self._last_obs is None  # SB3 then resets the env
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        normalizer = self.policy.obs_normalizer
        if normalizer is not None and (episodes_restart or self._episode_sums is None):
            self._episode_sums = EpisodeSums(self.n_envs, normalizer)
        return result

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray | dict[str, np.ndarray],
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        if self._episode_sums is not None:
            # The reference updates its normaliser with every observation of each finished episode, the last included.
            self._episode_sums.add(self._last_obs)  # type: ignore[arg-type]
            for i in np.flatnonzero(dones):
                self._episode_sums.finish(int(i), infos[i].get("terminal_observation"))
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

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
        # After the update that followed the last rollout, as the reference: the episodes it finished enter the
        # normalisation statistics, once their transitions have the bonus of the statistics they were collected with.
        self.update_observation_statistics()
        return super().collect_rollouts(env, callback, train_freq, replay_buffer, action_noise, learning_starts, log_interval)

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """
        SB3's exploration action, drawn by one normalisation and one actor pass on tensors where the actor allows it
        (:func:`sample_with_log_prob`: the same noise in the same order as ``predict``), without ``predict``'s
        conversions and mode switches at every env step; SB3's own path otherwise (warm-up, gSDE, action noise).
        """
        if (
            self.num_timesteps < learning_starts
            or action_noise is not None
            or not supports_fast_sample(self.actor)
            or self._last_obs is None
        ):
            return super()._sample_action(learning_starts, action_noise, n_envs)
        with th.no_grad():
            observations = th.as_tensor(self._last_obs, dtype=th.float32, device=self.device)
            scaled_action = sample_with_log_prob(self.actor, self.policy.normalize(observations))[0].cpu().numpy()
        return self.policy.unscale_action(scaled_action), scaled_action

    def update_observation_statistics(self) -> None:
        """
        Give the transitions stored since the last call their collection-time bonus, then add the episodes finished
        since then to the normalisation statistics. SACSBD calls it before every rollout and at the end of ``learn``;
        a callback that stores transitions and then trains on them (``DemonstrationCallback``) calls it in between.
        """
        if isinstance(self.replay_buffer, LatentReplayBuffer):
            self.replay_buffer.score_new_transitions()
        if self.policy.obs_normalizer is not None:
            self.policy.obs_normalizer.apply_pending()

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
        super().learn(
            total_timesteps, callback, log_interval, tb_log_name or type(self).__name__, reset_num_timesteps, progress_bar
        )
        self.update_observation_statistics()  # the last rollout's episodes, after its update
        return self

    def save_replay_buffer(self, path: Any) -> None:
        if isinstance(self.replay_buffer, LatentReplayBuffer):
            self.replay_buffer.score_new_transitions()
        super().save_replay_buffer(path)

    # ------------------------------------------------------------------ training

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """
        SB3's SAC update (``SAC.train``) on normalised observations, with the target clamp and with the
        discriminator's loss added to the actor's loss (one backward pass for both), as the reference's update.

        Each gradient step is :meth:`_gradient_step`: the same update as :meth:`_reference_gradient_step` (SB3's
        order of operations, written out plainly; the tests compare the two) in fewer tensor operations. Losses are
        kept as tensors and read once per call, so no gradient step waits on a logging read.
        """
        assert self.replay_buffer is not None
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]  # the actor's holds the discriminator
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        self._update_learning_rate(optimizers)
        step = self._gradient_step if supports_fast_sample(self.actor) else self._reference_gradient_step
        critic_params: list[th.Tensor] = list(self.critic.parameters())
        target_params: list[th.Tensor] = list(self.critic_target.parameters())

        losses, log_qs, latents = [], [], []  # log_qs, latents: of the discriminator's batches
        for gradient_step in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            # without z (latent_dim 0) there is no discriminator to train
            step_losses, discriminated = step(replay_data, self.discriminator is not None and self._discriminator_due())
            losses.append(step_losses)
            if discriminated is not None:
                log_qs.append(discriminated[0])
                latents.append(discriminated[1])
            if gradient_step % self.target_update_interval == 0:
                with th.no_grad():  # SB3's polyak_update, one fused operation per term
                    th._foreach_mul_(target_params, 1 - self.tau)
                    th._foreach_add_(target_params, critic_params, alpha=self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self._n_updates += gradient_steps
        ent_coef, actor_loss, critic_loss, ent_coef_loss = th.stack(losses).mean(dim=0).tolist()
        self._check_losses(ent_coef=ent_coef, actor_loss=actor_loss, critic_loss=critic_loss, ent_coef_loss=ent_coef_loss)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", ent_coef)
        self.logger.record("train/actor_loss", actor_loss)
        self.logger.record("train/critic_loss", critic_loss)
        if self.ent_coef_optimizer is not None:
            self.logger.record("train/ent_coef_loss", ent_coef_loss)
        if log_qs:
            log_q = th.cat(log_qs)
            log_likelihood = log_q.mean().item()
            # In-sample: the batches the discriminator trains on (sb3_sbd.analysis.diversity measures it on fresh episodes).
            self.logger.record("train/discriminator_loss", -log_likelihood)
            self.logger.record("train/discriminator_log_likelihood", log_likelihood)
            # the bonus of each batch under the discriminator before that batch's update
            bonus = log_q - self.policy.require_discriminator().clamped_prior_log_prob(th.cat(latents))
            self.logger.record("train/diversity_bonus", self.diversity_coef * bonus.mean().item())

    def _check_losses(self, **losses: float) -> None:
        """
        After each ``train`` call, on the means it logs: a loss that is NaN or infinite stops the training
        (``on_divergence="raise"``) or warns once (``"warn"``); a target clamp that pinned most of the last batch's
        critic targets warns once (the rewards' scale is then lost to the critics).

        :raises TrainingDivergedError: for a NaN or infinite loss with ``on_divergence="raise"``
        """
        bad = {name: value for name, value in losses.items() if not math.isfinite(value)}
        if bad:
            names = ", ".join(f"train/{name} = {value}" for name, value in bad.items())
            message = (
                f"SACSBD training diverged at step {self.num_timesteps} (gradient step {self._n_updates}): {names}. Look "
                "for rewards of a huge scale, or turn clamp_target_q on or the learning rate down; on_divergence='warn' "
                "trains on"
            )
            if self.on_divergence == "raise":
                raise TrainingDivergedError(message)
            if "diverged" not in self._warned:
                self._warned.add("diverged")
                warnings.warn(message, RuntimeWarning, stacklevel=3)
        targets = self._unclamped_target_q
        if self.clamp_target_q and targets is not None and "pinned" not in self._warned:
            bound = 1.0 / (1.0 - self.gamma)
            share = float((targets.abs() >= bound).float().mean())
            if share > PINNED_TARGET_SHARE:
                self._warned.add("pinned")
                warnings.warn(
                    f"SACSBD at step {self.num_timesteps}: {share:.0%} of the critics' targets of the last batch lie at "
                    f"the clamp +-{bound:g} (+-1 / (1 - gamma)), so the critics no longer see the rewards' scale. Scale "
                    "the rewards to the clamp (|r| well below 1 per step), or set clamp_target_q=False",
                    RuntimeWarning,
                    stacklevel=3,
                )

    def _critic_step(self, observations: th.Tensor, actions: th.Tensor, target_q_values: th.Tensor) -> th.Tensor:
        """One optimizer step of the twin critics on SAC's loss (half the summed MSE to the targets); the loss."""
        current_q_values = self.critic(observations, actions)
        critic_loss = 0.5 * sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
        assert isinstance(critic_loss, th.Tensor)
        self.critic.optimizer.zero_grad()
        critic_loss.backward()
        self.critic.optimizer.step()
        return critic_loss

    def _target_q(self, replay_data: ReplayBufferSamples, next_q_values: th.Tensor) -> th.Tensor:
        """The critics' target from the soft next-state value, clamped to +-1/(1 - gamma) with ``clamp_target_q``."""
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values
        if self.clamp_target_q:
            self._unclamped_target_q = target_q_values  # a reference, read once per train() call (_check_losses)
            bound = 1.0 / (1.0 - self.gamma)
            target_q_values = target_q_values.clamp(-bound, bound)
        return target_q_values

    def _discriminator_log_q(
        self, replay_data: ReplayBufferSamples, observations: th.Tensor, next_observations: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        """log q_phi(z | s) of the batch's states (``bonus_on``: s_t or s') and their z."""
        raw, normalized = (
            (replay_data.observations, observations)
            if self.bonus_on == "state"
            else (replay_data.next_observations, next_observations)
        )
        states, z = self.policy.discriminator_inputs(raw, normalized)
        return self.policy.require_discriminator().clamped_log_prob(states, z), z

    def _gradient_step(
        self, replay_data: ReplayBufferSamples, train_discriminator: bool
    ) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor] | None]:
        """
        One SAC gradient step, the same update as :meth:`_reference_gradient_step` with less work per step:

        - one normalisation and one actor pass over s and s' together (the actor does not change between SB3's two
          passes; the noise is drawn in the same order), written out on tensors (:func:`sample_with_log_prob`);
        - the critics' weights frozen while the actor's loss reads them, so its backward pass computes no critic
          gradient (SB3 computes them and the next step's ``zero_grad`` drops them);
        - the entropy coefficient's loss joins the actor's backward pass (their parameters are disjoint, and the
          coefficient used by this step is read before either optimizer steps, as in SB3).

        :return: the step's (ent_coef, actor_loss, critic_loss, ent_coef_loss) as one tensor, and the
            discriminator's (log q, z) when it trained
        """
        batch = replay_data.observations.shape[0]
        both = self.policy.normalize(th.cat([replay_data.observations, replay_data.next_observations]))
        observations, next_observations = both[:batch], both[batch:]
        actions, log_probs = sample_with_log_prob(self.actor, both)
        actions_pi, log_prob = actions[:batch], log_probs[:batch].reshape(-1, 1)

        ent_coef_loss = th.zeros(())
        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            ent_coef = th.exp(self.log_ent_coef.detach())
            assert isinstance(self.target_entropy, float)
            ent_coef_loss = -(self.log_ent_coef * (log_prob.detach() + self.target_entropy)).mean()
        else:
            ent_coef = self.ent_coef_tensor

        with th.no_grad():
            next_q_values = th.cat(self.critic_target(next_observations, actions[batch:].detach()), dim=1)
            next_q_values = next_q_values.min(dim=1, keepdim=True)[0] - ent_coef * log_probs[batch:].detach().reshape(-1, 1)
            target_q_values = self._target_q(replay_data, next_q_values)

        critic_loss = self._critic_step(observations, replay_data.actions, target_q_values)

        critic_params = list(self.critic.parameters())
        for param in critic_params:
            param.requires_grad_(False)
        try:
            min_qf_pi = th.cat(self.critic(observations, actions_pi), dim=1).min(dim=1, keepdim=True)[0]
        finally:
            for param in critic_params:
                param.requires_grad_(True)
        actor_loss = (ent_coef * log_prob - min_qf_pi).mean()
        loss = actor_loss + ent_coef_loss
        discriminated = None
        if train_discriminator:
            log_q, z = self._discriminator_log_q(replay_data, observations, next_observations)
            discriminated = (log_q.detach(), z)
            loss = loss - self.discriminator_loss_weight * log_q.mean()

        self.actor.optimizer.zero_grad()
        if self.ent_coef_optimizer is not None:
            self.ent_coef_optimizer.zero_grad()
        loss.backward()
        self.actor.optimizer.step()
        if self.ent_coef_optimizer is not None:
            self.ent_coef_optimizer.step()
        step_losses = th.stack([ent_coef.reshape(()), actor_loss.detach(), critic_loss.detach(), ent_coef_loss.detach()])
        return step_losses, discriminated

    def _reference_gradient_step(
        self, replay_data: ReplayBufferSamples, train_discriminator: bool
    ) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor] | None]:
        """
        One SAC gradient step as SB3's ``SAC.train`` takes it, on normalised observations, with the target clamp
        and the discriminator's loss in the actor's: the plain form of :meth:`_gradient_step`, and the path for
        actors it does not cover (gSDE, features extractors). Returns what :meth:`_gradient_step` returns.
        """
        observations = self.policy.normalize(replay_data.observations)
        next_observations = self.policy.normalize(replay_data.next_observations)
        if self.use_sde:
            self.actor.reset_noise()
        actions_pi, log_prob = self.actor.action_log_prob(observations)
        log_prob = log_prob.reshape(-1, 1)

        ent_coef_loss = th.zeros(())
        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            ent_coef = th.exp(self.log_ent_coef.detach())
            assert isinstance(self.target_entropy, float)
            ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
            self.ent_coef_optimizer.zero_grad()
            ent_coef_loss.backward()
            self.ent_coef_optimizer.step()
        else:
            ent_coef = self.ent_coef_tensor

        with th.no_grad():
            next_actions, next_log_prob = self.actor.action_log_prob(next_observations)
            next_q_values = th.cat(self.critic_target(next_observations, next_actions), dim=1)
            next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
            next_q_values = next_q_values - ent_coef * next_log_prob.reshape(-1, 1)
            target_q_values = self._target_q(replay_data, next_q_values)

        critic_loss = self._critic_step(observations, replay_data.actions, target_q_values)

        q_values_pi = th.cat(self.critic(observations, actions_pi), dim=1)
        min_qf_pi, _ = th.min(q_values_pi, dim=1, keepdim=True)
        actor_loss = (ent_coef * log_prob - min_qf_pi).mean()
        loss = actor_loss
        discriminated = None
        if train_discriminator:
            log_q, z = self._discriminator_log_q(replay_data, observations, next_observations)
            discriminated = (log_q.detach(), z)
            # The reference's update: the discriminator's loss joins the actor's, one backward and one optimizer
            # step for both (the discriminator's parameters are not the actor's: each gets its own loss's gradient).
            loss = actor_loss - self.discriminator_loss_weight * log_q.mean()
        self.actor.optimizer.zero_grad()
        loss.backward()
        self.actor.optimizer.step()
        step_losses = th.stack([ent_coef.reshape(()), actor_loss.detach(), critic_loss.detach(), ent_coef_loss.detach()])
        return step_losses, discriminated

    def _discriminator_due(self) -> bool:
        """Whether this SAC gradient step trains the discriminator too (``discriminator_gradient_steps`` of them)."""
        self._discriminator_credit += self.discriminator_gradient_steps
        if self._discriminator_credit >= 1.0 - 1e-9:
            self._discriminator_credit -= 1.0
            return True
        return False

    # ------------------------------------------------------------------ acting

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

        A model without z (``latent_dim=0``) returns an empty z (shape (0,) or (n_envs, 0)) and refuses a non-empty
        ``state``.

        :param observation: the input observation
        :param state: z, shape (latent_dim,) for one observation or (n_envs, latent_dim)
        :param episode_start: which envs start an episode (they get a new z)
        :param deterministic: whether to return the mean action
        :return: the action and the z used (pass it back as ``state``)
        """
        if self.latent_dim == 0 and state is not None and np.size(state) != 0:
            raise ValueError(
                f"This model has latent_dim 0 (no behavior embedding z) but predict() got a state (z) of shape "
                f"{np.shape(state)}; leave state out"
            )
        obs = np.asarray(observation, dtype=np.float32)
        obs_dim = self.observation_space.shape[0]  # type: ignore[index]
        if obs.shape[-1:] == (obs_dim + self.latent_dim,) and obs.ndim in (1, 2):
            actions, _ = self.policy.predict(obs, deterministic=deterministic)
            return actions, split_latent(obs, self.latent_dim)[1]
        if obs.shape[-1:] != (obs_dim,) or obs.ndim not in (1, 2):
            raise ValueError(
                f"Observation of shape {obs.shape} does not fit the observation space of shape ({obs_dim},) "
                f"(or ({obs_dim + self.latent_dim},) with z appended)"
            )
        single = obs.ndim == 1
        batch = obs.reshape(-1, obs_dim)
        z = latent_state(state, episode_start, batch.shape[0], self.latent_dim)
        actions, _ = self.policy.predict(append_latent(batch, z), deterministic=deterministic)
        if single:
            return actions[0], z[0]
        return actions, z

    # ------------------------------------------------------------------ persistence

    @classmethod
    def load(cls: type[SelfSACSBD], path: Any, env: GymEnv | None = None, **kwargs: Any) -> SelfSACSBD:  # type: ignore[override]
        """
        Load a saved SACSBD model (see SB3's ``load``); a corrupt or foreign file raises ``ValueError``, and so do
        ``kwargs`` that the constructor would refuse (``check_sbd_arguments``).
        """
        changed = None
        if isinstance(path, (str, pathlib.Path)):
            data = read_sacsbd_metadata(path)
            if "bonus_on" not in data:
                raise ValueError(
                    f"{path} was saved by an sb3-sbd without input normalisation (before bonus_on existed); SACSBD "
                    "cannot resume it. FrozenPrimitive.load reads its actor."
                )
            if "timeout_as_terminal" not in data:  # saved before the option: trained bootstrapping through time limits
                kwargs.setdefault("timeout_as_terminal", False)
            if "latent_dim" in kwargs and kwargs["latent_dim"] != data["latent_dim"]:
                raise ValueError(
                    f"{path} holds a model of latent_dim {data['latent_dim']}; load(latent_dim={kwargs['latent_dim']!r}) "
                    "would change the size of its networks' inputs. Leave latent_dim out (it comes from the file)"
                )
            saved_coef = data.get("diversity_coef")
            if "diversity_coef" in kwargs and saved_coef is not None and kwargs["diversity_coef"] != saved_coef:
                # rl_zoo3 train -i passes the config's entry: a lambda_2 = 0 twin resumed without
                # --hyperparams diversity_coef:0.0 would train on with the entry's bonus
                changed = (
                    f"{path} was trained with diversity_coef={saved_coef}; it trains on with "
                    f"diversity_coef={kwargs['diversity_coef']!r} as given to load (rl_zoo3 train -i: the config's "
                    f"entry, unless --hyperparams diversity_coef:{saved_coef} is passed)"
                )
        model = super().load(path, env=env, **kwargs)
        if changed is not None:  # after the load, which refuses a value the constructor would refuse
            warnings.warn(changed, stacklevel=2)
        return model

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "discriminator",
            "latent_observation_space",
            "_episode_sums",
            "_warned",
            "_unclamped_target_q",
        ]


__all__ = [
    "SACSBD",
    "BonusMode",
    "BonusOn",
    "OnDivergence",
    "TrainingDivergedError",
    "check_sac_arguments",
    "check_sbd_arguments",
]
