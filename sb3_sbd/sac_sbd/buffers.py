"""A replay buffer of observations with z, which gives the stored transitions their diversity bonus."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class LatentReplayBuffer(ReplayBuffer):
    """
    Replay buffer of raw observations that carry the behavior embedding z. ``bonus_fn`` maps a batch of such
    observations to their diversity bonuses; it is applied in one of two ways:

    - ``relabel=False`` (collection time, the reference's way): every stored transition gets the bonus once, in a
      batch, before it is first sampled (or when :meth:`score_new_transitions` is called, e.g. before saving). The
      learner acts and collects with a fixed discriminator and trains only on sampled batches, so this is the bonus
      of the discriminator that was current when the step was taken, as if it had been added at every step, for
      one batched forward pass per rollout instead of one per env step. The stored reward then includes it.
    - ``relabel=True`` (DIAYN's way): every sampled batch gets the bonus of the current discriminator; the stored
      rewards stay the environment's (SB3's ``HerReplayBuffer`` relabels goals at sampling time in the same spirit).

    ``bonus_on_next_state`` chooses the observation the bonus is computed on: the one the action was taken in (s_t,
    False, the reference) or the one it led to (s', True). ``bonus_fn`` is not pickled with the buffer: the
    algorithm sets it again after ``load_replay_buffer``; the count of transitions still without their bonus is.
    """

    bonus_fn: Callable[[th.Tensor], th.Tensor] | None = None
    relabel: bool = False
    bonus_on_next_state: bool = False
    #: rows (of ``n_envs`` transitions) added since the bonus was last given, the newest rows of the buffer
    unscored_rows: int = 0

    def add(self, *args: Any, **kwargs: Any) -> None:
        super().add(*args, **kwargs)
        self.unscored_rows = min(self.unscored_rows + 1, self.buffer_size)

    def score_new_transitions(self) -> None:
        """Add the bonus to the transitions stored since the last call (collection mode; else only forget them)."""
        rows, self.unscored_rows = self.unscored_rows, 0
        if rows == 0 or self.bonus_fn is None or self.relabel:
            return
        idx = (self.pos - rows + np.arange(rows)) % self.buffer_size
        observations = self._bonus_observations(idx)
        with th.no_grad():
            bonus = self.bonus_fn(self.to_torch(observations.reshape(rows * self.n_envs, -1)))
        self.rewards[idx] += bonus.cpu().numpy().reshape(rows, self.n_envs).astype(self.rewards.dtype)

    def _bonus_observations(self, idx: np.ndarray) -> np.ndarray:
        if not self.bonus_on_next_state:
            return self.observations[idx]
        if self.optimize_memory_usage:  # SB3 keeps s' as the next row's observation
            return self.observations[(idx + 1) % self.buffer_size]
        return self.next_observations[idx]

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        self.score_new_transitions()
        return super().sample(batch_size, env=env)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        samples = super()._get_samples(batch_inds, env=env)
        if self.bonus_fn is None or not self.relabel:
            return samples
        with th.no_grad():
            states = samples.next_observations if self.bonus_on_next_state else samples.observations
            bonus = self.bonus_fn(states).reshape(-1, 1)
        return samples._replace(rewards=samples.rewards + bonus)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.pop("bonus_fn", None)
        return state
