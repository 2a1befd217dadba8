"""One line of training progress every tenth of a run, for scripts that would otherwise be silent for minutes."""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import TextIO

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback


class ProgressLog(BaseCallback):
    """
    Print a line at every ``fraction`` of ``learn()``'s steps: steps done, finished episodes, the training success
    rate (``info["is_success"]`` where the env reports it) and mean return (where a ``Monitor`` records it) of the
    last ``window`` episodes, and the time so far. Unlike SB3's ``progress_bar`` it writes whole lines, which read
    the same in a terminal, a log file and CI.

    :param fraction: share of the run between two lines, in (0, 1]
    :param prefix: text at the start of every line (e.g. the method's name)
    :param window: episodes behind the success rate and the mean return
    :param stream: where the lines go
    """

    def __init__(self, fraction: float = 0.1, prefix: str = "", window: int = 100, stream: TextIO | None = None) -> None:
        super().__init__()
        if not 0 < fraction <= 1:
            raise ValueError(f"fraction must be in (0, 1], got {fraction}")
        self.fraction = fraction
        self.prefix = prefix
        self.stream = stream
        self.episodes = 0
        self.successes: deque[bool] = deque(maxlen=window)
        self.returns: deque[float] = deque(maxlen=window)
        self._start = 0.0
        self._steps_at_start = 0
        self._total = 0
        self._interval = 1
        self._next = 0.0  # steps of this learn() at which the next line is due

    def _on_training_start(self) -> None:
        self._start = time.monotonic()
        self._steps_at_start = self.num_timesteps
        self._total = int(self.locals["total_timesteps"]) - self.num_timesteps
        self._interval = max(1, round(self._total * self.fraction))
        self._next = min(self._interval, self._total)

    def _on_step(self) -> bool:
        for done_, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
            if done_:
                self.episodes += 1
                if "is_success" in info:
                    self.successes.append(bool(info["is_success"]))
                if "episode" in info:
                    self.returns.append(float(info["episode"]["r"]))
        done = self.num_timesteps - self._steps_at_start
        if done >= self._next:
            print(self.line(done), file=self.stream or sys.stdout, flush=True)
            # on-policy learners may run past the total to finish a rollout: one line at the total, none after
            self._next = min((done // self._interval + 1) * self._interval, self._total) if done < self._total else math.inf
        return True

    def line(self, done: int) -> str:
        """The progress line after ``done`` steps of this ``learn()``."""
        parts = [f"{self.prefix}{done:,}/{self._total:,} steps", f"{self.episodes} episode{'' if self.episodes == 1 else 's'}"]
        if self.successes:
            parts.append(f"success {np.mean(self.successes):.2f} over the last {len(self.successes)}")
        if self.returns:
            parts.append(f"return {np.mean(self.returns):.1f}")
        parts.append(f"{time.monotonic() - self._start:.0f} s")
        return ", ".join(parts)


__all__ = ["ProgressLog"]
