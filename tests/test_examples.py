"""examples/: train_primitive.py and quickstart.py train, evaluate and save a primitive that composition can load."""

import dataclasses
import importlib.util
import pathlib

import numpy as np
import toy_envs  # noqa: F401  (registers PointReach-v0)
import yaml

from sb3_sbd import SACSBD, FrozenPrimitive
from sb3_sbd.experiments.zoo import hyperparams_dir

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"
HYPERPARAMS = EXAMPLES.parent / "hyperparams"  # the repository's files, read here without the package's code


def load_example(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def capture_models(monkeypatch) -> list[SACSBD]:
    """The SACSBD models that learn() is called on, while the test runs."""
    models, learn = [], SACSBD.learn

    def spy(self, *args, **kwargs):
        models.append(self)
        return learn(self, *args, **kwargs)

    monkeypatch.setattr(SACSBD, "learn", spy)
    return models


def test_train_primitive_trains_by_the_papers_recipe(tmp_path, capsys, monkeypatch):
    """The default settings are the env's entry in hyperparams/sac_sbd.yml, its env arguments included."""
    entry = yaml.safe_load((HYPERPARAMS / "sac_sbd.yml").read_text())["JacoPick-v0"]
    models = capture_models(monkeypatch)
    script = load_example("train_primitive")
    assert script.main(["--timesteps", "100", "--eval-episodes", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"with the settings of {hyperparams_dir() / 'sac_sbd.yml'}, 100 steps" in out and "(1 episodes)" in out
    assert f"next: python examples/compose.py --primitive right={tmp_path / 'primitive.npz'}" in out
    (model,) = models
    assert (
        (model.learning_rate, model.batch_size, model.buffer_size)
        == (3e-4, 256, 100_000)
        == (
            entry["learning_rate"],
            entry["batch_size"],
            entry["buffer_size"],
        )
    )
    for key in ("learning_starts", "gradient_steps", "diversity_coef", "discriminator_loss_weight", "clamp_target_q"):
        assert getattr(model, key) == entry[key], key
    assert (model.diversity_coef, model.discriminator_loss_weight) == (0.01, 10.0)
    assert (model.train_freq.frequency, model.train_freq.unit.value) == tuple(entry["train_freq"]) == (1, "episode")
    assert entry["env_kwargs"] == {"stability_xy_coef": 0.0, "stability_rotation_coef": 0.0}
    (env,) = model.get_env().envs
    assert {key: env.spec.kwargs[key] for key in entry["env_kwargs"]} == entry["env_kwargs"]
    assert env.info_keywords == ("is_success",), "the entry's monitor_kwargs"
    primitive = FrozenPrimitive.load(tmp_path / "primitive.npz")
    assert primitive.metadata["env_kwargs"] == entry["env_kwargs"] and primitive.metadata["num_timesteps"] == 100
    assert SACSBD.load(tmp_path / "model.zip", device="cpu").num_timesteps == 100


def test_train_primitive_diversity_override_on_an_env_of_the_default_entry(tmp_path, capsys):
    script = load_example("train_primitive")
    argv = ["--env", "PointReach-v0", "--timesteps", "60", "--eval-episodes", "2", "--diversity-coef", "0.0"]
    assert script.main([*argv, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "  training: 60/60 steps, 3 episodes" in out and "success rate: " in out and "(2 episodes)" in out
    assert f"made: {tmp_path / 'model.zip'}" in out
    model = SACSBD.load(tmp_path / "model.zip", device="cpu")
    assert model.num_timesteps == 60 and model.diversity_coef == 0.0 and model.gradient_steps == 50
    primitive = FrozenPrimitive.load(tmp_path / "primitive.npz")
    assert primitive.metadata["env_id"] == "PointReach-v0" and primitive.metadata["num_timesteps"] == 60


def test_train_primitive_with_demonstrations(tmp_path, capsys, monkeypatch):
    """--demonstrations trains by sac_sbd_demos.yml's entry (here with fewer demonstrations and cloning steps)."""
    entry = yaml.safe_load((HYPERPARAMS / "sac_sbd_demos.yml").read_text())["JacoPush-v0"]
    models = capture_models(monkeypatch)
    script = load_example("train_primitive")
    read_entry = script.read_entry

    def smaller(conf, env_id):
        read = read_entry(conf, env_id)
        (name, kwargs), *_ = read.callbacks
        return dataclasses.replace(read, callbacks=[(name, {**kwargs, "episodes": 1, "bc_steps": 5, "bc_anchor_steps": 2})])

    monkeypatch.setattr(script, "read_entry", smaller)
    controller = "sb3_sbd.envs.jaco.scripted.ScriptedPush"
    argv = ["--env", "JacoPush-v0", "--demonstrations", controller, "--timesteps", "100", "--eval-episodes", "1"]
    assert script.main([*argv, "--out", str(tmp_path)]) == 0
    assert f"with the settings of {hyperparams_dir() / 'sac_sbd_demos.yml'}" in capsys.readouterr().out
    (model,) = models
    assert model.learning_rate == entry["learning_rate"] == 3e-5 and model.bonus_on == entry["bonus_on"]
    assert not model.policy.normalize_observations, "the entry's policy_kwargs"
    assert model.num_timesteps == 100 and model.replay_buffer.size() > 100, "the demonstration episode is in the buffer"
    assert "demo/bc_mse" in model.logger.name_to_value, "cloned and anchored"


def test_quickstart_on_its_default_env(tmp_path, capsys):
    script = load_example("quickstart")
    assert script.main(["--timesteps", "200", "--eval-episodes", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "  training: 200/200 steps, 2 episodes" in out
    assert "z kept: same action True" in out and "success rate: " in out and "(1 episodes)" in out
    assert f"next: python examples/compose.py --primitive right={tmp_path / 'primitive.npz'}" in out
    model = SACSBD.load(tmp_path / "model.zip", device="cpu")
    primitive = FrozenPrimitive.load(tmp_path / "primitive.npz")
    assert model.num_timesteps == 200 and primitive.obs_dim == 44
    obs, z = model.observation_space.sample(), np.ones(5, dtype=np.float32)
    np.testing.assert_allclose(primitive.act(obs, z), model.predict(obs, state=z, deterministic=True)[0], atol=1e-5)
