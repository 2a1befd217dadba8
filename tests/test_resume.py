"""python -m sb3_sbd methods train --resume after a kill: finished runs skipped, a stopped one resumed from its newest
checkpoint, evaluated once at its end, into the table."""

import pathlib

import numpy as np
import pytest

from sb3_sbd.analysis.evaluation import training_episodes
from sb3_sbd.experiments import methods, table
from sb3_sbd.experiments.registry import METHODS, TASKS, hyperparams, run_logs

# two PPO rollouts of 40 meta steps (one Ant Push episode each, T_low 5), a checkpoint after each
TINY = ["train", "modular-sbd", "AntPush-v0", "--seeds", "0", "-n", "80", "--eval-episodes", "1", "--n-evals", "1"]
TINY += ["--verbose", "0", "--hyperparams", "n_steps:40", "batch_size:40", "n_epochs:1"]
TINY += ["callback:[{'sb3_sbd.common.checkpoints.ResumableCheckpointCallback':{'save_freq':40}}]"]


def test_resume_continues_a_killed_run_from_its_newest_checkpoint_into_the_table(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert methods.run_folders("logs", "modular-sbd", "AntPush-v0", 0) == []
    assert methods.main(TINY) == 0
    runs = pathlib.Path("logs/modular-sbd/ppo")
    first = runs / "AntPush-v0_1"
    assert methods.finished_run(methods.run_folders("logs", "modular-sbd", "AntPush-v0", 0), 80) == first
    # what a kill between the two checkpoints leaves: the first checkpoint, no final model
    for path in [first / "AntPush-v0.zip", *first.glob("checkpoint_80_steps.*")]:
        path.unlink()
    folders = methods.run_folders("logs", "modular-sbd", "AntPush-v0", 0)
    assert methods.finished_run(folders, 80) is None
    assert methods.resume_point(folders) == first / "checkpoint_40_steps.zip"
    assert methods.run_folders("logs", "modular-sbd", "AntPush-v0", 1) == [], "another seed's runs are not this seed's"
    capsys.readouterr()

    assert methods.main([*TINY, "--resume"]) == 0
    out = capsys.readouterr().out
    assert f"-i {first / 'checkpoint_40_steps.zip'} --eval-freq 40" in out, "one evaluation, at the end of the 40 left"
    assert "at step 40: -n (or the yml's n_timesteps) is the run's total, so 40 steps are left to the target of 80" in out
    second = runs / "AntPush-v0_2"
    assert methods.finished_run(methods.run_folders("logs", "modular-sbd", "AntPush-v0", 0), 80) == second

    assert table.main(["logs", "--out", "results.md", "--window", "1"]) == 0
    captured = capsys.readouterr()
    assert "| AntPush-v0 | Modular-SBD | 1 | 1 | " in (tmp_path / "results.md").read_text()
    assert f"skipped {first}: resumed in {second}, whose row and curve hold it" in captured.err
    # the curve: the killed folder's episodes up to the checkpoint (one of its two), then the resumed folder's
    logs = run_logs(second)
    assert logs.folders == (first, second) and logs.resumed_at == (40,) and logs.skill_interval == 5
    lengths = training_episodes(first)["l"].to_numpy()
    before = lengths[np.cumsum(-(-lengths // 5)) <= 40]  # episodes that ended within 40 meta steps of T_low 5
    assert 0 < len(before) < len(lengths)
    resumed = training_episodes(second)["l"].to_numpy()
    np.testing.assert_array_equal(training_episodes(logs)["l"], np.concatenate([before, resumed]))

    assert methods.main([*TINY, "--resume"]) == 0
    assert f"finished already in {second}, skipped" in capsys.readouterr().out
    assert sorted(path.name for path in runs.iterdir()) == ["AntPush-v0_1", "AntPush-v0_2"], "nothing trained again"


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_saves_resumable_checkpoints_on_every_task(method):
    """Without a checkpoint in its yml, --resume would start a stopped run again from step 0."""
    for task in TASKS:
        callbacks = hyperparams(method, task).get("callback") or []
        names = [next(iter(c)) if isinstance(c, dict) else c for c in callbacks]
        assert "sb3_sbd.common.checkpoints.ResumableCheckpointCallback" in names, f"{method} on {task}"


def test_resume_continues_a_stopped_joint_sbd_run(tmp_path, monkeypatch, capsys):
    """RL-SBD (JointSBD: SAC-SBD under a PPO meta policy) resumes from its checkpoint with its replay buffer."""
    monkeypatch.chdir(tmp_path)
    tiny = ["train", "rl-sbd", "JacoBarMoving-v0", "--seeds", "0", "-n", "400", "--eval-episodes", "1", "--n-evals", "1"]
    tiny += ["--verbose", "0", "--hyperparams", "learning_starts:100", "gradient_steps:1"]
    tiny += ["callback:[{'sb3_sbd.common.checkpoints.ResumableCheckpointCallback':{'save_freq':200}}]"]
    assert methods.main(tiny) == 0
    first = pathlib.Path("logs/rl-sbd/joint_sbd/JacoBarMoving-v0_1")
    assert (first / "checkpoint_200_steps.replay_buffer.npz").is_file()
    for path in [first / "JacoBarMoving-v0.zip", *first.glob("checkpoint_400_steps.*")]:
        path.unlink()
    capsys.readouterr()
    assert methods.main([*tiny, "--resume"]) == 0
    assert f"-i {first / 'checkpoint_200_steps.zip'} --eval-freq 200" in capsys.readouterr().out
    second = pathlib.Path("logs/rl-sbd/joint_sbd/JacoBarMoving-v0_2")
    assert methods.finished_run(methods.run_folders("logs", "rl-sbd", "JacoBarMoving-v0", 0), 400) == second
