"""Per-episode behavior embeddings z, appended to every observation of a VecEnv."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_sbd.latent_space import latent_observation_space


class LatentVecEnv(VecEnvWrapper):
    """
    Draws a behavior embedding z ~ N(0, I) for each env at every episode start, keeps it for the whole episode and
    appends it to the observations. When an env auto-resets, its ``terminal_observation`` carries the old z and the
    returned first observation of the next episode the new one.

    :param venv: the vectorized environment, with a flat Box observation space
    :param latent_dim: size of z
    :param seed: seed of the z generator (``seed()`` re-seeds it too)
    """

    def __init__(self, venv: VecEnv, latent_dim: int, seed: int | None = None) -> None:
        super().__init__(venv, observation_space=latent_observation_space(venv.observation_space, latent_dim))
        self.latent_dim = latent_dim
        self._rng = np.random.default_rng(seed)
        self.latents = np.zeros((self.num_envs, latent_dim), dtype=np.float32)

    def seed(self, seed: int | None = None):  # type: ignore[override]
        self._rng = np.random.default_rng(seed)
        return self.venv.seed(seed)

    def _draw(self, n: int) -> np.ndarray:
        return self._rng.standard_normal((n, self.latent_dim)).astype(np.float32)

    def _with_latents(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([obs.astype(np.float32, copy=False), self.latents], axis=-1)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.latents = self._draw(self.num_envs)
        return self._with_latents(obs)  # type: ignore[arg-type]

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            terminal = infos[i].get("terminal_observation")
            if terminal is not None:
                infos[i]["terminal_observation"] = np.concatenate([terminal.astype(np.float32), self.latents[i]])
        if dones.any():
            self.latents[dones] = self._draw(int(dones.sum()))
        return self._with_latents(obs), rewards, dones, infos  # type: ignore[arg-type]
