"""examples/train_primitive.py: trains, evaluates and saves a primitive that composition can load."""

import importlib.util
import pathlib

import toy_envs  # noqa: F401  (registers PointReach-v0)

from sb3_sbd import SACSBD, FrozenPrimitive

SCRIPT = pathlib.Path(__file__).resolve().parent.parent / "examples" / "train_primitive.py"


def test_train_primitive_without_demonstrations(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("train_primitive", SCRIPT)
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    argv = ["--env", "PointReach-v0", "--controller", "none", "--timesteps", "60", "--eval-episodes", "2"]
    assert script.main([*argv, "--diversity-coef", "0.1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "  training: 60/60 steps, 3 episodes" in out and "success rate: " in out and "(2 episodes)" in out
    assert f"made: {tmp_path / 'model.zip'}" in out
    model = SACSBD.load(tmp_path / "model.zip", device="cpu")
    assert model.num_timesteps == 60 and model.diversity_coef == 0.1
    primitive = FrozenPrimitive.load(tmp_path / "primitive.npz")
    assert primitive.metadata["env_id"] == "PointReach-v0" and primitive.metadata["num_timesteps"] == 60
