"""Checkpoints resume a training exactly: model, replay buffer, discriminator, optimizers, step count and z sequence."""

from __future__ import annotations

import copy
import io
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_sbd import SACSBD
from sb3_sbd.common import checkpoints
from sb3_sbd.common.checkpoints import ResumableCheckpointCallback, load_checkpoint, read_checkpoint_record
from sb3_sbd.common.save_util import CorruptFileError, training_progress
from sb3_sbd.experiments.methods import zoo_train
from sb3_sbd.experiments.zoo import patch_experiment_manager, read_run
from sb3_sbd.sac_sbd.buffers import LatentReplayBuffer

BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
TINY = dict(learning_starts=100, batch_size=32, buffer_size=2000, train_freq=(1, "episode"), gradient_steps=5, seed=0)


def make_env() -> gym.Env:
    return gym.make("Pendulum-v1", max_episode_steps=50)


def snapshot(model: SACSBD) -> dict:
    """What a resumed run must get back, copied at the moment of the checkpoint."""
    buffer = model.replay_buffer
    return {
        "policy": {k: v.detach().clone() for k, v in model.policy.state_dict().items()},
        # the actor's optimizer holds the discriminator's parameters too (its loss joins the actor's, as the reference's)
        "optimizers": {name: copy.deepcopy(getattr(model, name).optimizer.state_dict()) for name in ("actor", "critic")},
        "ent_coef_optimizer": copy.deepcopy(model.ent_coef_optimizer.state_dict()),
        "log_ent_coef": model.log_ent_coef.detach().clone(),
        "buffer": {name: getattr(buffer, name)[: buffer.pos].copy() for name in BUFFER_FIELDS},
        "pos": buffer.pos,
        "num_timesteps": model.num_timesteps,
        "n_updates": model._n_updates,
        "z_rng": checkpoints._latent_env(model).get_rng_state(),
    }


class SnapshotCheckpoints(ResumableCheckpointCallback):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.snapshots: dict[int, dict] = {}

    def save(self) -> pathlib.Path:
        path = super().save()
        self.snapshots[self.model.num_timesteps] = snapshot(self.model)
        return path


def assert_nested_equal(a, b, where="") -> None:
    if isinstance(a, th.Tensor):
        assert th.equal(a, b), where
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_nested_equal(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_nested_equal(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """400 steps with checkpoints every 150 (at rollout starts: 150, 300), and at the end (400)."""
    folder = tmp_path_factory.mktemp("checkpoints")
    callback = SnapshotCheckpoints(150, folder, keep_buffers=2, verbose=0)
    model = SACSBD("MlpPolicy", make_env(), diversity_coef=0.5, **TINY)
    model.learn(400, callback=callback)
    return folder, callback, model


def test_checkpoints_are_written_at_the_interval_and_old_buffers_pruned(trained):
    folder, callback, _ = trained
    assert sorted(callback.snapshots) == [150, 300, 400]
    assert sorted(p.name for p in folder.iterdir()) == [
        "checkpoint_150_steps.zip",
        "checkpoint_300_steps.replay_buffer.npz",
        "checkpoint_300_steps.zip",
        "checkpoint_400_steps.replay_buffer.npz",
        "checkpoint_400_steps.zip",
    ]
    record = read_checkpoint_record(folder / "checkpoint_300_steps.zip")
    assert record["num_timesteps"] == 300 and record["target"] == 400
    assert record["buffer"] == "checkpoint_300_steps.replay_buffer.npz"
    assert callback.snapshots[300]["pos"] == 300, "every counted step is in the buffer"
    assert training_progress(folder / "checkpoint_300_steps.zip") == (300, 400)


def test_resume_restores_everything_and_trains_on(trained):
    """As if the run was killed after the checkpoint at 300: what comes back equals what was there."""
    folder, callback, _ = trained
    expected = callback.snapshots[300]
    model = load_checkpoint(SACSBD, folder / "checkpoint_300_steps.zip", env=make_env())
    assert not hasattr(model, checkpoints.RECORD)
    assert model.num_timesteps == 300 and model._n_updates == expected["n_updates"]
    restored = snapshot(model)
    for key in ("policy", "optimizers", "ent_coef_optimizer", "log_ent_coef", "buffer", "pos", "z_rng"):
        assert_nested_equal(restored[key], expected[key], key)
    assert any(key.startswith("discriminator.") for key in restored["policy"])
    discriminator_ids = restored["optimizers"]["actor"]["param_groups"][-1]["params"]
    actor_state = restored["optimizers"]["actor"]["state"]
    assert all(i in actor_state for i in discriminator_ids), "the discriminator's Adam moments came back"

    model.learn(100, reset_num_timesteps=False)
    assert (model.num_timesteps, model._total_timesteps) == (400, 400)
    # learning_starts=100 does not apply again: both resumed episodes ended with 5 gradient steps
    assert model._n_updates == expected["n_updates"] + 2 * 5
    # the z generator draws on from its checkpointed state, not from its seed again
    rng = np.random.default_rng()
    rng.bit_generator.state = expected["z_rng"]
    first_z = model.replay_buffer.observations[300, 0, -5:]
    np.testing.assert_array_equal(first_z, rng.standard_normal((1, 5)).astype(np.float32)[0])
    assert not np.array_equal(first_z, model.replay_buffer.observations[0, 0, -5:])


def test_buffer_is_loaded_only_from_its_own_checkpoint(trained, tmp_path):
    folder, _, _ = trained
    for name in ("checkpoint_150_steps.zip", "checkpoint_300_steps.zip", "checkpoint_400_steps.replay_buffer.npz"):
        shutil.copy(folder / name, tmp_path / name)
    with pytest.raises(FileNotFoundError, match=r"replay buffer of checkpoint checkpoint_150_steps\.zip is missing"):
        load_checkpoint(SACSBD, tmp_path / "checkpoint_150_steps.zip", env=make_env())
    without = load_checkpoint(SACSBD, tmp_path / "checkpoint_150_steps.zip", env=make_env(), load_replay_buffer=False)
    assert without.num_timesteps == 150 and without.replay_buffer.pos == 0
    # a neighbouring buffer under the checkpoint's name is refused: it was saved at another step count
    shutil.copy(tmp_path / "checkpoint_400_steps.replay_buffer.npz", tmp_path / "checkpoint_300_steps.replay_buffer.npz")
    with pytest.raises(ValueError, match="saved at 400 steps, not at the checkpoint's 300"):
        load_checkpoint(SACSBD, tmp_path / "checkpoint_300_steps.zip", env=make_env())
    with pytest.raises(ValueError, match="not a checkpoint"):
        SACSBD("MlpPolicy", make_env(), **TINY).save(tmp_path / "plain.zip")
        load_checkpoint(SACSBD, tmp_path / "plain.zip")


def damaged_copy(folder: pathlib.Path, target: pathlib.Path, how: str) -> None:
    """The checkpoints at 150 (no buffer), 300 and 400, the newest (400) damaged: ``how`` says where."""
    for name in ("checkpoint_150_steps.zip", "checkpoint_300_steps.zip", "checkpoint_300_steps.replay_buffer.npz"):
        shutil.copy(folder / name, target / name)
    for name in ("checkpoint_400_steps.zip", "checkpoint_400_steps.replay_buffer.npz"):
        raw = bytearray((folder / name).read_bytes())
        if how == "truncated" and name.endswith(".zip"):
            raw = raw[: len(raw) // 2]
        if how == "flipped" and name.endswith(".zip"):
            with zipfile.ZipFile(folder / name) as archive:
                info = archive.getinfo("policy.pth")
            raw[info.header_offset + 30 + len(info.filename) + info.file_size // 2] ^= 0x01
        if how == "buffer" and name.endswith(".npz"):
            raw = raw[: len(raw) * 99 // 100]
        (target / name).write_bytes(bytes(raw))


@pytest.mark.parametrize(
    ("how", "damage"),
    [
        ("truncated", "is a truncated zip"),
        ("flipped", "its entry 'policy.pth' fails its checksum"),
        ("buffer", r"checkpoint_400_steps\.replay_buffer\.npz is a truncated zip"),
    ],
)
def test_a_damaged_newest_checkpoint_falls_back_to_the_one_before(trained, tmp_path, how, damage):
    folder, callback, _ = trained
    damaged_copy(folder, tmp_path, how)
    newest = tmp_path / "checkpoint_400_steps.zip"
    assert checkpoints.is_checkpoint(newest), "named as a checkpoint: RL Zoo's -i resumes it through load_checkpoint"
    with pytest.warns(UserWarning, match=rf"Checkpoint checkpoint_400_steps\.zip is damaged \(.*{damage}.*\); resuming from "
                      r"checkpoint_300_steps\.zip, the newest older checkpoint that loads \(300 steps\)"):  # fmt: skip
        model = load_checkpoint(SACSBD, newest, env=make_env())
    assert model.num_timesteps == 300 and model.replay_buffer.pos == 300
    assert_nested_equal(snapshot(model)["buffer"], callback.snapshots[300]["buffer"])
    with pytest.raises(CorruptFileError, match=damage):
        load_checkpoint(SACSBD, newest, env=make_env(), fall_back=False)


def test_a_damaged_checkpoint_with_nothing_to_fall_back_on_names_both(trained, tmp_path):
    folder, _, _ = trained
    damaged_copy(folder, tmp_path, "truncated")
    for name in ("checkpoint_300_steps.zip", "checkpoint_300_steps.replay_buffer.npz"):
        (tmp_path / name).unlink()
    expected = (
        r"Checkpoint checkpoint_400_steps\.zip is damaged \(.*truncated zip.*\), and no older one replaces it: "
        r"checkpoint_150_steps\.zip: The replay buffer of checkpoint checkpoint_150_steps\.zip is missing"
    )
    with pytest.raises(CorruptFileError, match=expected):
        load_checkpoint(SACSBD, tmp_path / "checkpoint_400_steps.zip", env=make_env())
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(tmp_path / "checkpoint_400_steps.zip", alone / "checkpoint_400_steps.zip")
    with pytest.raises(CorruptFileError, match="there is no older checkpoint of its prefix"):
        load_checkpoint(SACSBD, alone / "checkpoint_400_steps.zip", env=make_env())


class CountingBuffer(LatentReplayBuffer):
    """A buffer subclass with a counter of its own (as a buffer that scores its new rows in batches keeps one)."""

    added: int = 0

    def add(self, *args, **kwargs) -> None:
        super().add(*args, **kwargs)
        self.added += 1


def test_a_buffer_subclass_counter_comes_back(tmp_path):
    model = SACSBD("MlpPolicy", make_env(), replay_buffer_class=CountingBuffer, **TINY)
    model.learn(100, callback=ResumableCheckpointCallback(100, tmp_path, verbose=0))
    resumed = load_checkpoint(SACSBD, tmp_path / "checkpoint_100_steps.zip", env=make_env())
    assert isinstance(resumed.replay_buffer, CountingBuffer) and resumed.replay_buffer.added == 100


def test_a_save_that_dies_leaves_the_previous_checkpoint(tmp_path, monkeypatch):
    model = SACSBD("MlpPolicy", make_env(), **TINY)
    callback = ResumableCheckpointCallback(100, tmp_path, verbose=0)
    model.learn(100, callback=callback)
    assert callback.last_checkpoint == tmp_path / "checkpoint_100_steps.zip"

    def die(*args, **kwargs):
        raise KeyboardInterrupt  # as a kill in the middle of writing the buffer

    monkeypatch.setattr(checkpoints, "_save_buffer", die)
    with pytest.raises(KeyboardInterrupt):
        model.learn(100, reset_num_timesteps=False, callback=callback)  # its checkpoint at 200 dies half-written
    assert not (tmp_path / "checkpoint_200_steps.zip").exists()
    assert not (tmp_path / "checkpoint_200_steps.replay_buffer.npz").exists()
    assert (tmp_path / "checkpoint_200_steps.replay_buffer.npz.tmp").exists()
    monkeypatch.undo()
    resumed = load_checkpoint(SACSBD, tmp_path / "checkpoint_100_steps.zip", env=make_env())
    assert resumed.num_timesteps == 100 and resumed.replay_buffer.pos == 100
    ResumableCheckpointCallback(100, tmp_path).init_callback(resumed)
    assert not list(tmp_path.glob("*.tmp")), "a new run's callback removes what a killed save left"


def normalized_env() -> VecNormalize:
    return VecNormalize(make_vec_env(make_env, n_envs=1, seed=0), norm_reward=False)


def test_an_on_policy_checkpoint_keeps_the_normalisation_statistics(tmp_path):
    """A PPO meta policy trains on VecNormalize (hyperparams/ppo.yml): its checkpoint resumes with the statistics."""
    model = PPO("MlpPolicy", normalized_env(), n_steps=64, batch_size=32, n_epochs=1, seed=0)
    model.learn(128, callback=ResumableCheckpointCallback(128, tmp_path, verbose=0))
    path = tmp_path / "checkpoint_128_steps.zip"
    assert read_checkpoint_record(path)["vecnormalize"] == "checkpoint_128_steps.vecnormalize.pkl"
    assert read_checkpoint_record(path)["buffer"] is None
    saved = model.get_vec_normalize_env().obs_rms

    resumed = load_checkpoint(PPO, path, env=normalized_env())
    statistics = resumed.get_vec_normalize_env().obs_rms
    assert statistics.count == saved.count > 128
    np.testing.assert_array_equal(statistics.mean, saved.mean)
    np.testing.assert_array_equal(statistics.var, saved.var)
    resumed.learn(64, reset_num_timesteps=False)
    assert resumed.num_timesteps == 192 and resumed.get_vec_normalize_env().obs_rms.count > saved.count

    with pytest.raises(ValueError, match="has no VecNormalize"):
        load_checkpoint(PPO, path, env=make_vec_env(make_env, n_envs=1))
    (tmp_path / "checkpoint_128_steps.vecnormalize.pkl").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match="not readable VecNormalize statistics"):
        load_checkpoint(PPO, path, env=normalized_env())
    (tmp_path / "checkpoint_128_steps.vecnormalize.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="normalisation statistics of the checkpoint are missing"):
        load_checkpoint(PPO, path, env=normalized_env())


class InterruptAt(BaseCallback):
    """Raises KeyboardInterrupt at step ``at``, as Ctrl-C does (RL Zoo catches it and saves the model)."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at = at

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt
        return True


def zoo_config(path: pathlib.Path, interrupt_at: int | None = None) -> str:
    callbacks: list = [{"sb3_sbd.common.checkpoints.ResumableCheckpointCallback": {"save_freq": 200, "keep_buffers": 5}}]
    if interrupt_at:
        callbacks.append({f"{__name__}.InterruptAt": {"at": interrupt_at}})
    hyper = dict(n_timesteps=600, policy="MlpPolicy", learning_starts=100, batch_size=16, buffer_size=2000, gradient_steps=1)
    path.write_text(yaml.dump({"Pendulum-v1": {**hyper, "train_freq": [1, "episode"], "callback": callbacks}}))
    return str(path)


def zoo(conf: str, *args: str) -> None:
    zoo_train(["--algo", "sac_sbd", "--env", "Pendulum-v1", "-conf", conf, "-f", "logs", "--seed", "0", *args])


def zip_entry(path: pathlib.Path, entry: str):
    with zipfile.ZipFile(path) as archive:
        return th.load(io.BytesIO(archive.read(entry)), weights_only=True)


def buffer_rows(path: pathlib.Path) -> dict[str, np.ndarray]:
    with np.load(path) as archive:
        return {name: archive[name] for name in BUFFER_FIELDS}


def test_zoo_ctrl_c_then_resume(tmp_path, monkeypatch, capsys):
    """rl_zoo3 train in this process: Ctrl-C at 450 of 600 steps, then -i from a checkpoint, to the same target."""
    patch_experiment_manager()
    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "logs" / "sac_sbd"
    zoo(zoo_config(tmp_path / "interrupted.yml", interrupt_at=450), "-n", "600", "--save-replay-buffer")
    first = read_run(runs / "Pendulum-v1_1")
    assert (first.reached, first.target, first.finished) == (450, 600, False), "RL Zoo saved it as if finished"
    with pytest.raises(ValueError, match="stopped at 450 of 600 steps: the run was interrupted"):
        first.check_finished()
    assert "Training stopped at 450 of 600 steps" in capsys.readouterr().out
    assert training_progress(runs / "Pendulum-v1_1" / "checkpoint_450_steps.zip") == (450, 600), "Ctrl-C checkpoints"

    conf = zoo_config(tmp_path / "plain.yml")
    checkpoint = runs / "Pendulum-v1_1" / "checkpoint_400_steps.zip"
    zoo(conf, "-n", "600", "-i", str(checkpoint))
    second = read_run(runs / "Pendulum-v1_2")
    assert (second.reached, second.target, second.finished) == (600, 600, True)
    saved = buffer_rows(runs / "Pendulum-v1_1" / "checkpoint_400_steps.replay_buffer.npz")
    resumed = buffer_rows(runs / "Pendulum-v1_2" / "checkpoint_600_steps.replay_buffer.npz")
    for name in BUFFER_FIELDS:  # the resumed buffer starts with the checkpoint's, not with replay_buffer.pkl's 450 rows
        assert len(saved[name]) == 400 and len(resumed[name]) == 600
        np.testing.assert_array_equal(resumed[name][:400], saved[name], err_msg=name)

    zoo(conf, "-n", "400", "-i", str(checkpoint), "--save-replay-buffer")  # resumed with nothing left to train
    third = runs / "Pendulum-v1_3" / "Pendulum-v1.zip"
    assert training_progress(third) == (400, 400)
    for entry in ("policy.pth", "actor.optimizer.pth", "critic.optimizer.pth"):
        assert_nested_equal(zip_entry(third, entry), zip_entry(checkpoint, entry), entry)

    zoo(conf, "-n", "600", "-i", str(runs / "Pendulum-v1_1" / "Pendulum-v1.zip"))  # not a checkpoint
    out = capsys.readouterr().out
    assert "Not loading" in out and "Pendulum-v1_1/replay_buffer.pkl" in out, "RL Zoo's buffer beside it is left alone"
    reached, target = training_progress(runs / "Pendulum-v1_4" / "Pendulum-v1.zip")
    assert target == 600 and reached == 650, "its count carried on from 450, by one whole 200-step episode"


def monitor_steps(run: pathlib.Path) -> int:
    """Env steps of the finished episodes in a run's Monitor file (a lower bound of the steps taken)."""
    files = list(run.glob("*.monitor.csv"))
    if not files:
        return 0
    lines = files[0].read_text().splitlines()[2:]
    return sum(int(line.split(",")[1]) for line in lines if line.count(",") >= 2)


def start_zoo(tmp_path: pathlib.Path, conf: str, *args: str):
    command = [sys.executable, "-m", "rl_zoo3.cli", "train", "--algo", "sac_sbd", "--env", "Pendulum-v1", "-conf", conf]
    command += ["-f", "logs", "--seed", "0", *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(pathlib.Path(__file__).parents[1])}
    return subprocess.Popen(
        command,
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        # a shell's background job starts with SIGINT ignored, which the child would inherit and Ctrl-C then not stop
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def wait_for_steps(process, run: pathlib.Path, steps: int, timeout: float = 300) -> int:
    start = time.monotonic()
    while monitor_steps(run) < steps:
        assert process.poll() is None, process.stdout.read()[-3000:]
        assert time.monotonic() - start < timeout, "training too slow"
        time.sleep(0.05)
    return monitor_steps(run)


def finish(process, timeout: float = 300) -> str:
    out, _ = process.communicate(timeout=timeout)
    assert process.returncode == 0, out[-3000:]
    return out


def subprocess_config(path: pathlib.Path) -> str:
    """3000 steps of 200-step episodes, 20 gradient steps after each, a checkpoint every 1000 steps."""
    callbacks = [{"sb3_sbd.common.checkpoints.ResumableCheckpointCallback": {"save_freq": 1000, "keep_buffers": 3}}]
    hyper = dict(n_timesteps=3000, policy="MlpPolicy", learning_starts=200, batch_size=64, buffer_size=10000)
    hyper.update(train_freq=[1, "episode"], gradient_steps=20, callback=callbacks)
    path.write_text(yaml.dump({"Pendulum-v1": hyper}))
    return str(path)


@pytest.mark.slow
def test_sigkill_then_resume_loses_at_most_one_interval(tmp_path):
    """kill -9 of rl_zoo3 train between two checkpoints; -i resumes with the checkpoint's buffer and networks."""
    conf = subprocess_config(tmp_path / "conf.yml")
    runs = tmp_path / "logs" / "sac_sbd"
    process = start_zoo(tmp_path, conf)
    seen = wait_for_steps(process, runs / "Pendulum-v1_1", 1600)
    process.send_signal(signal.SIGKILL)
    process.wait()
    killed_at = monitor_steps(runs / "Pendulum-v1_1")
    checkpoint = runs / "Pendulum-v1_1" / "checkpoint_1000_steps.zip"
    assert not (runs / "Pendulum-v1_1" / "checkpoint_2000_steps.zip").exists() and checkpoint.exists()
    assert not (runs / "Pendulum-v1_1" / "Pendulum-v1.zip").exists(), "a killed run has no final model"
    lost = killed_at - 1000  # steps of finished episodes after the checkpoint; the kill fell within the next 200
    assert 0 < lost < 1000, (seen, killed_at)
    print(f"SIGKILL after {killed_at} to {killed_at + 199} steps; resumed from 1000: {lost} to {lost + 199} steps lost")

    finish(start_zoo(tmp_path, conf, "-i", str(checkpoint), "-n", "1000", "--save-replay-buffer"))
    restored = runs / "Pendulum-v1_2"
    assert training_progress(restored / "Pendulum-v1.zip") == (1000, 1000)
    for entry in ("policy.pth", "actor.optimizer.pth", "critic.optimizer.pth"):
        assert_nested_equal(zip_entry(restored / "Pendulum-v1.zip", entry), zip_entry(checkpoint, entry), entry)
    resumed = SACSBD("MlpPolicy", "Pendulum-v1", buffer_size=10000)
    resumed.load_replay_buffer(restored / "replay_buffer.pkl")
    saved = buffer_rows(runs / "Pendulum-v1_1" / "checkpoint_1000_steps.replay_buffer.npz")
    assert resumed.replay_buffer.pos == 1000
    for name in BUFFER_FIELDS:
        np.testing.assert_array_equal(getattr(resumed.replay_buffer, name)[:1000], saved[name], err_msg=name)

    finish(start_zoo(tmp_path, conf, "-i", str(checkpoint)))
    assert training_progress(runs / "Pendulum-v1_3" / "Pendulum-v1.zip") == (3000, 3000)
    assert read_run(runs / "Pendulum-v1_3").finished


@pytest.mark.slow
def test_sigint_saves_a_checkpoint_and_the_run_is_flagged(tmp_path):
    conf = subprocess_config(tmp_path / "conf.yml")
    runs = tmp_path / "logs" / "sac_sbd"
    process = start_zoo(tmp_path, conf)
    wait_for_steps(process, runs / "Pendulum-v1_1", 1200)
    time.sleep(0.1)  # into the next episode, between two checkpoints
    process.send_signal(signal.SIGINT)
    out = finish(process)  # RL Zoo exits 0 after Ctrl-C
    run = read_run(runs / "Pendulum-v1_1")
    assert not run.finished and run.target == 3000 and 1000 <= run.reached < 3000
    assert f"Training stopped at {run.reached} of 3000 steps" in out
    checkpoint = runs / "Pendulum-v1_1" / f"checkpoint_{run.reached}_steps.zip"
    with np.load(checkpoint.with_name(f"checkpoint_{run.reached}_steps.replay_buffer.npz")) as archive:
        stored = len(archive["observations"])
    print(f"SIGINT at {run.reached} steps: checkpoint at {run.reached}, {stored} transitions stored")
    assert run.reached - stored in (0, 1), "at most the step being taken when Ctrl-C came is not stored"
