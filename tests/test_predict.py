"""predict() with the behavior embedding z as its recurrent state."""

import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_sbd import SACSBD


@pytest.fixture(scope="module")
def model():
    return SACSBD("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, seed=0).learn(100)


def test_single_observation_without_state_draws_z(model):
    obs = np.zeros(3, dtype=np.float32)
    action, z = model.predict(obs, deterministic=True)
    assert action.shape == (1,) and z.shape == (5,)
    _, z2 = model.predict(obs, deterministic=True)
    assert not np.allclose(z, z2)


def test_given_z_is_used_and_returned(model):
    obs = np.zeros(3, dtype=np.float32)
    z = np.full(5, 0.7, dtype=np.float32)
    a1, state = model.predict(obs, state=z, deterministic=True)
    a2, _ = model.predict(obs, state=z, deterministic=True)
    np.testing.assert_array_equal(state, z)
    np.testing.assert_array_equal(a1, a2)
    expected, _ = model.policy.predict(np.concatenate([obs, z]), deterministic=True)
    np.testing.assert_array_equal(a1, expected)


def test_z_changes_the_action(model):
    obs = np.zeros(3, dtype=np.float32)
    actions = {float(model.predict(obs, state=np.full(5, v), deterministic=True)[0][0]) for v in (-2.0, 0.0, 2.0)}
    assert len(actions) == 3


def test_batched_with_episode_start(model):
    obs = np.zeros((4, 3), dtype=np.float32)
    z = np.arange(20, dtype=np.float32).reshape(4, 5) / 10
    actions, state = model.predict(obs, state=z, episode_start=np.array([True, False, True, False]))
    assert actions.shape == (4, 1) and state.shape == (4, 5)
    np.testing.assert_array_equal(state[[1, 3]], z[[1, 3]])
    assert not np.allclose(state[[0, 2]], z[[0, 2]]), "envs starting an episode get a new z"
    _, fresh = model.predict(obs)
    assert fresh.shape == (4, 5)


def test_observation_with_z_passes_through(model):
    obs = np.concatenate([np.zeros(3), np.full(5, 0.3)]).astype(np.float32)
    action, z = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(z, 0.3)
    np.testing.assert_array_equal(action, model.predict(obs[:3], state=obs[3:], deterministic=True)[0])


def test_bad_shapes(model):
    with pytest.raises(ValueError, match="does not fit"):
        model.predict(np.zeros(4, dtype=np.float32))
    with pytest.raises(ValueError, match="state"):
        model.predict(np.zeros((2, 3), dtype=np.float32), state=np.zeros(5))


def test_sb3_evaluate_policy_works_unchanged(model):
    import gymnasium as gym

    mean, _ = evaluate_policy(model, gym.make("Pendulum-v1"), n_eval_episodes=2)
    assert np.isfinite(mean)
    mean_train_env, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=1)
    assert np.isfinite(mean_train_env)
