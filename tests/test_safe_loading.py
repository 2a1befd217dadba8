"""Loading a primitive, a run folder or a shipped name runs no code from the files, and bad files get clear errors."""

from __future__ import annotations

import base64
import io
import json
import pathlib
import pickle
import zipfile
from collections import OrderedDict

import numpy as np
import pytest
import torch as th
import yaml
from toy_envs import TwoPointReach

from sb3_sbd import SACSBD, FrozenPrimitive, HierarchicalSkillEnv, as_primitive
from sb3_sbd.analysis.evaluation import primitive_training_steps
from sb3_sbd.common.safe_yaml import PythonTag, load_yaml, read_python_value
from sb3_sbd.common.save_util import CorruptFileError, check_zip_integrity
from sb3_sbd.composition import shipped
from sb3_sbd.composition.frozen_meta import load_meta_policy
from sb3_sbd.experiments.ship import ship
from sb3_sbd.experiments.table import charged_steps
from sb3_sbd.experiments.zoo import read_run


class Touch:
    """Unpickling this creates ``path``: the stand-in for any code a hostile file runs."""

    def __init__(self, path: pathlib.Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


#: Pickled entries of a SACSBD zip's JSON that SB3's load unpickles; each gets the payload, its readable fields kept.
PAYLOAD_ENTRIES = ("lr_schedule", "observation_space", "action_space", "policy_class", "ep_info_buffer", "train_freq")


@pytest.fixture(scope="module")
def model_zip(tmp_path_factory) -> pathlib.Path:
    from toy_envs import PointReach

    path = tmp_path_factory.mktemp("model") / "reach.zip"
    SACSBD("MlpPolicy", PointReach(), latent_dim=2, learning_starts=20, batch_size=16, seed=0).learn(40).save(path)
    return path


def rewrite_zip(source: pathlib.Path, target: pathlib.Path, data=None, entries: dict[str, bytes] | None = None) -> None:
    with zipfile.ZipFile(source) as archive, zipfile.ZipFile(target, "w") as out:
        for name in archive.namelist():
            if name == "data" and data is not None:
                out.writestr(name, json.dumps(data))
            elif entries and name in entries:
                out.writestr(name, entries[name])
            else:
                out.writestr(name, archive.read(name))


@pytest.fixture
def hostile(model_zip, tmp_path) -> tuple[pathlib.Path, pathlib.Path]:
    """A SACSBD zip whose every pickled JSON entry creates ``flag`` when unpickled."""
    flag = tmp_path / "flag"
    data = json.loads(zipfile.ZipFile(model_zip).read("data"))
    payload = base64.b64encode(pickle.dumps(Touch(flag))).decode()
    for key in PAYLOAD_ENTRIES:
        assert ":serialized:" in data[key], key
        data[key][":serialized:"] = payload
    path = tmp_path / "hostile.zip"
    rewrite_zip(model_zip, path, data)
    return path, flag


def zoo_run_folder(root: pathlib.Path, model: pathlib.Path) -> pathlib.Path:
    run = root / "sac_sbd" / "PointReach-v0_1"
    (run / "PointReach-v0").mkdir(parents=True)
    (run / "PointReach-v0.zip").write_bytes(model.read_bytes())
    args = OrderedDict([("env", "PointReach-v0"), ("seed", 0), ("env_kwargs", None)])
    (run / "PointReach-v0" / "args.yml").write_text(yaml.dump(args))
    return run


def test_no_primitive_path_runs_the_payload(hostile, tmp_path):
    path, flag = hostile
    reference = FrozenPrimitive.load(path)
    assert not flag.exists()
    assert reference.observation_space.shape == (4,) and reference.latent_dim == 2
    np.testing.assert_array_equal(reference.action_space.low, [-1, -1])
    for load in (
        lambda: as_primitive(str(path)),
        lambda: as_primitive(path),
        lambda: HierarchicalSkillEnv(TwoPointReach(), {"a": [str(path)], "b": [path]}),
        lambda: primitive_training_steps([path]),
        lambda: read_run(zoo_run_folder(tmp_path / "logs", path)),
        lambda: ship(tmp_path / "logs" / "sac_sbd" / "PointReach-v0_1", "toy/reach", 1, 0, tmp_path / "shipped"),
    ):
        load()
        assert not flag.exists()
    assert (tmp_path / "shipped" / "toy" / "reach.npz").is_file()
    config = {"env_wrapper": [{"sb3_sbd.composition.HierarchicalSkillEnv": {"primitives": {"a": [str(path)]}}}]}
    run = tmp_path / "meta_run"
    (run / "Task").mkdir(parents=True)
    (run / "Task" / "args.yml").write_text(yaml.dump({"env": "Task"}))
    (run / "Task" / "config.yml").write_text(yaml.dump(OrderedDict(config)))
    assert charged_steps(run) == 40 and not flag.exists()
    # the payload is live: SB3's own load, for trusted files only, runs it (then fails on the spaces it replaced)
    with pytest.raises(ValueError, match="not a Gymnasium space"):
        SACSBD.load(path)
    assert flag.exists()


def test_a_payload_in_the_weights_is_refused(model_zip, tmp_path):
    flag = tmp_path / "flag"
    buffer = pickle.dumps({"actor.mu.weight": Touch(flag)})
    raw = tmp_path / "weights.pth"
    th.save({"actor.mu.weight": Touch(flag)}, raw)
    for payload in (raw.read_bytes(), buffer):
        path = tmp_path / "bad_weights.zip"
        rewrite_zip(model_zip, path, entries={"policy.pth": payload})
        with pytest.raises(ValueError, match=r"policy\.pth is not a plain tensor file") as error:
            FrozenPrimitive.load(path)
        assert "weights_only" not in str(error.value) and not flag.exists()


def test_pickled_npz_is_refused_without_numpys_advice(tmp_path):
    flag = tmp_path / "flag"
    path = tmp_path / "p.npz"
    np.savez(path, header=np.array([Touch(flag)], dtype=object))
    with pytest.raises(ValueError, match="holds pickled objects, which are never loaded") as error:
        FrozenPrimitive.load(path)
    assert "allow_pickle" not in str(error.value) and not flag.exists()
    (tmp_path / "junk.npz").write_bytes(b"\x93NUMPY junk")
    with pytest.raises(ValueError, match="is not a readable sb3-sbd primitive file"):
        FrozenPrimitive.load(tmp_path / "junk.npz")


def test_zip_without_readable_spaces_is_refused(model_zip, tmp_path):
    data = json.loads(zipfile.ZipFile(model_zip).read("data"))
    data["action_space"] = {":type:": data["action_space"][":type:"], ":serialized:": "AAAA"}
    path = tmp_path / "opaque.zip"
    rewrite_zip(model_zip, path, data)
    with pytest.raises(ValueError, match="readable fields of its action_space cannot be read back"):
        FrozenPrimitive.load(path)
    data["action_space"] = {":type:": "<class 'gymnasium.spaces.discrete.Discrete'>"}
    rewrite_zip(model_zip, path, data)
    with pytest.raises(ValueError, match="action_space is not a gymnasium Box"):
        FrozenPrimitive.load(path)


def test_run_yaml_is_read_as_plain_data(tmp_path):
    flag = tmp_path / "flag"
    text = f"env: !!python/object/apply:builtins.open ['{flag}', 'w']\nn: !!python/tuple [1, 2]\n"
    data = load_yaml(text)
    assert data["env"] == PythonTag("object/apply:builtins.open", [str(flag), "w"]) and data["n"] == (1, 2)
    assert not flag.exists()
    assert load_yaml(yaml.dump(OrderedDict([("a", OrderedDict([("b", 1)]))]))) == {"a": {"b": 1}}
    with pytest.raises(ValueError, match="is not valid YAML"):
        load_yaml("a: [1")


def test_hyperparameter_expressions_are_read_without_running_them(tmp_path):
    text = "dict(net_arch=dict(pi=[64, 64], qf=[128]), activation_fn=nn.Tanh, log_std_init=-3, keys=('a', None))"
    assert read_python_value(text) == {
        "net_arch": {"pi": [64, 64], "qf": [128]},
        "activation_fn": th.nn.Tanh,
        "log_std_init": -3,
        "keys": ("a", None),
    }
    assert read_python_value(" {'gamma': 0.9, 'clip': True} ") == {"gamma": 0.9, "clip": True}
    flag = tmp_path / "flag"
    with pytest.raises(ValueError, match=r"is not a literal; only literals, dict\(key=\.\.\.\) and nn\.<Module> are read"):
        read_python_value(f"dict(a=open('{flag}', 'w'))")
    assert not flag.exists()
    with pytest.raises(ValueError, match=r"nn\.functional is not a torch\.nn module"):
        read_python_value("dict(activation_fn=nn.functional)")
    with pytest.raises(ValueError, match=r"dict\(\*\*\.\.\.\) is not read"):
        read_python_value("dict(**kwargs)")
    with pytest.raises(ValueError, match="is not a Python expression"):
        read_python_value("dict(a=")


def test_shipped_name_is_not_shadowed_by_a_local_file(tmp_path, monkeypatch, model_zip):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "jaco").mkdir()
    (tmp_path / "jaco" / "pick-right").write_bytes(model_zip.read_bytes())
    primitive = as_primitive("jaco/pick-right")
    assert primitive.metadata["manifest"]["env_id"] == "JacoPick-v0" and primitive.metadata["agent"] == "right"
    assert as_primitive(pathlib.Path("jaco/pick-right")).obs_dim == 4, "a Path is always a file"


def test_manifest_problems_are_errors(tmp_path, monkeypatch):
    monkeypatch.setattr(shipped, "PRIMITIVES_DIR", tmp_path)
    monkeypatch.setattr(shipped, "MANIFEST", tmp_path / "manifest.json")
    with pytest.raises(FileNotFoundError, match="manifest of the shipped primitives is missing"):
        shipped.shipped_primitives()
    secret = tmp_path.parent / "secret.npz"
    secret.write_bytes(b"x")
    entry = {"file": "../secret.npz", "sha256": shipped.file_sha256(secret)}
    (tmp_path / "manifest.json").write_text(json.dumps({"jaco/x": entry}))
    with pytest.raises(ValueError, match="which is outside"):
        shipped.load_primitive("jaco/x")
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="is not valid JSON"):
        shipped.shipped_primitives()


def test_corrupt_files_get_the_packages_errors(tmp_path, model_zip):
    (tmp_path / "bad.zip").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(CorruptFileError, match="is a truncated zip"):
        FrozenPrimitive.load(tmp_path / "bad.zip")
    raw = model_zip.read_bytes()
    truncated = tmp_path / "truncated.zip"
    for fraction in (0.5, 0.99):  # half: the last directory left is that of policy.pth, itself a zip
        truncated.write_bytes(raw[: int(len(raw) * fraction)])
        with pytest.raises(CorruptFileError, match="is a truncated zip") as error:
            FrozenPrimitive.load(truncated)
        assert "lacks" not in str(error.value)
    flipped = bytearray(raw)
    with zipfile.ZipFile(model_zip) as archive:
        policy = archive.getinfo("policy.pth")
    flipped[policy.header_offset + 30 + len("policy.pth") + policy.file_size // 2] ^= 0x01
    (tmp_path / "flipped.zip").write_bytes(bytes(flipped))
    with pytest.raises(CorruptFileError, match=r"its policy\.pth entry fails its checksum"):
        FrozenPrimitive.load(tmp_path / "flipped.zip")
    with pytest.raises(CorruptFileError, match=r"its entry 'policy\.pth' fails its checksum"):
        check_zip_integrity(tmp_path / "flipped.zip")
    check_zip_integrity(model_zip)
    with pytest.raises(FileNotFoundError):
        FrozenPrimitive.load(tmp_path / "missing.zip")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "an empty file"),
        (bytes(range(256)) * 4, "not a zip archive"),
        (b"\x93NUMPY junk", "not a zip archive"),
    ],
)
def test_npz_that_is_not_a_zip_is_named_as_such(tmp_path, content, message):
    path = tmp_path / "p.npz"
    path.write_bytes(content)
    for load in (FrozenPrimitive.load, load_meta_policy):
        with pytest.raises(ValueError, match=message) as error:
            load(path)
        assert "pickle" not in str(error.value) and str(path) in str(error.value)


def test_npz_arrays_are_bounded_before_they_are_read(tmp_path):
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as archive:  # the header of a (2**16, 2**16) float32 array, without its data
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(header, {"descr": "<f4", "fortran_order": False, "shape": (2**16, 2**16)})
        archive.writestr("w0.npy", header.getvalue())
    with pytest.raises(ValueError, match=r"its entry 'w0' has shape \(65536, 65536\) \(4294967296 entries\), more than"):
        FrozenPrimitive.load(path)


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (
            {"callback": [{"builtins.open": {"file": "FLAG", "mode": "w"}}]},
            "the callback 'builtins.open' is not a subclass of",
        ),
        ({"callback": "os.system"}, "the callback 'os.system' is not a subclass of"),
        (
            {"policy_kwargs": "dict(net_arch=[8], x=open('FLAG', 'w'))"},
            r"policy_kwargs .*\"open\(.*\)\" is not a literal",
        ),
        ({"monitor_kwargs": "__import__('os').system('touch FLAG')"}, "monitor_kwargs .* is not a literal"),
        ({"policy_kwargs": "dict(optimizer_class=os.system)"}, r"policy_kwargs .*'os\.system' is not a literal"),
        ({"env_wrapper": "builtins.exec"}, "the env_wrapper 'builtins.exec' is not a subclass of gymnasium"),
        ({"policy": "builtins.eval"}, "the policy 'builtins.eval' is not a subclass of"),
    ],
)
def test_zoo_conf_entries_that_would_run_code_are_refused(tmp_path, monkeypatch, entry, message):
    from sb3_sbd.experiments.zoo import train

    monkeypatch.chdir(tmp_path)
    entry = {key: value.replace("FLAG", str(tmp_path / "flag")) if isinstance(value, str) else value
             for key, value in entry.items()}  # fmt: skip
    if "callback" in entry and isinstance(entry["callback"], list):
        entry["callback"][0]["builtins.open"]["file"] = str(tmp_path / "flag")
    conf = tmp_path / "conf.yml"
    conf.write_text(yaml.dump({"Pendulum-v1": {"n_timesteps": 100, "policy": "MlpPolicy", **entry}}))
    with pytest.raises(ValueError, match=message) as error:
        train(["--algo", "sac_sbd", "--env", "Pendulum-v1", "-conf", str(conf), "-f", "logs"])
    assert str(conf) in str(error.value) and "entry of Pendulum-v1" in str(error.value)
    assert not (tmp_path / "flag").exists() and not (tmp_path / "logs").exists()


def test_zoo_conf_entries_rl_zoo_ships_still_read():
    import rl_zoo3.exp_manager

    from sb3_sbd.experiments.zoo import check_zoo_hyperparams

    names = {**{k: v for k, v in vars(rl_zoo3.exp_manager).items() if isinstance(v, type)}, "nn": th.nn, "th": th}
    entry = {
        "policy_kwargs": "dict(optimizer_class=RMSpropTFLike, optimizer_kwargs=dict(eps=1e-5), activation_fn=nn.ReLU)",
        "replay_buffer_class": "HerReplayBuffer",
        "normalize": "dict(norm_obs=True, norm_reward=False)",
        "monitor_kwargs": "dict(info_keywords=('is_success',))",
        "env_wrapper": [{"sb3_sbd.composition.HierarchicalSkillEnv": {"skill_interval": 1}}],
        "callback": [{"sb3_sbd.common.checkpoints.ResumableCheckpointCallback": {"save_freq": 10}}],
        "policy": "sb3_sbd.composition.meta_policy.MetaPolicy",
    }
    checked = check_zoo_hyperparams(entry, names, "test")
    assert checked["policy_kwargs"]["optimizer_class"] is rl_zoo3.exp_manager.RMSpropTFLike
    assert checked["replay_buffer_class"] is rl_zoo3.exp_manager.HerReplayBuffer
    assert checked["normalize"] == {"norm_obs": True, "norm_reward": False}
    assert checked["monitor_kwargs"] == {"info_keywords": ("is_success",)}
