"""
The README's commands, as written, at a tiny budget: the RL Zoo quick start runs here in order (train, resume from
the run folder, enjoy, record_video, plot_train) and must resume, not start again; every other command of the
README is named with the test that runs it, so that a command added to the README without a test fails here.
"""

from __future__ import annotations

import importlib
import pathlib
import re
import runpy
import shlex
import sys

import pytest

from sb3_sbd.common.save_util import training_progress
from sb3_sbd.experiments import zoo, zoo_headless

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()

#: The README's commands run elsewhere, and where (the install line is CI's own: .ci/run).
COVERED = {
    'pip install torch==2.13.0 && pip install ".[plots]" && python examples/compose.py': (
        "test_compose (its default, slow), .ci/run (which installs .[tests], which holds plots)"
    ),
    'pip install ".[tests]" && MUJOCO_GL=egl pytest': ".ci/run",
    "python examples/compose.py": "test_compose.py::test_default_run_on_jaco (slow)",
    "python examples/compose.py --modular --video": "test_compose.py::test_small_run_on_a_toy_task",
    "rl_zoo3 train --algo ppo --env JacoPickPushPlace-v0 -conf hyperparams/ppo.yml -n 10000": (
        "test_compose.py::test_rl_zoo_trains_the_meta_policy"
    ),
    "python -m sb3_sbd methods list": "test_cli.py::test_python_dash_m_methods_runs_without_a_warning",
    "python -m sb3_sbd methods train all all -n 2000 --eval-episodes 2": "test_baselines.py::test_method_runs_end_to_end",
    "python -m sb3_sbd table logs/": "test_table.py::test_table_rows",
}

#: The tiny budget of each RL Zoo quick-start command: the README's value -> the test's.
TINY = {"-n 2000": "-n 300", "-n 4000": "-n 500", "-n 200": "-n 3", "-w 5": "-w 2"}


def bash_commands(text: str) -> list[str]:
    """The command lines of the README's bash blocks, comments removed."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.DOTALL):
        for line in block.splitlines():
            command = line.split("  #")[0].strip()
            if command:
                commands.append(command)
    return commands


def zoo_block() -> list[str]:
    section = README.split("## Quick start with RL Zoo", 1)[1]
    return bash_commands(section.split("\n## ", 1)[0])


def test_every_readme_command_is_run_by_a_test():
    commands = bash_commands(README)
    untested = [c for c in commands if c not in COVERED and c not in zoo_block()]
    assert not untested, f"README commands that no test runs: {untested}"
    assert [c for c in COVERED if c not in commands] == [], "COVERED names commands the README no longer has"


def run_zoo_command(command: str, monkeypatch) -> None:
    """One of the README's RL Zoo commands in this process, at the tiny budget, as its console script runs it."""
    for written, tiny in TINY.items():
        command = re.sub(rf"{re.escape(written)}\b", tiny, command)
    argv = shlex.split(command)
    if argv[:2] == ["rl_zoo3", "train"]:
        argv += ["-params", "learning_starts:150", "gradient_steps:5"]
    if argv[:3] == ["python", "-m", "rl_zoo3.record_video"]:
        monkeypatch.setattr(sys, "argv", ["record_video", *argv[3:]])
        runpy.run_module("rl_zoo3.record_video", run_name="__main__")
        return
    assert argv[0] == "rl_zoo3", command
    monkeypatch.setattr(sys, "argv", [f"rl_zoo3 {argv[1]}", *argv[2:]])
    if argv[1] == "train":
        import rl_zoo3.train

        zoo.patch_train(rl_zoo3.train)  # what the hook does when rl_zoo3 imports it
        rl_zoo3.train.train()
    elif argv[1] == "enjoy":
        import rl_zoo3.enjoy

        rl_zoo3.enjoy.enjoy()
    elif argv[1] == "plot_train":
        plot_module = importlib.import_module("rl_zoo3.plots.plot_train")
        monkeypatch.setattr(plot_module, "plt", plot_module.plt)
        monkeypatch.setattr(plot_module, "plot_train", plot_module.plot_train)
        zoo_headless.save_plots_without_display(plot_module)
        plot_module.plot_train()
    else:
        raise AssertionError(f"no way to run {command}")


def test_the_rl_zoo_quick_start_as_written(tmp_path, monkeypatch, capsys):
    """train, resume (which must go on from the checkpoint, not start again), enjoy, record_video, plot_train."""
    import matplotlib.pyplot as plt

    zoo.register_algos()
    zoo.patch_experiment_manager()
    zoo_headless.render_without_display()
    monkeypatch.setattr(zoo_headless, "has_display", lambda: False)
    monkeypatch.chdir(tmp_path)
    commands = zoo_block()
    assert [shlex.split(c)[:2] for c in commands] == [
        ["rl_zoo3", "train"],
        ["rl_zoo3", "train"],
        ["rl_zoo3", "enjoy"],
        ["python", "-m"],
        ["rl_zoo3", "plot_train"],
    ]
    runs = tmp_path / "logs" / "sac_sbd"

    run_zoo_command(commands[0], monkeypatch)
    out = capsys.readouterr().out
    assert "sac_sbd.yml" in out, "the package's hyperparameter file is the default config"
    # SAC-SBD trains after whole episodes: the run ends at 300 steps, or past it when an episode ended early
    reached, _ = training_progress(runs / "JacoPick-v0_1" / "JacoPick-v0.zip")
    assert reached is not None and 300 <= reached < 400
    assert (runs / "JacoPick-v0_1" / f"checkpoint_{reached}_steps.zip").is_file()

    run_zoo_command(commands[1], monkeypatch)
    out = capsys.readouterr().out
    assert f"Resuming from the newest checkpoint of logs/sac_sbd/JacoPick-v0_1: checkpoint_{reached}_steps.zip" in out
    left = f"{500 - reached} steps are left to the target of 500"
    assert f"at step {reached}: -n (or the yml's n_timesteps) is the run's total, so {left}" in out
    assert "The resumed run writes to logs/sac_sbd/JacoPick-v0_2" in out
    final, target = training_progress(runs / "JacoPick-v0_2" / "JacoPick-v0.zip")
    assert target == 500 and final is not None and 500 <= final < 600
    monitor = (runs / "JacoPick-v0_2" / "0.monitor.csv").read_text().splitlines()[2:]
    trained = sum(int(line.split(",")[1]) for line in monitor)
    assert trained <= final - reached, f"the resumed run trained {final - reached} steps from the checkpoint, not 500"

    run_zoo_command(commands[2], monkeypatch)
    captured = capsys.readouterr()
    assert "Episode Length" in captured.out and "no display, so no window" in captured.err

    run_zoo_command(commands[3], monkeypatch)
    assert list((tmp_path / "logs").rglob("*.mp4"))

    run_zoo_command(commands[4], monkeypatch)
    plt.close("all")
    assert (runs / "training_success_rate.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("command", [c for c in bash_commands(README) if c.startswith("rl_zoo3 train --algo sac_sbd")])
def test_readme_resume_refuses_a_missing_run_folder(command, tmp_path, monkeypatch):
    """Before any run exists, the resume line is an error naming what it looked for, not a new run."""
    monkeypatch.chdir(tmp_path)
    argv = shlex.split(command)[2:]
    if "-i" in argv:
        with pytest.raises(SystemExit, match="no such file"):
            zoo.check_train_arguments(argv)
    else:
        assert zoo.check_train_arguments(argv) == argv
