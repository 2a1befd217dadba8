"""RL Zoo is the front door: `rl_zoo3 train --algo sac_sbd ...`, enjoy and record_video load the result."""

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import toy_envs  # noqa: F401  (registers PointReach-v0)
import yaml

from sb3_sbd import SACSBD
from sb3_sbd.common.checkpoints import latest_checkpoint
from sb3_sbd.envs import ENV_IDS
from sb3_sbd.experiments.registry import METHODS, TASKS, get_method, hyperparams
from sb3_sbd.experiments.zoo import ZOO_ALGOS, check_train_arguments, default_config, read_entry, register_algos, yml_entry

ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}


def run(args: list[str], cwd: Path) -> str:
    result = subprocess.run(args, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f"{' '.join(args)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout + result.stderr


def test_default_config_covers_every_env_and_the_papers_settings():
    config = yaml.safe_load(default_config("sac_sbd").read_text())
    assert set(ENV_IDS) | {"default"} <= set(config)
    for env_id, params in config.items():
        assert params["learning_rate"] == 3e-4 and params["batch_size"] == 256, env_id
        assert params["gamma"] == 0.99 and params["tau"] == 0.005, env_id
        assert params["train_freq"] == [1, "episode"] and params["gradient_steps"] == 50, env_id
        assert params["diversity_coef"] == (0.01 if env_id == "JacoPick-v0" else 0.1), env_id


ENTRIES = """
default: &defaults
  n_timesteps: !!float 1e3
  policy: MlpPolicy
  train_freq: [1, "episode"]
  gradient_steps: 2
  callback: sb3_sbd.common.checkpoints.ResumableCheckpointCallback
PointReach-v0:
  <<: *defaults
  learning_rate: !!float 1e-3
  policy_kwargs: "dict(normalize_observations=False, net_arch=dict(pi=[16], qf=[16, 16]))"
  monitor_kwargs: dict(info_keywords=('is_success',))
  env_kwargs:
    max_steps: 10
  callback:
    - sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback:
        controller: toy_envs.PointReach
        episodes: 2
Pendulum-v1:
  <<: *defaults
  normalize: true
"""


def test_read_entry_splits_an_entry_as_rl_zoo_does(tmp_path):
    config = tmp_path / "sac_sbd.yml"
    config.write_text(ENTRIES)
    entry = read_entry(config, "PointReach-v0")
    assert entry.n_timesteps == 1000 and entry.env_kwargs == {"max_steps": 10}
    assert entry.monitor_kwargs == {"info_keywords": ("is_success",)}
    assert entry.callbacks == [
        ("sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback", {"controller": "toy_envs.PointReach", "episodes": 2})
    ]
    assert entry.model_kwargs == {
        "policy": "MlpPolicy",
        "train_freq": (1, "episode"),
        "gradient_steps": 2,
        "learning_rate": 1e-3,
        "policy_kwargs": {"normalize_observations": False, "net_arch": {"pi": [16], "qf": [16, 16]}},
    }
    model = SACSBD(env=gym.make("PointReach-v0", **entry.env_kwargs), **entry.model_kwargs)
    assert model.train_freq.unit.value == "episode" and model.policy.actor.latent_pi[0].out_features == 16
    default = read_entry(config, "MountainCarContinuous-v0")
    assert default.callbacks == [("sb3_sbd.common.checkpoints.ResumableCheckpointCallback", {})], "the default entry"
    assert default.model_kwargs["gradient_steps"] == 2 and default.env_kwargs == default.monitor_kwargs == {}
    with pytest.raises(ValueError, match=r"The entry of Pendulum-v1 in .* sets normalize: train it with rl_zoo3 train"):
        read_entry(config, "Pendulum-v1")


def test_read_entry_of_an_env_the_file_does_not_hold():
    demos = default_config("sac_sbd").with_name("sac_sbd_demos.yml")
    with pytest.raises(
        ValueError,
        match=r"sac_sbd_demos\.yml has no entry for AntMoveUp-v0 and no default entry; its entries: demos, JacoPick-v0",
    ):
        read_entry(demos, "AntMoveUp-v0")
    for env_id in ENV_IDS:  # every entry of the default config reads
        assert read_entry(default_config("sac_sbd"), env_id).n_timesteps >= 300_000, env_id


def test_register_algos_from_python():
    import rl_zoo3

    register_algos()
    for name in ("sac_sbd", "joint_sbd"):
        assert rl_zoo3.ALGOS[name] is ZOO_ALGOS[name]
        assert default_config(name).is_file()


def test_import_hook_is_installed():
    """The literal `rl_zoo3 train --algo sac_sbd` relies on sb3_sbd_zoo.pth (installed by `pip install .`)."""
    code = "import rl_zoo3, sys; print('sac_sbd' in rl_zoo3.ALGOS, 'joint_sbd' in rl_zoo3.ALGOS, 'sb3_sbd' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True", "True", "True"], "sb3_sbd_zoo.pth is missing: reinstall with `pip install .` (see README)"


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["Pendulum-v1", "JacoPick-v0"])
def test_train_enjoy_record(tmp_path, env_id):
    """The README's RL Zoo commands as separate processes; test_zoo_headless.py does the same in-process."""
    zoo = [sys.executable, "-m", "rl_zoo3.cli"]
    hyper = ["learning_starts:150", "gradient_steps:5"]
    out = run(
        [*zoo, "train", "--algo", "sac_sbd", "--env", env_id, "-n", "300", "-f", "logs", "--hyperparams", *hyper], tmp_path
    )
    assert "sac_sbd.yml" in out, "the package's hyperparameter file is the default config"
    assert (tmp_path / "logs" / "sac_sbd" / f"{env_id}_1" / f"{env_id}.zip").is_file()
    out = run([*zoo, "enjoy", "--algo", "sac_sbd", "--env", env_id, "-f", "logs", "-n", "250", "--no-render"], tmp_path)
    assert "Episode Length" in out, "enjoy ran at least one full episode"
    if env_id.startswith("Jaco"):  # Pendulum renders through pygame, which is not a dependency
        record = [sys.executable, "-m", "rl_zoo3.record_video", "--algo", "sac_sbd", "--env", env_id, "-f", "logs", "-n", "30"]
        run(record, tmp_path)
        assert list((tmp_path / "logs").rglob("*.mp4"))


@pytest.mark.slow
def test_resumed_run_refuses_what_the_constructor_refuses(tmp_path):
    """`rl_zoo3 train -i model.zip -params diversity_coef:-1` fails with SACSBD's own message."""
    zoo = [sys.executable, "-m", "rl_zoo3.cli", "train", "--algo", "sac_sbd", "--env", "Pendulum-v1", "-f", "logs"]
    run([*zoo, "-n", "200", "--hyperparams", "gradient_steps:5"], tmp_path)
    trained = tmp_path / "logs" / "sac_sbd" / "Pendulum-v1_1" / "Pendulum-v1.zip"
    resume = [*zoo, "-n", "200", "-i", str(trained), "--hyperparams", "gradient_steps:5", "diversity_coef:-1"]
    result = subprocess.run(resume, cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    assert result.returncode != 0
    assert "diversity_coef must be a finite number >= 0, got -1" in result.stderr


def test_rl_zoo_trains_a_primitive_without_z_with_the_default_config(tmp_path, monkeypatch):
    """The Modular primitives as the reference trains them: `--hyperparams latent_dim:0 diversity_coef:0.0`."""
    from sb3_sbd.experiments.zoo import train

    monkeypatch.chdir(tmp_path)
    argv = ["--algo", "sac_sbd", "--env", "Pendulum-v1", "-n", "200", "-f", "logs", "--seed", "0"]
    with pytest.warns(UserWarning, match="HeldOutDiversityCallback: the model has latent_dim 0"):  # the default callbacks
        train([*argv, "--hyperparams", "latent_dim:0", "diversity_coef:0.0", "gradient_steps:5"])
    run = tmp_path / "logs" / "sac_sbd" / "Pendulum-v1_1"
    model = SACSBD.load(run / "Pendulum-v1.zip")
    assert (model.latent_dim, model.diversity_coef, model.num_timesteps) == (0, 0.0, 200)
    assert model.discriminator is None and model.policy.observation_space.shape == (3,)
    # resumed from its final checkpoint (model and replay buffer) to 400 steps in all, with the same hyperparameters:
    # RL Zoo passes the config's to load, whose latent_dim 5 (the default entry's) is refused
    resume = [*argv[:4], "-n", "400", "-f", "logs", "--seed", "0", "-i", str(run / "checkpoint_200_steps.zip")]
    with pytest.raises(ValueError, match="holds a model of latent_dim 0; load\\(latent_dim=5\\)"):
        train([*resume, "--hyperparams", "gradient_steps:5"])
    with pytest.warns(UserWarning, match="HeldOutDiversityCallback: the model has latent_dim 0"):
        train([*resume, "--hyperparams", "latent_dim:0", "diversity_coef:0.0", "gradient_steps:5"])
    (resumed_run,) = [path for path in run.parent.iterdir() if (path / "Pendulum-v1.zip").is_file() and path != run]
    resumed = SACSBD.load(resumed_run / "Pendulum-v1.zip")
    assert (resumed.latent_dim, resumed.num_timesteps) == (0, 400)


def resume_argv(*extra: str) -> list[str]:
    return ["--algo", "sac_sbd", "--env", "JacoPick-v0", "-f", "logs", *extra]


def test_a_resume_from_an_empty_path_is_refused_not_started_from_scratch(tmp_path, monkeypatch):
    """`-i "$(ls ... | head -1)"` of a glob that matched nothing: RL Zoo would take it for no -i and train anew."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit, match=r"-i was given an empty path.*there is none under logs/sac_sbd"):
        check_train_arguments(resume_argv("-i", ""))
    run = tmp_path / "logs" / "sac_sbd" / "JacoPick-v0_1"
    run.mkdir(parents=True)
    for steps in (2000, 10000, 300):
        (run / f"checkpoint_{steps}_steps.zip").write_bytes(b"")
    newest = r"the newest under logs/sac_sbd: logs/sac_sbd/JacoPick-v0_1/checkpoint_10000_steps\.zip"
    with pytest.raises(SystemExit, match=newest):
        check_train_arguments(resume_argv("--trained-agent", " "))


def test_a_resume_from_a_run_folder_takes_its_newest_checkpoint(tmp_path, capsys):
    run = tmp_path / "JacoPick-v0_1"
    with pytest.raises(SystemExit, match="holds no checkpoint_"):
        check_train_arguments(resume_argv("-i", str(tmp_path)))
    run.mkdir()
    for steps in (2000, 10000, 300):
        (run / f"checkpoint_{steps}_steps.zip").write_bytes(b"")
    (run / "JacoPick-v0.zip").write_bytes(b"")
    assert latest_checkpoint(run) == run / "checkpoint_10000_steps.zip"
    argv = check_train_arguments(resume_argv("-i", str(run), "-n", "20000"))
    assert argv == resume_argv("-i", str(run / "checkpoint_10000_steps.zip"), "-n", "20000")
    assert "checkpoint_10000_steps.zip" in capsys.readouterr().out
    inline = check_train_arguments(resume_argv(f"--trained-agent={run}"))[-1]
    assert inline == f"--trained-agent={run}/checkpoint_10000_steps.zip"


def test_a_missing_or_unreadable_checkpoint_is_named(tmp_path):
    run = tmp_path / "JacoPick-v0_1"
    run.mkdir()
    (run / "checkpoint_300_steps.zip").write_bytes(b"not a zip")
    beside = r"checkpoint_400_steps\.zip: no such file; the checkpoints beside it: checkpoint_300"
    with pytest.raises(SystemExit, match=beside):
        check_train_arguments(resume_argv("-i", str(run / "checkpoint_400_steps.zip")))
    with pytest.raises(SystemExit, match=r"checkpoint_300_steps\.zip: not a readable model or checkpoint"):
        check_train_arguments(resume_argv("-i", str(run / "checkpoint_300_steps.zip")))
    (run / "notes.txt").write_text("")
    with pytest.raises(SystemExit, match=r"notes\.txt: not a model zip"):
        check_train_arguments(resume_argv("-i", str(run / "notes.txt")))


def test_a_wrong_env_id_is_one_line_with_the_close_ids():
    with pytest.raises(SystemExit) as exit_:
        check_train_arguments(["--algo", "sac_sbd", "--env", "JacoPik-v0"])
    message = str(exit_.value)
    assert "\n" not in message and "Unknown env id 'JacoPik-v0': did you mean JacoPick-v0" in message
    assert check_train_arguments(["--algo", "sac_sbd", "--env", "JacoPick-v0", "-n", "5"])[-1] == "5", "a good line passes"


def test_rl_zoo3_train_checks_its_arguments_through_the_hook(tmp_path):
    """The literal command, as a new process: the hook puts the check in front of rl_zoo3's own train()."""
    command = [sys.executable, "-m", "rl_zoo3.cli", "train", "--algo", "sac_sbd", "--env", "JacoPick-v0", "-i", ""]
    result = subprocess.run(command, cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    assert result.returncode == 1 and "-i was given an empty path" in result.stderr, result.stderr[-2000:]
    assert not (tmp_path / "logs").exists(), "no run was started"


def test_one_reader_of_the_hyperparameter_files(tmp_path):
    """yml_entry reads an env's entry, else the default one, as rl_zoo3 does; the method runner reads through it."""
    config = tmp_path / "algo.yml"
    config.write_text("default: {learning_rate: 0.1}\nPointReach-v0: {learning_rate: 0.2}\n")
    assert yml_entry(config, "PointReach-v0") == {"learning_rate": 0.2}
    assert yml_entry(config, "TwoPointReach-v0") == {"learning_rate": 0.1}
    config.write_text("PointReach-v0: {learning_rate: 0.2}\n")
    with pytest.raises(ValueError, match="has no entry for TwoPointReach-v0 and no default entry"):
        yml_entry(config, "TwoPointReach-v0")
    for method in METHODS:
        for task in TASKS:
            assert hyperparams(method, task) == yml_entry(get_method(method).config_path, task)
            assert yaml.safe_load(get_method(method).config_path.read_text())[task] == hyperparams(method, task)
