"""The held-out diversity measures: what z does on fresh episodes, with other z and other starts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from toy_envs import PointReach

from sb3_sbd import SACSBD
from sb3_sbd.analysis.diversity import HeldOutDiversityCallback, fit_readout, held_out_diversity, probe, z_variance_share
from sb3_sbd.composition import FrozenPrimitive

LATENT_DIM = 5


class LastAction(gym.Env):
    """Twenty steps; the observation is the last action and two numbers drawn at the reset (the start state)."""

    observation_space = spaces.Box(-np.inf, np.inf, (4,), dtype=np.float64)
    action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._start, self._t = self.np_random.normal(size=2), 0
        return np.concatenate([np.zeros(2), self._start]), {}

    def step(self, action):
        self._t += 1
        return np.concatenate([np.asarray(action, dtype=np.float64), self._start]), 0.0, False, self._t >= 20, {}


def last_action_primitive(z_weight: float) -> FrozenPrimitive:
    """A primitive whose action is a fixed function of z (its weight ``z_weight``) and of the observation."""
    rng = np.random.default_rng(0)
    env = LastAction()
    hidden = np.concatenate([rng.normal(size=(16, 4)) * 0.1, rng.normal(size=(16, LATENT_DIM)) * z_weight], axis=1)
    weights = [(hidden, np.zeros(16)), (rng.normal(size=(2, 16)) * 0.1, np.zeros(2))]
    return FrozenPrimitive(weights, env.observation_space, env.action_space, LATENT_DIM, "ReLU")


def test_variance_share_of_z_alone_start_alone_and_noise() -> None:
    rng = np.random.default_rng(0)
    by_z = np.repeat(rng.normal(size=(6, 1, 2)), 4, axis=1)
    by_start = np.repeat(rng.normal(size=(1, 4, 2)), 6, axis=0)
    assert z_variance_share(by_z) == pytest.approx(1.0)
    assert z_variance_share(by_start) == pytest.approx(0.0, abs=1e-12)
    assert z_variance_share(np.zeros((6, 4, 2))) == 0.0
    noise = [z_variance_share(rng.normal(size=(8, 4, 1))) for _ in range(400)]
    assert np.mean(noise) == pytest.approx(7 / 31, abs=0.03)  # the chance level the measure reports


def test_readout_recovers_z_from_states_that_carry_it_and_claims_nothing_otherwise() -> None:
    rng = np.random.default_rng(1)
    z = np.repeat(rng.normal(size=(30, LATENT_DIM)), 50, axis=0)
    groups = np.repeat(np.arange(30), 50)
    carrying = np.concatenate([z + 0.1 * rng.normal(size=z.shape), rng.normal(size=(len(z), 3))], axis=1)
    blind = rng.normal(size=(len(z), 8))
    new_z = np.repeat(rng.normal(size=(10, LATENT_DIM)), 50, axis=0)
    new_carrying = np.concatenate([new_z + 0.1 * rng.normal(size=new_z.shape), rng.normal(size=(len(new_z), 3))], axis=1)
    assert fit_readout(carrying, z, groups, iterations=600)(new_carrying, new_z).mean() > 3.0
    assert fit_readout(blind, z, groups, iterations=600)(rng.normal(size=(len(new_z), 8)), new_z).mean() <= 0.05


def test_held_out_diversity_tells_a_steering_z_from_an_ignored_one() -> None:
    steering = held_out_diversity(
        last_action_primitive(0.5), LastAction(), n_latents=4, n_starts=3, n_fit_episodes=60, readout_iterations=600
    )
    ignored = held_out_diversity(
        last_action_primitive(0.0), LastAction(), n_latents=4, n_starts=3, n_fit_episodes=60, readout_iterations=600
    )
    assert steering.readout_nats > 0.5
    assert ignored.readout_nats == 0.0  # the read-out falls back to the prior on unseen z
    assert steering.discriminator_bonus is None  # no discriminator shipped with these primitives
    assert steering.steps == (60 * 20, 4 * 3 * 20)
    assert steering.z_variance_share_chance == pytest.approx(3 / 11)
    assert set(steering.as_dict()) >= {"readout_nats", "z_variance_share", "discriminator_bonus"}


def test_held_out_diversity_refuses_grids_too_small() -> None:
    with pytest.raises(ValueError, match="n_latents >= 2"):
        held_out_diversity(last_action_primitive(1.0), LastAction(), n_latents=1)


def test_a_primitive_without_z_has_no_z_to_measure_and_the_callback_stays_idle() -> None:
    model = SACSBD("MlpPolicy", PointReach(), latent_dim=0, diversity_coef=0.0, batch_size=32, seed=0, gradient_steps=1)
    callback = HeldOutDiversityCallback(PointReach(), eval_freq=100, n_latents=2, n_starts=2, n_fit_episodes=5)
    with pytest.warns(UserWarning, match=r"latent_dim 0 \(no behavior embedding z\), so there is no z to measure"):
        model.learn(210, callback=callback)
    assert callback.idle and callback.last is None
    assert not [key for key in model.logger.name_to_value if key.startswith("diversity/")]
    primitive = FrozenPrimitive.from_model(model)
    for measure in (held_out_diversity, probe):
        with pytest.raises(ValueError, match=f"{measure.__name__} measures .* latent_dim 0: .* no z to measure"):
            measure(primitive, PointReach())


def test_callback_logs_the_measures_during_training() -> None:
    model = SACSBD("MlpPolicy", PointReach(), batch_size=32, seed=0, train_freq=(1, "episode"), gradient_steps=5)
    logged: dict[str, float] = {}
    callback = HeldOutDiversityCallback(
        PointReach(), eval_freq=100, n_latents=2, n_starts=2, n_fit_episodes=5, readout_iterations=100
    )
    model.learn(210, callback=callback)
    assert callback.last is not None  # measured during training
    record = model.logger.record
    model.logger.record = lambda key, value, exclude=None: logged.update({key: value})  # type: ignore[method-assign]
    result = callback.measure()
    model.logger.record = record  # type: ignore[method-assign]
    assert callback.last is result
    assert result.discriminator_bonus is not None and np.isfinite(result.discriminator_bonus)
    assert {"diversity/discriminator_bonus", "diversity/readout_nats", "diversity/z_share_chance"} <= logged.keys()
    with pytest.raises(ValueError, match="eval_freq"):
        HeldOutDiversityCallback(PointReach(), eval_freq=0)


def test_callback_without_eval_env_measures_on_a_fresh_copy_of_the_monitored_training_env() -> None:
    """As in RL Zoo (and the sac_sbd.yml recipe): the training env is a registered env inside a Monitor."""
    model = SACSBD("MlpPolicy", Monitor(gym.make("Pendulum-v1")), batch_size=32, seed=0, gradient_steps=1)
    callback = HeldOutDiversityCallback(eval_freq=100, n_latents=2, n_starts=2, n_fit_episodes=5, readout_iterations=20)
    model.learn(120, callback=callback)
    assert callback.last is not None and np.isfinite(callback.last.readout_nats)
    assert callback.eval_env is not None and callback.eval_env.spec.id == "Pendulum-v1"
    assert not isinstance(callback.eval_env, Monitor)
