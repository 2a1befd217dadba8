"""The diversity bonus and the discriminator that gives it."""

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from torch.distributions import Independent, Normal

from sb3_sbd import SACSBD
from sb3_sbd.policies import Discriminator
from sb3_sbd.wrappers import DiversityReward, LatentVecEnv, diversity_bonus


def hand_bonus(disc: Discriminator, states: th.Tensor, z: th.Tensor, coef: float) -> th.Tensor:
    mean, log_std = disc(states)
    log_q = Independent(Normal(mean, log_std.exp()), 1).log_prob(z).clamp(-20, 20)
    log_p = Independent(Normal(th.zeros_like(z), th.ones_like(z)), 1).log_prob(z).clamp(-20, 20)
    return coef * (log_q - log_p)


def test_bonus_matches_hand_computation():
    th.manual_seed(0)
    disc = Discriminator(state_dim=3, latent_dim=5)
    states, z = th.randn(64, 3), th.randn(64, 5)
    got = diversity_bonus(disc, th.cat([states, z], dim=1), coef=0.1)
    np.testing.assert_allclose(got.detach().numpy(), hand_bonus(disc, states, z, 0.1).detach().numpy(), rtol=1e-5, atol=1e-6)


def test_log_prob_clamps():
    disc = Discriminator(state_dim=2, latent_dim=5)
    with th.no_grad():
        disc.head.weight.zero_()
        disc.head.bias.copy_(th.tensor([0.0] * 5 + [-10.0] * 5))  # sigma = e^-10: far-off z is very unlikely
    bonus = disc.bonus(th.zeros(1, 2), th.full((1, 5), 3.0))
    assert bonus.item() >= -40.0  # each log-density clamped to [-20, 20]
    assert disc.log_prob(th.zeros(1, 2), th.full((1, 5), 3.0)).item() < -1e6


def test_wrapper_adds_bonus_of_next_observation():
    th.manual_seed(1)
    venv = LatentVecEnv(make_vec_env("Pendulum-v1", n_envs=2, seed=0), latent_dim=5, seed=0)
    disc = Discriminator(3, 5)
    env = DiversityReward(venv, disc, coef=0.5)
    plain = LatentVecEnv(make_vec_env("Pendulum-v1", n_envs=2, seed=0), latent_dim=5, seed=0)
    env.reset()
    plain.reset()
    actions = np.zeros((2, 1), dtype=np.float32)
    obs, rewards, _, infos = env.step(actions)
    obs_plain, rewards_plain, _, _ = plain.step(actions)
    np.testing.assert_array_equal(obs, obs_plain)
    expected = hand_bonus(disc, th.as_tensor(obs[:, :3]), th.as_tensor(obs[:, 3:]), 0.5).detach().numpy()
    np.testing.assert_allclose(rewards - rewards_plain, expected, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose([info["diversity_bonus"] for info in infos], expected, rtol=1e-4, atol=1e-5)


def test_wrapper_refuses_mismatched_discriminator():
    venv = LatentVecEnv(make_vec_env("Pendulum-v1", n_envs=1), latent_dim=5)
    try:
        DiversityReward(venv, Discriminator(4, 5), coef=0.1)
    except ValueError as e:
        assert "LatentVecEnv" in str(e)
    else:
        raise AssertionError("a discriminator of the wrong input size must be refused")


def test_discriminator_input_size_checked():
    disc = Discriminator(3, 5)
    try:
        disc(th.zeros(2, 4))
    except ValueError as e:
        assert "expected the observation size 3" in str(e)
    else:
        raise AssertionError("wrong input size must raise")


def test_discriminator_learns_when_states_reveal_z():
    """Fill the replay buffer with transitions whose states depend on z: the log-likelihood must rise."""
    model = SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=2, diversity_coef=0.1, seed=0, learning_rate=3e-3)
    model.set_logger(configure(None, []))
    rng = np.random.default_rng(0)
    for _ in range(2000):
        z = rng.standard_normal(2).astype(np.float32)
        state = np.array([z[0], z[1], 0.0], dtype=np.float32) + 0.05 * rng.standard_normal(3).astype(np.float32)
        obs = np.concatenate([state, z])[None]
        model.replay_buffer.add(obs, obs, np.zeros((1, 1)), np.zeros(1), np.zeros(1), [{}])
    model._train_discriminator(1, 1024)
    before = model.logger.name_to_value["train/discriminator_log_likelihood"]
    model._train_discriminator(300, 256)
    after = model.logger.name_to_value["train/discriminator_log_likelihood"]
    assert before < -2.0
    assert after > before + 3.0
