"""Running observation normalisation inside a policy, as the SAC-SBD reference implementation does it."""

from __future__ import annotations

import numpy as np
import torch as th
from torch import nn

#: The reference's settings (``rl/config.py``: ``clip_obs``, ``clip_range``; ``rl/normalizer.py``: ``eps``).
OBS_CLIP, NORMALIZED_CLIP, STD_FLOOR = 200.0, 5.0, 1e-2


class ObservationNormalizer(nn.Module):
    """
    Per-feature running mean and standard deviation of observations: ``normalize(x)`` clips ``x`` to
    ``+-obs_clip``, subtracts the mean, divides by the std and clips the result to ``+-normalized_clip``.

    The statistics follow the reference's rule (``rl/normalizer.py`` of clvrai/coordination): sums of the clipped
    observations and of their squares and a count that starts at 1 (one phantom all-zero observation), mean =
    sum / count, std = sqrt(max(std_floor^2, sumsq / count - mean^2)); before the first :meth:`update` the mean is
    0 and the std 1. The sums are kept in float64 (the reference: float32, which loses the variance of features
    whose mean is far larger than their spread). Finished episodes are first added to pending sums
    (:meth:`add_pending`) and enter the statistics when the owner calls :meth:`apply_pending` (the reference updates
    its normaliser after the update that follows the episode). All are buffers, so the owner's ``state_dict``
    carries them, pending sums included.

    :param size: number of features
    :param obs_clip: bound applied to raw observations, before the statistics and before normalising
    :param normalized_clip: bound applied to normalised observations
    :param std_floor: smallest standard deviation (features that do not vary are not blown up)
    """

    sum: th.Tensor
    sumsq: th.Tensor
    count: th.Tensor
    mean: th.Tensor
    std: th.Tensor
    pending_sum: th.Tensor
    pending_sumsq: th.Tensor
    pending_count: th.Tensor

    def __init__(
        self, size: int, obs_clip: float = OBS_CLIP, normalized_clip: float = NORMALIZED_CLIP, std_floor: float = STD_FLOOR
    ) -> None:
        super().__init__()
        if size < 1:
            raise ValueError(f"ObservationNormalizer needs at least one feature, got size={size}")
        if not (obs_clip > 0 and normalized_clip > 0 and std_floor > 0):
            raise ValueError(
                f"obs_clip, normalized_clip and std_floor must be > 0, got {obs_clip}, {normalized_clip}, {std_floor}"
            )
        self.size = int(size)
        self.obs_clip = float(obs_clip)
        self.normalized_clip = float(normalized_clip)
        self.std_floor = float(std_floor)
        self.register_buffer("sum", th.zeros(size, dtype=th.float64))
        self.register_buffer("sumsq", th.zeros(size, dtype=th.float64))
        self.register_buffer("count", th.ones((), dtype=th.float64))
        self.register_buffer("mean", th.zeros(size))
        self.register_buffer("std", th.ones(size))
        self.register_buffer("pending_sum", th.zeros(size, dtype=th.float64))
        self.register_buffer("pending_sumsq", th.zeros(size, dtype=th.float64))
        self.register_buffer("pending_count", th.zeros((), dtype=th.float64))

    def forward(self, observations: th.Tensor) -> th.Tensor:
        """The normalised observations (any leading batch shape)."""
        clipped = observations.clamp(-self.obs_clip, self.obs_clip)
        return ((clipped - self.mean) / self.std).clamp(-self.normalized_clip, self.normalized_clip)

    def clip_raw(self, observations: np.ndarray) -> np.ndarray:
        """Raw observations clipped as the statistics see them."""
        return np.clip(observations, -self.obs_clip, self.obs_clip)

    @th.no_grad()
    def add_pending(self, total: np.ndarray, total_sq: np.ndarray, count: float) -> None:
        """
        Add observations to the pending sums (they do not change the normalisation yet).

        :param total: sum of observations clipped with :meth:`clip_raw`, shape (size,)
        :param total_sq: sum of their squares, shape (size,)
        :param count: how many observations the sums hold
        """
        self.pending_sum += th.as_tensor(total, dtype=th.float64, device=self.sum.device)
        self.pending_sumsq += th.as_tensor(total_sq, dtype=th.float64, device=self.sum.device)
        self.pending_count += float(count)

    @th.no_grad()
    def apply_pending(self) -> None:
        """Move the pending sums into the statistics and recompute mean and std (nothing pending: no change)."""
        if self.pending_count.item() == 0:
            return
        pairs = ((self.sum, self.pending_sum), (self.sumsq, self.pending_sumsq), (self.count, self.pending_count))
        for total, pending in pairs:
            total += pending
            pending.zero_()
        mean = self.sum / self.count
        variance = (self.sumsq / self.count - mean.square()).clamp(min=self.std_floor**2)
        self.mean.copy_(mean)
        self.std.copy_(variance.sqrt())

    def extra_repr(self) -> str:
        clips = f"obs_clip={self.obs_clip}, normalized_clip={self.normalized_clip}"
        return f"size={self.size}, {clips}, std_floor={self.std_floor}"


class EpisodeSums:
    """
    Sums of the (clipped) observations of each env's episode in progress; a finished episode goes to the
    normaliser's pending sums (the reference updates its normaliser with whole finished episodes).

    :param n_envs: number of envs
    :param normalizer: the normaliser that receives finished episodes
    """

    def __init__(self, n_envs: int, normalizer: ObservationNormalizer) -> None:
        self.normalizer = normalizer
        self.total = np.zeros((n_envs, normalizer.size))
        self.total_sq = np.zeros((n_envs, normalizer.size))
        self.count = np.zeros(n_envs)

    def add(self, observations: np.ndarray) -> None:
        """One raw observation per env, shape (n_envs, size)."""
        clipped = self.normalizer.clip_raw(observations)
        self.total += clipped
        self.total_sq += np.square(clipped)
        self.count += 1

    def finish(self, env: int, last_observation: np.ndarray | None) -> None:
        """End env ``env``'s episode, with the raw observation it ended in (if known)."""
        total, total_sq, count = self.total[env], self.total_sq[env], self.count[env]
        if last_observation is not None:
            clipped = self.normalizer.clip_raw(last_observation)
            total, total_sq, count = total + clipped, total_sq + np.square(clipped), count + 1
        self.normalizer.add_pending(total, total_sq, count)
        self.total[env] = self.total_sq[env] = 0.0
        self.count[env] = 0
