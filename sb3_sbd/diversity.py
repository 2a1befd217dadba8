"""
How much a primitive's behavior embedding z changes what it does: run it with a few z values from the same start
states and measure how far apart the final hand and object positions (Jaco) or the torso's path (Ant) land across z
at each start (the diversity bar of the shipped primitives compares this to the lambda_2 = 0 twin's).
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
#: the part that names the torso's world position (x, y): the Ant envs report it in ``info``, not in the observation
TORSO = "torso"
#: info keys of the torso position, recorded where an env reports them (the Ant envs)
POSITION_KEYS = ("x_position", "y_position")

#: an observation slice, or :data:`TORSO`
Part = slice | str


@dataclass
class Rollouts:
    """
    Observations of deterministic episodes for every (z, start) pair.

    :param observations: shape (n_latents, n_starts, max_steps + 1, obs_dim); an episode that ends early is padded
        with its last observation
    :param successes: shape (n_latents, n_starts)
    :param start_seeds: the reset seed of each start state
    :param positions: shape (n_latents, n_starts, max_steps + 1, 2), the torso's world (x, y) from ``info`` (padded
        as ``observations``), or None for an env that does not report it
    """

    observations: np.ndarray
    successes: np.ndarray
    start_seeds: list[int] = field(default_factory=list)
    positions: np.ndarray | None = None

    def tracks(self, part: Part) -> np.ndarray:
        """Every step's values of an observation slice or of :data:`TORSO`, shape (n_latents, n_starts, steps, k)."""
        if isinstance(part, slice):
            return self.observations[..., part]
        if part != TORSO:
            raise ValueError(f"A part is an observation slice or {TORSO!r}, got {part!r}")
        if self.positions is None:
            raise ValueError(f"These rollouts hold no torso positions: their env reports no {POSITION_KEYS} in info")
        return self.positions

    def finals(self, part: Part) -> np.ndarray:
        """Final values of a part, shape (n_latents, n_starts, k)."""
        return self.tracks(part)[:, :, -1]

    def spread_across_latents(self, part: Part) -> float:
        """Mean over start states of the mean pairwise distance between the final ``part`` of the different z."""
        finals = self.finals(part)
        return float(np.mean([mean_pairwise_distance(finals[:, j]) for j in range(finals.shape[1])]))

    def trajectory_spread_across_latents(self, part: Part) -> float:
        """
        Mean over start states and steps of the mean pairwise distance between the ``part`` of the different z at
        the same step: how far apart the behaviours run, where a task pins the final state (a place's destination).
        """
        tracks = self.tracks(part)  # (n_latents, n_starts, steps, k)
        return float(
            np.mean([mean_pairwise_distance(tracks[:, j, t]) for j in range(tracks.shape[1]) for t in range(tracks.shape[2])])
        )

    def spread_across_starts(self, part: Part) -> float:
        """Mean over z of the mean pairwise distance between the final ``part`` of the different start states."""
        finals = self.finals(part)
        return float(np.mean([mean_pairwise_distance(f) for f in finals]))


#: what the probe measures in each family of envs, by the prefix of the env id: a name and a part
PROBED_PARTS: dict[str, dict[str, Part]] = {"Jaco": {"hand": JACO_HAND, "object": JACO_OBJECT}, "Ant": {"torso": TORSO}}


def probed_parts(env_id: str) -> dict[str, Part] | None:
    """The parts the probe measures for an env id (:data:`PROBED_PARTS`), or None for an env it knows nothing of."""
    return next((parts for prefix, parts in PROBED_PARTS.items() if env_id.startswith(prefix)), None)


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
    positions = np.zeros((len(latents), len(seeds), limit + 1, len(POSITION_KEYS)))
    successes = np.zeros((len(latents), len(seeds)), dtype=bool)
    reports_positions = True
    for i, z in enumerate(latents):
        for j, seed in enumerate(seeds):
            episode = run_episode(env, functools.partial(primitive.act, z=z), seed)
            observations[i, j] = _padded(episode.observations, limit + 1)
            infos = [episode.reset_info, *episode.infos]
            reports_positions &= all(key in info for info in infos for key in POSITION_KEYS)
            if reports_positions:
                positions[i, j] = _padded([[info[key] for key in POSITION_KEYS] for info in infos], limit + 1)
            successes[i, j] = episode.success
    return Rollouts(observations, successes, list(seeds), positions if reports_positions else None)


def _padded(rows: list, length: int) -> np.ndarray:
    """``rows`` as an array of ``length`` rows, the last row repeated (an episode that ended early)."""
    array = np.asarray(rows, dtype=np.float64)
    return np.concatenate([array, np.repeat(array[-1:], length - len(array), axis=0)])


def probe(primitive: FrozenPrimitive, env: gym.Env, seed: int = 0, n_latents: int = 5, n_starts: int = 5) -> Rollouts:
    """
    The probe of the shipped manifest and of ``plot_diversity``: ``n_latents`` z drawn with ``seed``, each run from
    the start states of env seeds ``seed + 100``, ``seed + 101``, ... (apart from the evaluation's seeds).
    """
    starts = [seed + 100 + i for i in range(n_starts)]
    return rollouts(primitive, env, sample_latents(n_latents, primitive.latent_dim, seed), starts)


__all__ = [
    "JACO_HAND",
    "JACO_OBJECT",
    "PROBED_PARTS",
    "TORSO",
    "Part",
    "Rollouts",
    "probe",
    "probed_parts",
    "rollouts",
    "sample_latents",
]
