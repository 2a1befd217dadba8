"""Per-episode behavior embeddings z, appended to every observation of a VecEnv."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_sbd.common.latent_space import append_latent, append_latent_to_terminals, latent_observation_space, sample_prior


class LatentVecEnv(VecEnvWrapper):
    """
    Draws a behavior embedding z ~ N(0, I) for each env at every episode start, keeps it for the whole episode and
    appends it to the observations. When an env auto-resets, its ``terminal_observation`` carries the old z and the
    returned first observation of the next episode the new one. An observation or reward that is NaN or infinite is
    refused here, where it enters training, with the env and step that produced it.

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

    def get_rng_state(self) -> dict[str, Any]:
        """The state of the z generator (plain data: a checkpoint stores it so that a resumed run draws on)."""
        return dict(self._rng.bit_generator.state)

    def set_rng_state(self, state: dict[str, Any]) -> None:
        """Continue the z sequence from a state of :meth:`get_rng_state`."""
        self._rng.bit_generator.state = state

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        check_finite(obs, "observation", "reset()")  # type: ignore[arg-type]
        self.latents = sample_prior(self.num_envs, self.latent_dim, self._rng)
        return append_latent(obs, self.latents)  # type: ignore[arg-type]

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        check_step(obs, rewards, dones, infos)  # type: ignore[arg-type]
        append_latent_to_terminals(infos, dones, self.latents)
        if dones.any():
            self.latents[dones] = sample_prior(int(dones.sum()), self.latent_dim, self._rng)
        return append_latent(obs, self.latents), rewards, dones, infos  # type: ignore[arg-type]


def check_step(obs: np.ndarray, rewards: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
    """Refuse a VecEnv step whose observation, reward or terminal observation holds NaN or infinite values."""
    check_finite(obs, "observation", "step()")
    check_finite(rewards, "reward", "step()")
    for i in np.flatnonzero(dones):
        terminal = infos[i].get("terminal_observation")
        if terminal is not None and not np.isfinite(terminal).all():
            raise ValueError(f"The environment returned a NaN or infinite terminal observation (env index [{i}])")


def check_finite(values: np.ndarray, what: str, where: str) -> None:
    """
    Refuse a batch of env outputs that holds NaN or infinite values, naming the envs that produced them.

    :param values: observations or rewards, one row per env
    :param what: what they are (``"observation"``, ``"reward"``)
    :param where: the call that returned them (``"reset()"``, ``"step()"``)
    """
    if not np.isfinite(values).all():
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(values))[:, 0]})
        raise ValueError(f"The environment returned a NaN or infinite {what} from {where} (env index {bad})")
