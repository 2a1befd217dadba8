"""Frozen primitives: the deterministic actor in NumPy."""

import gymnasium as gym
import numpy as np
import pytest

from sb3_sbd import SACSBD, FrozenPrimitive, as_primitive, load_primitive


@pytest.fixture(scope="module")
def model():
    return SACSBD("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, seed=0).learn(120)


def test_matches_deterministic_predict(model):
    primitive = FrozenPrimitive.from_model(model)
    rng = np.random.default_rng(0)
    obs, z = rng.standard_normal((16, 3)).astype(np.float32), rng.standard_normal((16, 5)).astype(np.float32)
    expected, _ = model.predict(obs, state=z, deterministic=True)
    np.testing.assert_allclose(primitive.act(obs, z), expected, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(primitive.act(obs[0], z[0]), expected[0], rtol=1e-5, atol=1e-5)


def test_actions_respect_bounds(model):
    primitive = FrozenPrimitive.from_model(model)
    actions = primitive.act(np.full((8, 3), 100.0), np.full((8, 5), 50.0))
    assert np.all(actions >= -2.0) and np.all(actions <= 2.0)  # Pendulum's torque bounds


def test_frozen_copy_does_not_follow_training(model, tmp_path):
    primitive = FrozenPrimitive.from_model(model)
    obs, z = np.zeros(3), np.ones(5)
    before = primitive.act(obs, z)
    clone = SACSBD.load(_save(model, tmp_path), env=model.get_env().envs[0])
    clone.learn(100)
    np.testing.assert_array_equal(primitive.act(obs, z), before)


def _save(model, tmp_path):
    path = tmp_path / "m.zip"
    model.save(path)
    return path


def test_load_from_zip_and_npz(model, tmp_path):
    path = _save(model, tmp_path)
    from_zip = FrozenPrimitive.load(path)
    from_zip.save(tmp_path / "p.npz")
    from_npz = as_primitive(tmp_path / "p.npz")
    obs, z = np.linspace(-1, 1, 3), np.linspace(-1, 1, 5)
    reference = FrozenPrimitive.from_model(model).act(obs, z)
    np.testing.assert_allclose(from_zip.act(obs, z), reference, rtol=1e-6)
    np.testing.assert_allclose(from_npz.act(obs, z), reference, rtol=1e-5, atol=1e-6)
    assert from_npz.metadata["diversity_coef"] == model.diversity_coef
    assert (tmp_path / "p.npz").stat().st_size < 100_000


def test_bad_inputs(model, tmp_path):
    primitive = FrozenPrimitive.from_model(model)
    with pytest.raises(ValueError, match="expected"):
        primitive.act(np.zeros(4), np.zeros(5))
    with pytest.raises(TypeError, match="Cannot make a primitive"):
        as_primitive(42)
    bad = tmp_path / "bad.npz"
    np.savez(bad, header=np.array('{"format": "other"}'))
    with pytest.raises(ValueError, match="not an sb3-sbd primitive"):
        FrozenPrimitive.load(bad)
    with pytest.raises(ValueError, match="spaces ask for"):
        FrozenPrimitive(primitive.weights, primitive.observation_space, primitive.action_space, latent_dim=4)


def test_primitive_without_z_acts_as_its_model(model, tmp_path):
    free = SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=0, diversity_coef=0.0, learning_starts=50, batch_size=32, seed=0)
    free.learn(120)
    path = _save(free, tmp_path)
    FrozenPrimitive.load(path).save(tmp_path / "p.npz")
    obs = np.random.default_rng(0).standard_normal((16, 3)).astype(np.float32)
    expected, _ = free.predict(obs, deterministic=True)
    for primitive in (FrozenPrimitive.from_model(free), FrozenPrimitive.load(path), FrozenPrimitive.load(tmp_path / "p.npz")):
        assert primitive.latent_dim == 0 and primitive.discriminator is None
        np.testing.assert_allclose(primitive.act(obs), expected, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(primitive.act(obs[0]), expected[0], rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(primitive.act(obs, np.zeros((16, 0))), primitive.act(obs))  # an empty z
        with pytest.raises(ValueError, match=r"latent_dim 0: it was trained without z .*call act\(obs\)"):
            primitive.act(obs[0], np.zeros(5))
        with pytest.raises(ValueError, match="without z, so without a discriminator"):
            primitive.discriminator_log_prob(obs, np.zeros((16, 0)))
    with pytest.raises(ValueError, match=r"act\(\) needs z: .*size 5"):
        FrozenPrimitive.from_model(model).act(obs)


def test_discriminator_travels_with_the_primitive(model, tmp_path):
    import torch as th

    primitive = FrozenPrimitive.from_model(model)
    primitive.save(tmp_path / "p.npz")
    loaded = FrozenPrimitive.load(tmp_path / "p.npz")
    rng = np.random.default_rng(2)
    obs, z = rng.standard_normal((6, 3)), rng.standard_normal((6, 5))
    with th.no_grad():
        expected = model.discriminator.log_prob(th.as_tensor(obs, dtype=th.float32), th.as_tensor(z, dtype=th.float32))
    np.testing.assert_allclose(loaded.discriminator_log_prob(obs, z), expected.numpy(), rtol=1e-4, atol=1e-4)


def test_npz_keeps_the_spaces_dtypes_without_warnings(tmp_path):
    import warnings

    env = gym.make("JacoPick-v0")  # float64 observations, as gymnasium's MuJoCo envs
    model = SACSBD("MlpPolicy", env, learning_starts=10, batch_size=8, seed=0)
    FrozenPrimitive.from_model(model).save(tmp_path / "p.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. gymnasium's "Box low's precision lowered by casting to float32"
        loaded = FrozenPrimitive.load(tmp_path / "p.npz")
        load_primitive("jaco/pick-right")
    assert loaded.observation_space == env.observation_space and loaded.action_space == env.action_space
