"""SB3 callbacks for what SB3 does not log about latent-conditioned skills."""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_sbd.sac_sbd.sac_sbd import SACSBD


def rollout_final_states(
    model: SACSBD,
    env: gym.Env,
    latents: np.ndarray,
    episodes_per_latent: int = 1,
    state_fn: Callable[[gym.Env, np.ndarray], np.ndarray] | None = None,
    seed: int | None = None,
) -> np.ndarray:
    """
    Run deterministic episodes with fixed behavior embeddings and return the final state of each.

    :param model: the SACSBD model
    :param env: an environment with the model's observation space (not vectorized, without z)
    :param latents: behavior embeddings, shape (n_latents, latent_dim)
    :param episodes_per_latent: episodes run with each z (different start states)
    :param state_fn: maps (env, final observation) to the state compared across z; default the final observation
        (give e.g. the end-effector or object position for a physically meaningful spread)
    :param seed: seed of the first reset; episode k of every z starts from the same seed ``seed + k``
    :return: final states, shape (n_latents, episodes_per_latent, state_dim)
    """
    finals = []
    for z in np.asarray(latents, dtype=np.float32):
        per_z = []
        for k in range(episodes_per_latent):
            obs, _ = env.reset(seed=None if seed is None else seed + k)
            done = False
            while not done:
                action, _ = model.predict(obs, state=z, deterministic=True)
                obs, _, terminated, truncated, _ = env.step(action)
                done = terminated or truncated
            per_z.append(np.asarray(state_fn(env, obs) if state_fn is not None else obs, dtype=np.float64))
        finals.append(per_z)
    return np.array(finals)


def mean_pairwise_distance(points: np.ndarray) -> float:
    """Mean Euclidean distance over all pairs of rows (0 for fewer than two rows)."""
    if len(points) < 2:
        return 0.0
    diffs = points[:, None, :] - points[None, :, :]
    dists = np.linalg.norm(diffs, axis=-1)
    return float(dists[np.triu_indices(len(points), k=1)].mean())


class BehaviorDiversityCallback(BaseCallback):
    """
    Every ``eval_freq`` steps, runs deterministic episodes with a fixed set of behavior embeddings and logs how far
    apart their final states are (``eval/latent_spread``: mean pairwise distance between the per-z mean final
    states). With ``episodes_per_latent > 1`` it also logs the spread among episodes of the same z
    (``eval/within_latent_spread``) and their ratio (``eval/latent_spread_ratio``): z is controllable when the
    spread across z clearly exceeds the spread from the start-state noise alone.

    :param eval_env: evaluation environment (not vectorized, without z)
    :param eval_freq: evaluate every this many calls of ``on_step``
    :param n_latents: number of behavior embeddings, drawn once from N(0, I)
    :param episodes_per_latent: episodes per z
    :param state_fn: what to compare (see :func:`rollout_final_states`)
    :param seed: seed of the embeddings and of the episode resets
    :param verbose: verbosity
    """

    def __init__(
        self,
        eval_env: gym.Env,
        eval_freq: int = 10_000,
        n_latents: int = 5,
        episodes_per_latent: int = 2,
        state_fn: Callable[[gym.Env, np.ndarray], np.ndarray] | None = None,
        seed: int = 0,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if n_latents < 2:
            raise ValueError(f"Comparing behaviors needs at least two latents, got n_latents={n_latents}")
        self.eval_env = eval_env
        self.eval_freq = eval_freq
        self.n_latents = n_latents
        self.episodes_per_latent = episodes_per_latent
        self.state_fn = state_fn
        self.seed = seed
        self.latents: np.ndarray | None = None
        self.last_final_states: np.ndarray | None = None

    def _init_callback(self) -> None:
        if not isinstance(self.model, SACSBD):
            raise TypeError(f"BehaviorDiversityCallback needs a SACSBD model, got {type(self.model).__name__}")
        rng = np.random.default_rng(self.seed)
        self.latents = rng.standard_normal((self.n_latents, self.model.latent_dim)).astype(np.float32)

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.evaluate()
        return True

    def evaluate(self) -> dict[str, float]:
        """Run the episodes now, log and return the spreads."""
        assert isinstance(self.model, SACSBD) and self.latents is not None
        finals = rollout_final_states(
            self.model, self.eval_env, self.latents, self.episodes_per_latent, self.state_fn, self.seed
        )
        self.last_final_states = finals
        stats = {"latent_spread": mean_pairwise_distance(finals.mean(axis=1))}
        if self.episodes_per_latent > 1:
            within = float(np.mean([mean_pairwise_distance(per_z) for per_z in finals]))
            stats["within_latent_spread"] = within
            stats["latent_spread_ratio"] = stats["latent_spread"] / max(within, 1e-8)
        for key, value in stats.items():
            self.logger.record(f"eval/{key}", value)
        if self.verbose:
            print(f"Behavior diversity at {self.num_timesteps} steps: {stats}")
        return stats
