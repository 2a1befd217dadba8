"""python -m sb3_sbd.methods train --resume: finished runs skipped, stopped ones resumed from their newest checkpoint."""

import pathlib

from sb3_sbd import methods, table
from sb3_sbd.resume import RunState, run_state

# two PPO rollouts of 40 meta steps (one Ant Push episode each, T_low 5), a checkpoint after each
TINY = ["train", "modular-sbd", "AntPush-v0", "--seeds", "0", "-n", "80", "--eval-episodes", "1", "--n-evals", "1"]
TINY += ["--verbose", "0", "--hyperparams", "n_steps:40", "batch_size:40", "n_epochs:1"]
TINY += ["callback:[{'sb3_sbd.checkpoints.ResumableCheckpointCallback':{'save_freq':40}}]"]


def test_resume_continues_a_killed_run_from_its_newest_checkpoint_into_the_table(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    runs = pathlib.Path("logs/modular-sbd/ppo")
    assert run_state(runs, "AntPush-v0", 0).status == "new"
    assert methods.main(TINY) == 0
    first = runs / "AntPush-v0_1"
    assert run_state(runs, "AntPush-v0", 0).status == "finished"
    # what a kill between the two checkpoints leaves: the first checkpoint, no final model
    for path in [first / "AntPush-v0.zip", *first.glob("checkpoint_80_steps.*")]:
        path.unlink()
    state = run_state(runs, "AntPush-v0", 0)
    assert (state.status, state.path, state.steps) == ("stopped", first / "checkpoint_40_steps.zip", 40)
    assert run_state(runs, "AntPush-v0", 1).status == "new", "another seed's runs are not this seed's"
    capsys.readouterr()

    assert methods.main([*TINY, "--resume"]) == 0
    out = capsys.readouterr().out
    assert f"-i {first / 'checkpoint_40_steps.zip'} --eval-freq 40" in out, "one evaluation, at the end of the 40 left"
    assert "Resuming at step 40: 40 steps to the target of 80" in out
    assert run_state(runs, "AntPush-v0", 0) == RunState("finished", runs / "AntPush-v0_2")

    assert table.main(["logs", "--out", "results.md", "--window", "1"]) == 0
    captured = capsys.readouterr()
    assert "| AntPush-v0 | Modular-SBD | 1 | 1 | " in (tmp_path / "results.md").read_text()
    assert f"skipped {first}: no final model AntPush-v0.zip" in captured.err

    assert methods.main([*TINY, "--resume"]) == 0
    assert f"Modular-SBD on AntPush-v0, seed 0: finished in {runs / 'AntPush-v0_2'}, skipped" in capsys.readouterr().out
    assert sorted(path.name for path in runs.iterdir()) == ["AntPush-v0_1", "AntPush-v0_2"], "nothing trained again"


def test_a_corrupt_checkpoint_is_passed_over(tmp_path):
    run = tmp_path / "AntPush-v0_1"
    (run / "AntPush-v0").mkdir(parents=True)
    (run / "AntPush-v0" / "args.yml").write_text("env: AntPush-v0\nseed: 3\n")
    (run / "checkpoint_100_steps.zip").write_bytes(b"cut short by a kill")
    assert run_state(tmp_path, "AntPush-v0", 3).status == "new"
