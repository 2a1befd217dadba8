"""Save/load round trips of SACSBD: weights, discriminator, optimizers, predictions, replay buffer."""

import json
import warnings
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from sb3_sbd import SACSBD, FrozenPrimitive

TINY = dict(learning_starts=50, batch_size=32, buffer_size=2000, seed=0)


def assert_state_dicts_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], th.Tensor):
            assert th.equal(a[key], b[key]), key
        elif isinstance(a[key], dict):
            assert_state_dicts_equal(a[key], b[key])
        elif isinstance(a[key], list) and a[key] and isinstance(a[key][0], dict):  # optimizer param_groups
            for x, y in zip(a[key], b[key], strict=True):
                assert_state_dicts_equal(x, y)
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize("bonus_mode", ["collection", "relabel"])
def test_round_trip(tmp_path, bonus_mode):
    model = SACSBD("MlpPolicy", "Pendulum-v1", bonus_mode=bonus_mode, diversity_coef=0.05, latent_dim=3, **TINY)
    model.learn(250)  # one 200-step episode ends
    model.save(tmp_path / "model.zip")
    loaded = SACSBD.load(tmp_path / "model.zip", env=gym.make("Pendulum-v1"))

    assert (loaded.latent_dim, loaded.diversity_coef, loaded.bonus_mode) == (3, 0.05, bonus_mode)
    assert model.policy.obs_normalizer.count.item() > 1, "episodes ended: the normalisation statistics moved"
    assert_state_dicts_equal(model.policy.state_dict(), loaded.policy.state_dict())  # statistics included
    for name in ("actor", "critic"):  # the actor's optimizer holds the discriminator's parameters
        original = getattr(model, name).optimizer.state_dict()
        restored = getattr(loaded, name).optimizer.state_dict()
        assert original["state"], f"{name} optimizer has state after training"
        assert_state_dicts_equal(original, restored)
    assert th.equal(model.log_ent_coef, loaded.log_ent_coef)

    obs = np.random.default_rng(0).standard_normal((10, 3)).astype(np.float32)
    z = np.random.default_rng(1).standard_normal((10, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, state=z, deterministic=True)[0], loaded.predict(obs, state=z, deterministic=True)[0]
    )
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded.num_timesteps == 310


def test_round_trip_without_z(tmp_path):
    model = SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=0, diversity_coef=0.0, **TINY)
    model.learn(250)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = SACSBD.load(tmp_path / "model.zip", env=gym.make("Pendulum-v1"))

    assert (loaded.latent_dim, loaded.diversity_coef, loaded.discriminator) == (0, 0.0, None)
    assert loaded.timeout_as_terminal is True and loaded.policy.obs_normalizer.count.item() > 1
    assert_state_dicts_equal(model.policy.state_dict(), loaded.policy.state_dict())
    for name in ("actor", "critic"):
        original, restored = getattr(model, name).optimizer.state_dict(), getattr(loaded, name).optimizer.state_dict()
        assert original["state"] and len(original["param_groups"]) == 1
        assert_state_dicts_equal(original, restored)
    obs = np.random.default_rng(0).standard_normal((10, 3)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    assert loaded.replay_buffer.obs_shape == (3,) and loaded.replay_buffer.bonus_fn is None
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded.num_timesteps == 310
    with pytest.raises(ValueError, match="latent_dim 0"):
        SACSBD.load(tmp_path / "model.zip", latent_dim=5)
    with pytest.raises(ValueError, match="diversity_coef must be 0"):
        SACSBD.load(tmp_path / "model.zip", diversity_coef=0.1)


@pytest.mark.parametrize("bonus_mode", ["collection", "relabel"])
def test_replay_buffer_round_trip(tmp_path, bonus_mode):
    model = SACSBD("MlpPolicy", "Pendulum-v1", bonus_mode=bonus_mode, diversity_coef=0.5, **TINY).learn(120)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = SACSBD.load(tmp_path / "model.zip", env=gym.make("Pendulum-v1"))
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    n = model.replay_buffer.pos
    for field in ("observations", "next_observations", "actions", "rewards", "dones"):
        np.testing.assert_array_equal(getattr(model.replay_buffer, field)[:n], getattr(loaded.replay_buffer, field)[:n])
    # the bonus function is attached again, and sampling gives the same rewards
    idx = np.arange(n)
    np.testing.assert_allclose(
        model.replay_buffer._get_samples(idx).rewards.numpy(), loaded.replay_buffer._get_samples(idx).rewards.numpy()
    )
    assert loaded.replay_buffer.bonus_fn is not None
    assert loaded.replay_buffer.relabel == (bonus_mode == "relabel")


def test_load_without_env_predicts(tmp_path):
    model = SACSBD("MlpPolicy", "Pendulum-v1", **TINY).learn(60)
    model.save(tmp_path / "model")
    loaded = SACSBD.load(tmp_path / "model")
    assert loaded.env is None
    action, z = loaded.predict(np.zeros(3, dtype=np.float32))
    assert action.shape == (1,) and z.shape == (5,)


def test_corrupt_zip(tmp_path):
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match="is not a zip archive"):
        SACSBD.load(bad)
    truncated = tmp_path / "truncated.zip"
    with zipfile.ZipFile(truncated, "w") as archive:
        archive.writestr("data", "{")
        archive.writestr("policy.pth", b"")
    with pytest.raises(ValueError, match="corrupt"):
        SACSBD.load(truncated)
    with pytest.raises(FileNotFoundError):
        SACSBD.load(tmp_path / "missing.zip")


def test_foreign_zip(tmp_path):
    PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32).save(tmp_path / "ppo.zip")
    with pytest.raises(ValueError, match="not saved by SACSBD"):
        SACSBD.load(tmp_path / "ppo.zip")


def test_replay_buffer_of_another_shape_refused(tmp_path):
    SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=2, **TINY).learn(60).save_replay_buffer(tmp_path / "b.pkl")
    model = SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=5, **TINY)
    with pytest.raises(ValueError, match="shape"):
        model.load_replay_buffer(tmp_path / "b.pkl")


def test_unscored_transitions_are_scored_before_the_buffer_is_saved(tmp_path):
    model = SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=0.5, **TINY).learn(60)
    model.replay_buffer.add(*_transition(model), [{}])
    assert model.replay_buffer.unscored_rows == 1
    before = model.replay_buffer.rewards[60, 0]
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    assert model.replay_buffer.unscored_rows == 0 and model.replay_buffer.rewards[60, 0] != before


def _transition(model):
    obs = np.ones((1, 8), dtype=np.float32)
    return obs, obs, np.zeros((1, 1)), np.zeros(1), np.zeros(1)


BAD_ON_LOAD = [
    ("diversity_coef", -1.0),
    ("bonus_mode", "later"),
    ("bonus_on", "s_prime"),
    ("discriminator_gradient_steps", 2.0),
    ("discriminator_loss_weight", float("inf")),
    ("clamp_target_q", "no"),
]


@pytest.mark.parametrize(("name", "value"), BAD_ON_LOAD)
def test_load_refuses_what_the_constructor_refuses(tmp_path, name, value):
    """A resumed run (SB3's load kwargs, RL Zoo's -i ... -params) cannot set what SACSBD() would refuse."""
    SACSBD("MlpPolicy", "Pendulum-v1", **TINY).save(tmp_path / "model.zip")
    with pytest.raises(ValueError) as from_constructor:
        SACSBD("MlpPolicy", "Pendulum-v1", **{name: value})
    with pytest.raises(ValueError) as from_load:
        SACSBD.load(tmp_path / "model.zip", env=gym.make("Pendulum-v1"), **{name: value})
    assert str(from_load.value) == str(from_constructor.value)
    assert name in str(from_load.value)


def test_zip_of_an_older_sacsbd_is_refused_but_freezes(tmp_path):
    SACSBD("MlpPolicy", "Pendulum-v1", **TINY).save(tmp_path / "new.zip")
    with zipfile.ZipFile(tmp_path / "new.zip") as new, zipfile.ZipFile(tmp_path / "old.zip", "w") as old:
        for name in new.namelist():
            content = new.read(name)
            if name == "data":
                data = json.loads(content)
                del data["bonus_on"]
                content = json.dumps(data).encode()
            old.writestr(name, content)
    with pytest.raises(ValueError, match="without input normalisation"):
        SACSBD.load(tmp_path / "old.zip")
    assert FrozenPrimitive.load(tmp_path / "old.zip").act(np.zeros(3), np.zeros(5)).shape == (1,)


def test_load_with_another_diversity_coef_warns_naming_both(tmp_path):
    """rl_zoo3 train -i passes the config's entry to load: a lambda_2 = 0 twin would train on with its bonus."""
    SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=0.0, learning_starts=10, batch_size=16, seed=0).save(tmp_path / "twin")
    with pytest.warns(UserWarning, match=r"trained with diversity_coef=0\.0; it trains on with diversity_coef=0\.1"):
        model = SACSBD.load(tmp_path / "twin.zip", diversity_coef=0.1)
    assert model.diversity_coef == 0.1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert SACSBD.load(tmp_path / "twin.zip", diversity_coef=0.0).diversity_coef == 0.0
        assert SACSBD.load(tmp_path / "twin.zip").diversity_coef == 0.0
