"""examples/: train_primitive.py and quickstart.py train, evaluate and save a primitive that composition can load."""

import importlib.util
import pathlib

import numpy as np
import toy_envs  # noqa: F401  (registers PointReach-v0)

from sb3_sbd import SACSBD, FrozenPrimitive

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def load_example(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def test_train_primitive_without_demonstrations(tmp_path, capsys):
    script = load_example("train_primitive")
    argv = ["--env", "PointReach-v0", "--controller", "none", "--timesteps", "60", "--eval-episodes", "2"]
    assert script.main([*argv, "--diversity-coef", "0.1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "  training: 60/60 steps, 3 episodes" in out and "success rate: " in out and "(2 episodes)" in out
    assert f"made: {tmp_path / 'model.zip'}" in out
    model = SACSBD.load(tmp_path / "model.zip", device="cpu")
    assert model.num_timesteps == 60 and model.diversity_coef == 0.1
    primitive = FrozenPrimitive.load(tmp_path / "primitive.npz")
    assert primitive.metadata["env_id"] == "PointReach-v0" and primitive.metadata["num_timesteps"] == 60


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
