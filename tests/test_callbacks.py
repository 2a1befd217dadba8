"""BehaviorDiversityCallback: per-z final-state spread at evaluation."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC

from sb3_sbd import SACSBD
from sb3_sbd.analysis.callbacks import BehaviorDiversityCallback, mean_pairwise_distance, rollout_final_states


def test_mean_pairwise_distance():
    points = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 8.0]])
    assert mean_pairwise_distance(points) == pytest.approx((5 + 8 + 5) / 3)
    assert mean_pairwise_distance(points[:1]) == 0.0


def test_callback_logs_spreads_during_learn():
    env = gym.wrappers.TimeLimit(gym.make("Pendulum-v1").unwrapped, 20)
    callback = BehaviorDiversityCallback(env, eval_freq=100, n_latents=3, episodes_per_latent=2)
    model = SACSBD("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, seed=0)
    model.learn(100, callback=callback)
    assert callback.last_final_states.shape == (3, 2, 3)
    logged = model.logger.name_to_value
    assert logged["eval/latent_spread"] > 0
    assert logged["eval/latent_spread_ratio"] == pytest.approx(
        logged["eval/latent_spread"] / logged["eval/within_latent_spread"]
    )


def test_same_seed_same_z_same_final_state():
    env = gym.wrappers.TimeLimit(gym.make("Pendulum-v1").unwrapped, 15)
    model = SACSBD("MlpPolicy", "Pendulum-v1", seed=0)
    z = np.ones((2, 5), dtype=np.float32)
    finals = rollout_final_states(model, env, z, episodes_per_latent=1, seed=3)
    np.testing.assert_allclose(finals[0], finals[1])
    other = rollout_final_states(model, env, np.array([[3.0] * 5, [-3.0] * 5]), seed=3)
    assert not np.allclose(other[0], other[1])


def test_refuses_other_algorithms_and_single_latent():
    env = gym.make("Pendulum-v1")
    with pytest.raises(ValueError, match="at least two"):
        BehaviorDiversityCallback(env, n_latents=1)
    with pytest.raises(TypeError, match="SACSBD"):
        SAC("MlpPolicy", "Pendulum-v1", learning_starts=10).learn(20, callback=BehaviorDiversityCallback(env))
