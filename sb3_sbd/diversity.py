"""
How much a primitive's behavior embedding z changes what it does: run it with a few z values from the same start
states and measure how far apart the final hand and object positions land across z at each start (issue 13's
diversity bar compares this to the lambda_2 = 0 twin's).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from sb3_sbd.callbacks import mean_pairwise_distance
from sb3_sbd.episodes import run_episode
from sb3_sbd.primitives import FrozenPrimitive

#: per-agent observation layout of the Jaco envs (docs/envs_jaco.md): arm 18, hand 13 (position first), object 13
JACO_HAND, JACO_OBJECT = slice(18, 21), slice(31, 34)


@dataclass
class Rollouts:
    """
    Observations of deterministic episodes for every (z, start) pair.

    :param observations: shape (n_latents, n_starts, max_steps + 1, obs_dim); an episode that ends early is padded
        with its last observation
    :param successes: shape (n_latents, n_starts)
    :param start_seeds: the reset seed of each start state
    """

    observations: np.ndarray
    successes: np.ndarray
    start_seeds: list[int] = field(default_factory=list)

    def finals(self, part: slice) -> np.ndarray:
        """Final values of an observation slice, shape (n_latents, n_starts, len(part))."""
        return self.observations[:, :, -1, part]

    def spread_across_latents(self, part: slice) -> float:
        """Mean over start states of the mean pairwise distance between the final ``part`` of the different z."""
        finals = self.finals(part)
        return float(np.mean([mean_pairwise_distance(finals[:, j]) for j in range(finals.shape[1])]))

    def trajectory_spread_across_latents(self, part: slice) -> float:
        """
        Mean over start states and steps of the mean pairwise distance between the ``part`` of the different z at
        the same step: how far apart the behaviours run, where a task pins the final state (a place's destination).
        """
        tracks = self.observations[..., part]  # (n_latents, n_starts, steps, len(part))
        return float(
            np.mean([mean_pairwise_distance(tracks[:, j, t]) for j in range(tracks.shape[1]) for t in range(tracks.shape[2])])
        )

    def spread_across_starts(self, part: slice) -> float:
        """Mean over z of the mean pairwise distance between the final ``part`` of the different start states."""
        finals = self.finals(part)
        return float(np.mean([mean_pairwise_distance(f) for f in finals]))


def sample_latents(n_latents: int, latent_dim: int, seed: int = 0) -> np.ndarray:
    """``n_latents`` behavior embeddings from N(0, I), reproducible by ``seed``."""
    return np.random.default_rng(seed).standard_normal((n_latents, latent_dim))


def rollouts(primitive: FrozenPrimitive, env: gym.Env, latents: np.ndarray, seeds: list[int]) -> Rollouts:
    """
    Run ``primitive`` deterministically in ``env`` with each z of ``latents`` from each reset seed of ``seeds``.

    :param primitive: the frozen primitive
    :param env: its env, with a time limit
    :param latents: shape (n_latents, latent_dim)
    :param seeds: reset seeds, one start state each
    """
    limit = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 1000
    observations = np.zeros((len(latents), len(seeds), limit + 1, primitive.obs_dim))
    successes = np.zeros((len(latents), len(seeds)), dtype=bool)
    for i, z in enumerate(latents):
        for j, seed in enumerate(seeds):
            episode = run_episode(env, functools.partial(primitive.act, z=z), seed)
            observations[i, j, : episode.length + 1] = episode.observations
            observations[i, j, episode.length + 1 :] = episode.observations[-1]
            successes[i, j] = episode.success
    return Rollouts(observations, successes, list(seeds))


def probe(primitive: FrozenPrimitive, env: gym.Env, seed: int = 0, n_latents: int = 5, n_starts: int = 5) -> Rollouts:
    """
    The probe of the shipped manifest and of ``plot_diversity``: ``n_latents`` z drawn with ``seed``, each run from
    the start states of env seeds ``seed + 100``, ``seed + 101``, ... (apart from the evaluation's seeds).
    """
    starts = [seed + 100 + i for i in range(n_starts)]
    return rollouts(primitive, env, sample_latents(n_latents, primitive.latent_dim, seed), starts)


__all__ = ["JACO_HAND", "JACO_OBJECT", "Rollouts", "probe", "rollouts", "sample_latents"]
