"""
Advantages normalised per episode, as the reference implementation's meta policy normalises them
(``rl/meta_ppo_agent.py`` of clvrai/coordination: each episode's GAE advantages standardised on their own, a zero
advantage where they do not vary), for stock ``stable_baselines3.PPO``::

    PPO(MetaPolicy, env, normalize_advantage=False, ...).learn(n, callback=EpisodeAdvantageNormalization())

SB3's ``OnPolicyAlgorithm.collect_rollouts`` calls ``compute_returns_and_advantage`` and then the callback's
``on_rollout_end``, before ``train`` reads the buffer: the callback rewrites ``rollout_buffer.advantages`` there and
leaves the returns (the value targets, computed from the advantages before) as they are. PPO's own per-minibatch
normalisation must be off (``normalize_advantage=False``), else it would standardise the advantages again.
"""

from __future__ import annotations

import itertools

import numpy as np
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback


def normalize_per_episode(advantages: np.ndarray, episode_starts: np.ndarray) -> np.ndarray:
    """
    Advantages standardised within each episode segment of a rollout (population std; 0 where a segment's
    advantages do not vary, a one-step segment included).

    A segment is a run of steps of one env between two episode starts; the first and the last of a rollout may be
    parts of episodes that began in the previous rollout or go on in the next (the reference collects whole
    episodes; SB3 collects a fixed number of steps).

    :param advantages: shape (n_steps, n_envs), as SB3's rollout buffer holds them
    :param episode_starts: same shape, 1 where a step is the first of an episode
    :return: a new array of the advantages' shape and dtype
    """
    advantages = np.asarray(advantages)
    starts = np.asarray(episode_starts)
    if advantages.ndim != 2 or starts.shape != advantages.shape:
        raise ValueError(
            f"advantages and episode_starts must both have shape (n_steps, n_envs), got {advantages.shape} and {starts.shape}"
        )
    out = np.zeros_like(advantages)
    n_steps = advantages.shape[0]
    for env in range(advantages.shape[1]):
        bounds = [0, *(int(t) for t in np.flatnonzero(starts[:, env]) if t > 0), n_steps]
        for begin, end in itertools.pairwise(bounds):
            segment = advantages[begin:end, env].astype(np.float64)
            std = segment.std()
            if std > 0:
                out[begin:end, env] = (segment - segment.mean()) / std
    return out


class EpisodeAdvantageNormalization(BaseCallback):
    """
    Normalise the advantages of every rollout per episode (:func:`normalize_per_episode`) right after SB3 computed
    them, as the reference's meta PPO does. Use it with ``PPO(normalize_advantage=False)``; with an algorithm that
    normalises its advantages itself (PPO's default) it refuses to start.

    :param verbose: SB3's verbosity
    """

    def _on_training_start(self) -> None:
        if getattr(self.model, "normalize_advantage", False):
            raise ValueError(
                "EpisodeAdvantageNormalization needs normalize_advantage=False: PPO would normalise the advantages "
                "again in every minibatch"
            )
        if not isinstance(getattr(self.model, "rollout_buffer", None), (RolloutBuffer, DictRolloutBuffer)):
            raise ValueError("EpisodeAdvantageNormalization needs an on-policy algorithm with a rollout buffer (PPO, A2C)")

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer  # type: ignore[attr-defined]
        buffer.advantages = normalize_per_episode(buffer.advantages, buffer.episode_starts)
