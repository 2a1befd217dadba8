"""The diversity bonus of skill behavior diversification, added to the reward at collection time."""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_sbd.policies.discriminator import Discriminator


def diversity_bonus(discriminator: Discriminator, observations: th.Tensor, coef: float) -> th.Tensor:
    """
    ``coef * (log q_phi(z | s) - log p(z))`` for observations that end with z (as ``LatentVecEnv`` emits them).

    :param discriminator: q_phi
    :param observations: batch of observations with z appended, shape (n, state_dim + latent_dim)
    :param coef: the diversity coefficient lambda_2
    :return: one bonus per row, shape (n,)
    """
    states, z = observations[..., : discriminator.state_dim], observations[..., discriminator.state_dim :]
    return coef * discriminator.bonus(states, z)


class DiversityReward(VecEnvWrapper):
    """
    Adds the diversity bonus ``coef * (log q_phi(z | s') - log p(z))`` to every reward, using the discriminator as
    it is when the step is taken, the way the paper's reference implementation does. s' is the observation the
    step leads to (the terminal observation when an episode ends). The bonus of each step is also put in
    ``info["diversity_bonus"]``; a ``Monitor`` below this wrapper still reports the environment's own return.

    :param venv: a VecEnv whose observations end with z (wrap it in ``LatentVecEnv`` first)
    :param discriminator: q_phi; it is read at every step, so training it changes the bonus from then on
    :param coef: the diversity coefficient lambda_2
    """

    def __init__(self, venv: VecEnv, discriminator: Discriminator, coef: float) -> None:
        super().__init__(venv)
        expected = discriminator.state_dim + discriminator.latent_dim
        shape = venv.observation_space.shape
        if shape != (expected,):
            raise ValueError(
                f"DiversityReward expects observations of shape ({expected},) = state {discriminator.state_dim} + "
                f"z {discriminator.latent_dim}, got {shape}: wrap the env in LatentVecEnv with the same latent_dim"
            )
        self.discriminator = discriminator
        self.coef = float(coef)

    def reset(self) -> np.ndarray:
        return self.venv.reset()  # type: ignore[return-value]

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        next_obs = np.array(obs, dtype=np.float32)
        for i in np.flatnonzero(dones):
            if infos[i].get("terminal_observation") is not None:
                next_obs[i] = infos[i]["terminal_observation"]
        device = next(self.discriminator.parameters()).device
        with th.no_grad():
            bonus = diversity_bonus(self.discriminator, th.as_tensor(next_obs, device=device), self.coef).cpu().numpy()
        for info, b in zip(infos, bonus, strict=True):
            info["diversity_bonus"] = float(b)
        return obs, rewards + bonus.astype(rewards.dtype), dones, infos  # type: ignore[return-value]
