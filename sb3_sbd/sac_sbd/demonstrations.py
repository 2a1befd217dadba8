"""Scripted demonstrations for off-policy learners: replay-buffer seeding, behavior cloning and anchoring."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN

from sb3_sbd.sac_sbd.sac_sbd import SACSBD

Controller = Callable[[np.ndarray], np.ndarray]


def _network_inputs(model: SAC, observations: th.Tensor) -> th.Tensor:
    """Observations as the model's networks read them (SACSBD normalises them inside its policy)."""
    return model.policy.normalize(observations) if isinstance(model, SACSBD) else observations


def resolve_controller(controller: str | Callable[[gym.Env], Controller]) -> Callable[[gym.Env], Controller]:
    """A controller factory from a dotted path (``"sb3_sbd.envs.jaco.scripted.ScriptedPick"``) or a callable."""
    if callable(controller):
        return controller
    module_name, _, name = controller.rpartition(".")
    try:
        factory = getattr(importlib.import_module(module_name), name)
    except (ImportError, AttributeError, ValueError) as error:
        raise ValueError(
            f"Unknown controller {controller!r}: expected a dotted path such as 'sb3_sbd.envs.jaco.scripted.ScriptedPick'"
        ) from error
    if not callable(factory):
        raise ValueError(f"Controller {controller!r} is not callable")
    return factory


class DemonstrationCallback(BaseCallback):
    """
    Before the first rollout, steps the learner's own training env with a scripted controller for ``episodes``
    episodes and stores the transitions in the replay buffer, as the learner's collection would (for SACSBD: with
    the episode's z in the observation and the diversity bonus in the reward). The learner then trains on them
    from its first update. Demonstration steps do not count towards ``num_timesteps``.

    With ``bc_steps > 0`` the actor is then pretrained by behavior cloning on the demonstrations (the mean action by
    least squares, the spread by likelihood around it), and the critics are fitted to the cloned policy on the same
    transitions (SAC's critic loss, actor fixed), all before the first rollout. Online training then starts from a
    policy that already does the task and from critics that know what it is worth; without the critic warm-up the
    first actor updates against random critics undo the cloning within a few episodes. Cloning needs SAC or a
    subclass (SACSBD). Set ``learning_starts`` low: SB3 acts uniformly at random before it, which would bury the
    cloned policy's own experience.

    Used for primitives whose reward rarely pays off under random exploration (JacoPick's lift). A controller is
    built per env with ``controller(env)`` and called with the learner's observation; it needs ``reset()`` when its
    episode ends (see :mod:`sb3_sbd.envs.jaco.scripted`). A resumed run (the replay buffer already holds
    transitions) is not cloned again; it is seeded again only when it anchors, since anchoring needs the
    demonstrations.

    :param controller: controller class or factory, or its dotted import path (RL Zoo yml)
    :param episodes: number of demonstration episodes (across all envs)
    :param noise_std: std of Gaussian noise added to the controller's actions (then clipped to the action space)
    :param bc_steps: behavior-cloning gradient steps on the actor after seeding, then as many on the critics (0: none)
    :param bc_anchor_steps: behavior-cloning gradient steps before every rollout, after the learner's own updates
        (0: none). A cloned grasp is fragile: a few hundred SAC actor steps against the young critics break it, and
        these steps pull the actor back towards the demonstrations while SAC adds what they leave free (for SACSBD:
        the use of z). The last SAC updates of ``learn()`` are followed by one more anchoring, so that the saved
        policy is one that acted.
    :param bc_batch_size: minibatch size of behavior cloning
    :param bc_learning_rate: Adam learning rate of behavior cloning (a separate optimizer; the actor's own is untouched)
    :param seed: seed of the action noise and of the behavior-cloning minibatches
    :param verbose: verbosity
    """

    def __init__(
        self,
        controller: str | Callable[[gym.Env], Controller],
        episodes: int = 50,
        noise_std: float = 0.0,
        bc_steps: int = 0,
        bc_anchor_steps: int = 0,
        bc_batch_size: int = 256,
        bc_learning_rate: float = 1e-3,
        seed: int = 0,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {episodes}")
        self.controller_factory = resolve_controller(controller)
        self.episodes = episodes
        self.noise_std = noise_std
        self.bc_steps = bc_steps
        self.bc_anchor_steps = bc_anchor_steps
        self._bc_optimizer: th.optim.Optimizer | None = None
        self._demo_obs: th.Tensor | None = None
        self._demo_actions: th.Tensor | None = None
        self.bc_batch_size = bc_batch_size
        self.bc_learning_rate = bc_learning_rate
        self.rng = np.random.default_rng(seed)
        self.successes: list[bool] = []
        self.steps = 0

    def _on_training_start(self) -> None:
        if not isinstance(self.model, OffPolicyAlgorithm):
            raise TypeError(f"DemonstrationCallback needs an off-policy algorithm, got {type(self.model).__name__}")
        if (self.bc_steps > 0 or self.bc_anchor_steps > 0) and not isinstance(self.model, SAC):
            raise TypeError(f"bc_steps needs SAC (or a subclass such as SACSBD), got {type(self.model).__name__}")
        resumed = self.model.replay_buffer is not None and self.model.replay_buffer.size() > 0
        if resumed and self.bc_anchor_steps == 0:
            return
        self.add_demonstrations()
        if self.bc_steps > 0 and not resumed:
            self.clone_behavior(self.bc_steps)
            self.evaluate_cloned_policy()

    def _on_rollout_start(self) -> None:
        # The first rollout starts right after the seeding (and the cloning); later ones after SAC's updates.
        if self.bc_anchor_steps > 0 and self.model.num_timesteps > 0:
            self.clone_behavior(self.bc_anchor_steps)

    def _on_training_end(self) -> None:
        # learn() ends with SAC's updates: anchor once more, so that the saved policy is the one that acted.
        if self.bc_anchor_steps > 0:
            self.clone_behavior(self.bc_anchor_steps)

    def add_demonstrations(self) -> None:
        """Run the demonstration episodes now and store them in the replay buffer."""
        model = self.model
        assert isinstance(model, OffPolicyAlgorithm) and model.env is not None and model.replay_buffer is not None
        venv = model.env
        base = venv.unwrapped
        if not isinstance(base, DummyVecEnv):
            raise TypeError(
                f"DemonstrationCallback needs a DummyVecEnv (the controller reads the simulator), got {type(base).__name__}"
            )
        controllers: list[Any] = [self.controller_factory(env) for env in base.envs]
        space = venv.action_space
        assert isinstance(space, gym.spaces.Box)
        buffer = model.replay_buffer
        first_row = buffer.pos  # a resumed run's buffer already holds transitions before it
        while len(self.successes) < self.episodes:
            # model._last_obs: the learner's current observations; _store_transition moves them on.
            actions = np.stack([ctrl(model._last_obs[i]) for i, ctrl in enumerate(controllers)])  # type: ignore[index]
            if self.noise_std > 0:
                actions = actions + self.noise_std * self.rng.standard_normal(actions.shape)
            actions = np.clip(actions, space.low, space.high).astype(space.dtype)
            new_obs, rewards, dones, infos = venv.step(actions)
            assert isinstance(new_obs, np.ndarray)
            model._store_transition(model.replay_buffer, model.policy.scale_action(actions), new_obs, rewards, dones, infos)
            self.steps += venv.num_envs
            for i, done in enumerate(dones):
                if done:
                    self.successes.append(bool(infos[i].get("is_success", False)))
                    controllers[i].reset()
        if isinstance(model, SACSBD):  # cloning is the update that follows these episodes: it sees their statistics
            model.update_observation_statistics()
        # Kept apart for cloning: the replay buffer is circular and overwrites them in long runs.
        rows = (first_row + np.arange(self.steps // buffer.n_envs)) % buffer.buffer_size
        self._demo_obs = th.as_tensor(buffer.observations[rows].reshape(len(rows) * buffer.n_envs, -1), device=model.device)
        self._demo_actions = th.as_tensor(buffer.actions[rows].reshape(len(rows) * buffer.n_envs, -1), device=model.device)
        self.logger.record("demo/episodes", len(self.successes))
        self.logger.record("demo/steps", self.steps)
        self.logger.record("demo/success_rate", float(np.mean(self.successes)))
        if self.verbose:
            print(
                f"Added {len(self.successes)} demonstration episodes ({self.steps} steps, success rate "
                f"{np.mean(self.successes):.2f}) to the replay buffer"
            )

    def clone_behavior(self, steps: int) -> float:
        """Fit the actor to the demonstrations in the replay buffer; return the final mean squared action error."""
        model = self.model
        assert isinstance(model, SAC)
        actor = model.actor
        if self._demo_obs is None or self._demo_actions is None:
            raise RuntimeError("No demonstrations to clone: the replay buffer was not seeded by this callback")
        obs, actions = self._demo_obs, self._demo_actions
        if self._bc_optimizer is None:
            self._bc_optimizer = th.optim.Adam(actor.parameters(), lr=self.bc_learning_rate)
        optimizer = self._bc_optimizer
        generator = th.Generator().manual_seed(int(self.rng.integers(2**31)))
        model.policy.set_training_mode(True)
        mse = nll = th.zeros(())
        # The mean action is fitted by least squares to the unclipped targets (saturated torques and finger commands
        # sit at the bounds, where the squashed likelihood is singular); the log-std head alone is then fitted by
        # likelihood of the clipped targets, so that the spread does not pull on the shared layers.
        clipped = actions.clamp(-0.97, 0.97)
        log_std_head, distribution = actor.log_std, actor.action_dist
        if not isinstance(log_std_head, th.nn.Module) or not isinstance(distribution, SquashedDiagGaussianDistribution):
            raise TypeError("Behavior cloning needs SAC's squashed Gaussian actor (use_sde=False)")
        for _ in range(steps):
            idx = th.randint(0, len(obs), (self.bc_batch_size,), generator=generator).to(model.device)
            latent = actor.latent_pi(actor.extract_features(_network_inputs(model, obs[idx]), actor.features_extractor))
            mean = actor.mu(latent)
            log_std = th.clamp(log_std_head(latent.detach()), LOG_STD_MIN, LOG_STD_MAX)
            mse = (th.tanh(mean) - actions[idx]).pow(2).mean()
            nll = -distribution.proba_distribution(mean.detach(), log_std).log_prob(clipped[idx]).mean()
            optimizer.zero_grad()
            (mse + nll).backward()
            optimizer.step()
        model.policy.set_training_mode(False)
        self.logger.record("demo/bc_mse", mse.item())
        self.logger.record("demo/bc_nll", nll.item())
        if self.verbose and steps == self.bc_steps:
            print(f"Behavior cloning: {steps} steps, final action mse {mse.item():.4f}")
        return mse.item()

    def evaluate_cloned_policy(self) -> float:
        """Fit the critics to the (fixed) actor on replay minibatches, as SAC's critic update does; return the loss."""
        model = self.model
        assert isinstance(model, SAC) and model.replay_buffer is not None
        model.policy.set_training_mode(True)
        loss = th.zeros(())
        learned = model.log_ent_coef  # None when the coefficient is fixed (then ent_coef_tensor holds it)
        ent_coef = th.exp(learned.detach()) if learned is not None else model.ent_coef_tensor
        for _ in range(self.bc_steps):
            data = model.replay_buffer.sample(self.bc_batch_size, env=model._vec_normalize_env)
            observations = _network_inputs(model, data.observations)
            next_observations = _network_inputs(model, data.next_observations)
            with th.no_grad():
                next_actions, next_log_prob = model.actor.action_log_prob(next_observations)
                next_q = th.cat(model.critic_target(next_observations, next_actions), dim=1).min(dim=1, keepdim=True)[0]
                next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
                target = data.rewards + (1 - data.dones) * model.gamma * next_q
                if isinstance(model, SACSBD) and model.clamp_target_q:
                    target = target.clamp(-1 / (1 - model.gamma), 1 / (1 - model.gamma))
            current = model.critic(observations, data.actions)
            loss = 0.5 * sum(th.nn.functional.mse_loss(q, target) for q in current)  # type: ignore[assignment]
            model.critic.optimizer.zero_grad()
            loss.backward()
            model.critic.optimizer.step()
            polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
            polyak_update(model.batch_norm_stats, model.batch_norm_stats_target, 1.0)
        model.policy.set_training_mode(False)
        self.logger.record("demo/critic_loss", loss.item())
        if self.verbose:
            print(f"Critic warm-up: {self.bc_steps} steps, final loss {loss.item():.3f}")
        return loss.item()

    def _on_step(self) -> bool:
        return True
