"""The z helpers of common.latent_space, and LatentVecEnv: z per episode, constant within it, redrawn across episodes."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env

from sb3_sbd.common.latent_env import LatentVecEnv
from sb3_sbd.common.latent_space import (
    agent_latent,
    append_latent,
    latent_observation_space,
    latent_state,
    sample_prior,
    split_latent,
)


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


@pytest.mark.parametrize("latent_dim", [-2, 2.5, "5", True])
def test_bad_latent_dim(latent_dim):
    with pytest.raises(ValueError, match="latent_dim"):
        latent_observation_space(spaces.Box(-1, 1, (3,)), latent_dim)


def test_unconditionable_observation_space():
    with pytest.raises(ValueError, match="flat Box"):
        latent_observation_space(spaces.Discrete(3), 5)
    with pytest.raises(ValueError, match="flat Box"):
        latent_observation_space(spaces.Box(0, 1, (4, 4)), 5)


def test_append_and_split_are_inverse_for_numpy_and_torch():
    obs = np.arange(6, dtype=np.float64).reshape(2, 3)
    z = np.full((2, 2), 0.5, dtype=np.float32)
    joined = append_latent(obs, z)
    assert joined.dtype == np.float32 and joined.shape == (2, 5)
    assert append_latent(obs[0], z[0], np.float64).dtype == np.float64
    for batch in (joined, th.as_tensor(joined)):
        state, latent = split_latent(batch, 2)
        np.testing.assert_array_equal(np.asarray(state), obs)
        np.testing.assert_array_equal(np.asarray(latent), z)


def test_no_latent_leaves_observations_as_they_are():
    box = spaces.Box(-2.0, 3.0, (3,), dtype=np.float64)
    space = latent_observation_space(box, 0)
    assert space.shape == (3,) and space.dtype == np.float32
    np.testing.assert_array_equal(space.low, box.low)
    np.testing.assert_array_equal(space.high, box.high)
    obs = np.arange(6, dtype=np.float32).reshape(2, 3)
    joined = append_latent(obs, np.zeros((2, 0)))
    np.testing.assert_array_equal(joined, obs)
    state, latent = split_latent(joined, 0)
    np.testing.assert_array_equal(state, obs)
    assert latent.shape == (2, 0)


def test_agent_latent_is_each_agents_block():
    z = np.arange(6)
    assert [z[agent_latent(i, 3)].tolist() for i in range(2)] == [[0, 1, 2], [3, 4, 5]]


def test_latent_state_keeps_given_z_and_draws_where_an_episode_starts():
    np.random.seed(0)
    drawn = latent_state(None, None, 3, 2)
    np.random.seed(0)  # drawn with NumPy's global generator, as predict draws
    np.testing.assert_array_equal(drawn, sample_prior(3, 2))
    kept = latent_state(drawn, np.array([False, True, False]), 3, 2)
    np.testing.assert_array_equal(kept[[0, 2]], drawn[[0, 2]])
    assert not np.allclose(kept[1], drawn[1]) and kept is not drawn
    with pytest.raises(ValueError, match="must hold 3 x latent_dim=2"):
        latent_state(np.zeros(4), None, 3, 2)


def test_sample_prior_with_a_generator_is_reproducible():
    a = sample_prior(4, 3, np.random.default_rng(5))
    b = sample_prior(4, 3, np.random.default_rng(5))
    assert a.dtype == np.float32 and a.shape == (4, 3)
    np.testing.assert_array_equal(a, b)
