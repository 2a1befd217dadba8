"""A replay buffer that recomputes the diversity bonus when a batch is sampled."""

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
    Replay buffer of observations that carry the behavior embedding z. When ``bonus_fn`` is set, every sampled
    batch gets ``bonus_fn(next_observations)`` added to its rewards, so the stored rewards stay the environment's
    own and the bonus always comes from the current discriminator (DIAYN's way; SB3's ``HerReplayBuffer``
    relabels goals at sampling time in the same spirit). ``bonus_fn`` is not pickled with the buffer: the
    algorithm sets it again after ``load_replay_buffer``.
    """

    bonus_fn: Callable[[th.Tensor], th.Tensor] | None = None

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        samples = super()._get_samples(batch_inds, env=env)
        if self.bonus_fn is None:
            return samples
        with th.no_grad():
            bonus = self.bonus_fn(samples.next_observations).reshape(-1, 1)
        return samples._replace(rewards=samples.rewards + bonus)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.pop("bonus_fn", None)
        return state
