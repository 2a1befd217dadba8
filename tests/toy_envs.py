"""Small environments for the composition tests: a one-step hybrid bandit and a two-agent point-mass task."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import register, registry
from stable_baselines3.common.callbacks import BaseCallback

from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.envs.agents import AgentLayout


class HybridBandit(gym.Env):
    """
    One-step task on a :class:`HybridBox`: the context c (one-hot, 2 values) decides the rewarded skill of each
    agent (agent 0: skill c of 2, agent 1: skill c + 1 of 3) and the target of every embedding entry (2c - 1).
    Reward ``1[s0 ok] + 1[s1 ok] - 0.5 * mean((z - target)^2)``: about -0.2 for a random policy, 2 at best.
    """

    def __init__(self) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, (2,), dtype=np.float32)
        self.action_space = HybridBox(skill_counts=(2, 3), latent_dim=2)
        self._context = 0

    def _obs(self) -> np.ndarray:
        return np.eye(2, dtype=np.float32)[self._context]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._context = int(self.np_random.integers(2))
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        skills, latents = self.action_space.split(action)
        target = 2.0 * self._context - 1.0
        reward = float(skills[0] == self._context) + float(skills[1] == self._context + 1)
        reward -= 0.5 * float(np.mean((latents - target) ** 2))
        return self._obs(), reward, True, False, {"is_success": bool(reward > 1.5)}


class PointReach(gym.Env):
    """
    One point mass in the plane moves (0.1 x action per step) to a goal. Observation ``[position, goal]``.
    The single-agent primitive env of :class:`TwoPointReach`.

    :param max_steps: episode length (truncation)
    """

    def __init__(self, max_steps: int = 20) -> None:
        self.observation_space = spaces.Box(-2.0, 2.0, (4,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.max_steps = max_steps
        self._pos = np.zeros(2)
        self._goal = np.zeros(2)
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._pos = self.np_random.uniform(-1, 1, 2)
        self._goal = self.np_random.uniform(-1, 1, 2)
        self._t = 0
        return self._obs(), {}

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._pos, self._goal]).astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._pos = np.clip(self._pos + 0.1 * np.clip(action, -1, 1), -2, 2)
        self._t += 1
        distance = float(np.linalg.norm(self._pos - self._goal))
        return self._obs(), -distance, False, self._t >= self.max_steps, {"is_success": distance < 0.1}


class TwoPointReach(gym.Env):
    """
    Two point masses ``"a"`` and ``"b"``, each with its own goal; success when both are within 0.1 of their goals.

    The layout is deliberately scrambled so that a wrapper that assumes contiguous slices fails: the observation is
    ``[pos_b, pos_a, goal_a, goal_b]`` and the action ``[action_b, action_a]``. The reward of step t is
    ``-(d_a + d_b) + 100 t`` so that sums over intervals are recognisable.

    :param max_steps: episode length (truncation)
    :param terminate_at: end the episode (terminated) after this many steps
    :param render_mode: ``"rgb_array"`` draws the two points and goals on a small image
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, max_steps: int = 20, terminate_at: int | None = None, render_mode: str | None = None) -> None:
        self.observation_space = spaces.Box(-2.0, 2.0, (8,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
        self.agents = (
            AgentLayout("a", obs_indices=[2, 3, 4, 5], action_indices=[2, 3]),
            AgentLayout("b", obs_indices=[0, 1, 6, 7], action_indices=[0, 1]),
        )
        self.max_steps = max_steps
        self.terminate_at = terminate_at
        self.render_mode = render_mode
        self._pos = np.zeros((2, 2))
        self._goal = np.zeros((2, 2))
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._pos = self.np_random.uniform(-1, 1, (2, 2))
        self._goal = self.np_random.uniform(-1, 1, (2, 2))
        self._t = 0
        return self._obs(), {}

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._pos[1], self._pos[0], self._goal[0], self._goal[1]]).astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.clip(np.asarray(action, dtype=np.float64), -1, 1)
        self._pos = np.clip(self._pos + 0.1 * np.stack([action[2:4], action[0:2]]), -2, 2)
        self._t += 1
        distances = np.linalg.norm(self._pos - self._goal, axis=1)
        reward = -float(distances.sum()) + 100.0 * self._t
        terminated = self.terminate_at is not None and self._t >= self.terminate_at
        info = {"is_success": bool(np.all(distances < 0.1)), "t": self._t}
        return self._obs(), reward, terminated, self._t >= self.max_steps, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        image = np.full((64, 64, 3), 255, dtype=np.uint8)
        for points, color in ((self._goal, (0, 160, 0)), (self._pos, (200, 0, 0))):
            for x, y in points:
                col, row = (np.clip([(x + 2) * 16, (2 - y) * 16], 1, 62)).astype(int)
                image[row - 1 : row + 2, col - 1 : col + 2] = color
        return image


class Poisoned(PointReach):
    """PointReach whose observation (``what="obs"``) or reward (``"reward"``) turns ``value`` (NaN, inf) at step ``at``."""

    def __init__(self, what: str, value: float, at: int = 3) -> None:
        super().__init__()
        self.what, self.value, self.at = what, value, at

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if self._t == self.at:
            obs, reward = (obs * self.value, reward) if self.what == "obs" else (obs, self.value)
        return obs, reward, terminated, truncated, info


class StopAt(BaseCallback):
    """Stops learn() after ``steps`` env steps, as an interrupted run."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        return self.num_timesteps < self.steps


def register_toy_envs() -> None:
    """Register ``TwoPointReach-v0`` and ``PointReach-v0`` (used through ``tests.toy_envs:TwoPointReach-v0``)."""
    for env_id, entry_point in (("TwoPointReach-v0", TwoPointReach), ("PointReach-v0", PointReach)):
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point)


register_toy_envs()
