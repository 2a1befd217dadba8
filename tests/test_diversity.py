"""The diversity bonus and the discriminator that gives it."""

import math

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure
from torch.distributions import Independent, Normal

from sb3_sbd import SACSBD
from sb3_sbd.sac_sbd import Discriminator
from sb3_sbd.sac_sbd.discriminator import gaussian_log_prob, gaussian_parameters, prior_log_prob


def hand_bonus(disc: Discriminator, states: th.Tensor, z: th.Tensor, coef: float) -> th.Tensor:
    mean, log_std = disc(states)
    log_q = Independent(Normal(mean, log_std.exp()), 1).log_prob(z).clamp(-20, 20)
    log_p = Independent(Normal(th.zeros_like(z), th.ones_like(z)), 1).log_prob(z).clamp(-20, 20)
    return coef * (log_q - log_p)


def test_bonus_matches_hand_computation():
    th.manual_seed(0)
    disc = Discriminator(state_dim=3, latent_dim=5)
    states, z = th.randn(64, 3), th.randn(64, 5)
    got = 0.1 * disc.bonus(states, z)
    np.testing.assert_allclose(got.detach().numpy(), hand_bonus(disc, states, z, 0.1).detach().numpy(), rtol=1e-5, atol=1e-6)


def test_log_densities_equal_the_formulas_they_replace():
    """Within 1e-6 of the closed forms written before they had one home (torch prior, torch q_phi, NumPy q_phi)."""
    gen = th.Generator().manual_seed(0)
    z = 3 * th.randn(256, 5, generator=gen)
    mean, log_std = gaussian_parameters(th.randn(256, 10, generator=gen) * 6)
    old_prior = -0.5 * (z.pow(2) + math.log(2 * math.pi)).sum(dim=-1)
    th.testing.assert_close(prior_log_prob(z), old_prior, rtol=1e-6, atol=1e-6)
    th.testing.assert_close(
        prior_log_prob(z), Independent(Normal(th.zeros(5), th.ones(5)), 1).log_prob(z), rtol=1e-6, atol=1e-6
    )
    got = gaussian_log_prob(z, mean, log_std)
    th.testing.assert_close(got, Independent(Normal(mean, log_std.exp()), 1).log_prob(z), rtol=1e-6, atol=1e-6)
    z64, mean64, log_std64 = (t.double().numpy() for t in (z, mean, log_std))
    old_numpy = (-0.5 * ((z64 - mean64) / np.exp(log_std64)) ** 2 - log_std64 - 0.5 * np.log(2 * np.pi)).sum(axis=-1)
    np.testing.assert_allclose(gaussian_log_prob(*map(th.from_numpy, (z64, mean64, log_std64))).numpy(), old_numpy, rtol=1e-12)
    np.testing.assert_allclose(got.double().numpy(), old_numpy, rtol=1e-6)
    assert log_std.min() == -10.0 and log_std.max() == 2.0, "the clamp of the reference's log-std bounds"


def test_policy_bonus_reads_the_normalised_state_and_the_raw_z():
    model = SACSBD("MlpPolicy", "Pendulum-v1", seed=0)
    normalizer = model.policy.obs_normalizer
    rng = np.random.default_rng(0)
    seen = 3.0 + 2.0 * rng.standard_normal((500, 8))
    normalizer.add_pending(seen.sum(0), np.square(seen).sum(0), len(seen))
    normalizer.apply_pending()
    obs = th.as_tensor(rng.standard_normal((32, 8)), dtype=th.float32)
    states = ((obs[:, :3] - normalizer.mean[:3]) / normalizer.std[:3]).clamp(-5, 5)
    expected = hand_bonus(model.discriminator, states, obs[:, 3:], 0.5)
    got = model.policy.diversity_bonus(obs, 0.5)
    np.testing.assert_allclose(got.detach().numpy(), expected.detach().numpy(), rtol=1e-5, atol=1e-6)
    raw_states = hand_bonus(model.discriminator, obs[:, :3], obs[:, 3:], 0.5)
    assert not th.allclose(got, raw_states), "the statistics moved, so normalising changes the bonus"


def test_log_prob_clamps():
    disc = Discriminator(state_dim=2, latent_dim=5)
    with th.no_grad():
        disc.head.weight.zero_()
        disc.head.bias.copy_(th.tensor([0.0] * 5 + [-10.0] * 5))  # sigma = e^-10: far-off z is very unlikely
    bonus = disc.bonus(th.zeros(1, 2), th.full((1, 5), 3.0))
    assert bonus.item() >= -40.0  # each log-density clamped to [-20, 20]
    assert disc.log_prob(th.zeros(1, 2), th.full((1, 5), 3.0)).item() < -1e6


def test_discriminator_input_size_checked():
    disc = Discriminator(3, 5)
    try:
        disc(th.zeros(2, 4))
    except ValueError as e:
        assert "expected the observation size 3" in str(e)
    else:
        raise AssertionError("wrong input size must raise")


@pytest.mark.parametrize("bonus_on", ["state", "next_state"])
def test_discriminator_learns_from_the_state_it_is_told_to_read(bonus_on):
    """
    A replay buffer whose s_t reveal z and whose s' do not: trained inside SAC's update, the discriminator's
    log-likelihood rises when it reads s_t, and not when it reads s'.
    """
    model = SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=2, bonus_on=bonus_on, seed=0, learning_rate=3e-3)
    model.set_logger(configure(None, []))
    rng = np.random.default_rng(0)
    for _ in range(2000):
        z = rng.standard_normal(2).astype(np.float32)
        state = np.array([z[0], z[1], 0.0], dtype=np.float32) + 0.05 * rng.standard_normal(3).astype(np.float32)
        next_state = rng.standard_normal(3).astype(np.float32)
        obs, next_obs = np.concatenate([state, z])[None], np.concatenate([next_state, z])[None]
        model.replay_buffer.add(obs, next_obs, np.zeros((1, 1)), np.zeros(1), np.zeros(1), [{}])
    model.train(1, 1024)
    before = model.logger.name_to_value["train/discriminator_log_likelihood"]
    model.train(300, 256)
    after = model.logger.name_to_value["train/discriminator_log_likelihood"]
    assert before < -2.0
    if bonus_on == "state":
        assert after > before + 3.0
    else:
        assert after < before + 1.0, "s' carries no information on z"
