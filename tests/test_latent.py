"""LatentVecEnv: z per episode, constant within it, redrawn across episodes and auto-resets."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env

from sb3_sbd.wrappers import LatentVecEnv, latent_observation_space


class ShortEnv(gym.Env):
    """Episodes of ``length`` steps; the observation is the step count."""

    def __init__(self, length: int = 3) -> None:
        self.observation_space = spaces.Box(-10.0, 10.0, (2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.length = length
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0, 1.0], dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.array([self.t, 1.0], dtype=np.float32), 0.0, self.t >= self.length, False, {}


def test_z_constant_within_episode_and_redrawn_across_resets():
    venv = LatentVecEnv(make_vec_env(lambda: ShortEnv(length=3), n_envs=2), latent_dim=4, seed=0)
    obs = venv.reset()
    assert obs.shape == (2, 6)
    first = obs[:, 2:].copy()
    assert not np.allclose(first[0], first[1]), "each env draws its own z"
    for _ in range(2):
        obs, _, dones, _ = venv.step(np.zeros((2, 1)))
        assert not dones.any()
        np.testing.assert_array_equal(obs[:, 2:], first)
    obs, _, dones, infos = venv.step(np.zeros((2, 1)))
    assert dones.all()
    for i in range(2):
        # the terminal observation ends the old episode with the old z, the reset observation has a new one
        np.testing.assert_array_equal(infos[i]["terminal_observation"][2:], first[i])
        assert infos[i]["terminal_observation"][0] == 3
        assert obs[i, 0] == 0
        assert not np.allclose(obs[i, 2:], first[i])
    np.testing.assert_array_equal(venv.latents, obs[:, 2:])


def test_explicit_reset_redraws_z():
    venv = LatentVecEnv(make_vec_env(ShortEnv, n_envs=1), latent_dim=3, seed=1)
    z1 = venv.reset()[0, 2:].copy()
    z2 = venv.reset()[0, 2:]
    assert not np.allclose(z1, z2)


def test_seed_makes_z_reproducible():
    draws = []
    for _ in range(2):
        venv = LatentVecEnv(make_vec_env(ShortEnv, n_envs=1), latent_dim=3)
        venv.seed(7)
        draws.append(venv.reset()[0, 2:])
    np.testing.assert_array_equal(draws[0], draws[1])


def test_z_statistics_follow_standard_normal():
    venv = LatentVecEnv(make_vec_env(lambda: ShortEnv(length=1), n_envs=4), latent_dim=5, seed=3)
    venv.reset()
    zs = [venv.step(np.zeros((4, 1)))[0][:, 2:] for _ in range(500)]
    zs = np.concatenate(zs)
    assert abs(zs.mean()) < 0.05
    assert abs(zs.std() - 1.0) < 0.05


@pytest.mark.parametrize("latent_dim", [0, -2, 2.5, "5"])
def test_bad_latent_dim(latent_dim):
    with pytest.raises(ValueError, match="latent_dim"):
        latent_observation_space(spaces.Box(-1, 1, (3,)), latent_dim)


def test_unconditionable_observation_space():
    with pytest.raises(ValueError, match="flat Box"):
        latent_observation_space(spaces.Discrete(3), 5)
    with pytest.raises(ValueError, match="flat Box"):
        latent_observation_space(spaces.Box(0, 1, (4, 4)), 5)
