"""python -m sb3_sbd table: finished runs in RL Zoo's layout -> the paper's Table 1 and learning curves."""

from __future__ import annotations

import json
import pathlib
import zipfile
from collections import OrderedDict

import numpy as np
import pytest
import yaml
from gymnasium import spaces

from sb3_sbd.analysis.evaluation import success_curve
from sb3_sbd.composition import FrozenPrimitive
from sb3_sbd.experiments import methods, table, zoo
from sb3_sbd.experiments.registry import run_logs


def fake_run(
    root: pathlib.Path,
    method: str,
    task: str,
    run_id: int,
    evaluations: list[list[bool]],
    config: dict | None = None,
    steps: tuple[int, int] = (1000, 1000),
    trained_agent: str = "",
) -> pathlib.Path:
    """
    A run folder as RL Zoo writes it: evaluations.npz, a monitor file with is_success, the saved arguments (``-i``
    as ``trained_agent``) and config, and a final model whose JSON says it reached ``steps[0]`` of ``steps[1]``
    (only those fields: the table reads nothing else).
    """
    run = root / method / methods.METHODS[method].algo / f"{task}_{run_id}"
    (run / task).mkdir(parents=True)
    (run / task / "args.yml").write_text(yaml.dump({"env": task, "seed": 0, "trained_agent": trained_agent}))
    with zipfile.ZipFile(run / f"{task}.zip", "w") as archive:
        archive.writestr("data", json.dumps({"num_timesteps": steps[0], "_total_timesteps": steps[1]}))
    successes = np.array(evaluations, dtype=bool)
    np.savez(
        run / "evaluations.npz",
        timesteps=np.arange(1, len(evaluations) + 1) * 100,
        results=successes * 10.0,
        ep_lengths=np.full(successes.shape, 100),
        successes=successes,
    )
    lines = ["#" + json.dumps({"t_start": 0.0, "env_id": task}), "r,l,t,is_success"]
    lines += [f"{float(s)},100,{i},{bool(s)}" for i, s in enumerate(successes.reshape(-1))]
    (run / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    (run / task / "config.yml").write_text(yaml.dump(OrderedDict(sorted((config or {"policy": "MlpPolicy"}).items()))))
    return run


def primitive(path: pathlib.Path, steps: int) -> str:
    weights = [(np.zeros((2, 6)), np.zeros(2))]
    box = spaces.Box(-1, 1, (4,), dtype=np.float32)
    FrozenPrimitive(weights, box, spaces.Box(-1, 1, (2,), dtype=np.float32), 2, metadata={"num_timesteps": steps}).save(path)
    return str(path)


@pytest.fixture
def logs(tmp_path: pathlib.Path) -> pathlib.Path:
    root = tmp_path / "logs"
    # RL on Pick-Push-Place, two seeds: only the last evaluation of each counts (3 of 8 pooled episodes succeed).
    fake_run(root, "rl", "JacoPickPushPlace-v0", 1, [[True, True, True, True], [True, False, False, False]])
    fake_run(root, "rl", "JacoPickPushPlace-v0", 2, [[True, True, False, False]], steps=(500_000, 500_000))
    fake_run(root, "marl", "AntPush-v0", 1, [[False] * 5])
    pick, push = primitive(tmp_path / "pick.npz", 300), primitive(tmp_path / "push.npz", 500)
    hierarchical = {"primitives": {"right": [pick, push], "left": [push]}, "skill_interval": 5}
    wrapper = [{"sb3_sbd.composition.HierarchicalSkillEnv": hierarchical}]
    fake_run(root, "modular-sbd", "JacoPickPushPlace-v0", 1, [[True] * 9 + [False]], {"env_wrapper": wrapper})
    (root / "rl" / "sac" / "JacoPickPushPlace-v0_3").mkdir()  # started, never evaluated
    (root / "rl" / "sac" / "Pendulum-v1_1").mkdir()
    return root


def test_table_rows(logs: pathlib.Path, tmp_path: pathlib.Path, capsys) -> None:
    out = tmp_path / "docs" / "results.md"
    assert table.main([str(logs), "--out", str(out), "--window", "2"]) == 0
    text = out.read_text()
    assert "| method | JacoPickPushPlace-v0 | AntPush-v0 |" in text
    assert "| RL | 0.375 +- 0.484 |  |" in text
    assert "| MARL |  | 0.000 +- 0.000 |" in text
    assert "| Modular-SBD | 0.900 +- 0.300 |  |" in text
    # seeds 0.25 and 0.5: pooled 3 of 8, across seeds 0.375 +- 0.125; the runs' env steps (a modular run's meta steps
    # x T_low), the paper's figure and its env steps beside them
    row = "| JacoPickPushPlace-v0 | RL | 2 | 8 | 0.375 +- 0.484 | 0.375 +- 0.125 | 1k-500k | 0.000 +- 0.000 | 2.9M |"
    assert row in text
    row = "| JacoPickPushPlace-v0 | Modular-SBD | 1 | 10 | 0.900 +- 0.300 | 0.900 +- 0.000 | 5k | 0.902 +- 0.298 | 2M |"
    assert row in text
    assert "| AntPush-v0 | MARL | 1 | 5 | 0.000 +- 0.000 | 0.000 +- 0.000 | 1k | 0.000 +- 0.000 | 3M |" in text
    assert text.index("| RL |") < text.index("| MARL |") < text.index("| Modular-SBD |"), "Table 1's order"
    assert text.index("| JacoPickPushPlace-v0 | Modular-SBD |") < text.index("| AntPush-v0 | MARL |"), "by task"
    for task in ("JacoPickPushPlace-v0", "AntPush-v0"):
        assert (out.parent / f"results_{task}.png").stat().st_size > 0
        assert f"![learning curves](results_{task}.png)" in text
    assert "No finished run of: RL on JacoBarMoving-v0, RL on AntPush-v0, MARL on JacoPickPushPlace-v0, " in text
    assert "Modular-SBD on JacoBarMoving-v0, Modular-SBD on AntPush-v0." in text
    assert "MARL on AntPush-v0" not in text.split("No finished run of:")[1]
    err = capsys.readouterr().err
    assert "JacoPickPushPlace-v0_3: no evaluations.npz" in err and "Pendulum-v1_1: not a run of one of the tasks" in err


def test_interrupted_and_killed_runs_are_left_out(logs: pathlib.Path, capsys) -> None:
    """RL Zoo saves a final model on Ctrl-C, and a killed run leaves its evaluations: neither is a finished run."""
    fake_run(logs, "rl", "AntPush-v0", 1, [[True] * 4], steps=(2500, 4000))
    killed = fake_run(logs, "rl", "AntPush-v0", 2, [[True] * 4])
    (killed / "AntPush-v0.zip").unlink()
    runs = table.collect_runs(logs)
    assert "AntPush-v0" not in runs.results["rl"], "only the two finished Pick-Push-Place runs of RL count"
    assert len(runs.results["rl"]["JacoPickPushPlace-v0"]) == 2
    skipped = "\n".join(runs.skipped)
    assert "AntPush-v0_1: its final model stopped at 2500 of 4000 steps: the run was interrupted" in skipped
    assert "AntPush-v0_2: no final model AntPush-v0.zip: the run did not finish" in skipped


def test_a_resumed_run_is_one_row_and_one_curve(logs: pathlib.Path, tmp_path: pathlib.Path) -> None:
    """methods train --resume continues a stopped run in a new folder from the old one's checkpoint."""
    stopped = fake_run(logs, "rl-sbd", "AntPush-v0", 1, [[True, False, True, False, True]])
    (stopped / "AntPush-v0.zip").unlink()  # killed after its checkpoint at 300 steps and two more episodes
    checkpoint = stopped / "checkpoint_300_steps.zip"
    with zipfile.ZipFile(checkpoint, "w") as archive:
        archive.writestr("data", json.dumps({"num_timesteps": 300, "_total_timesteps": 500}))
    resumed = fake_run(logs, "rl-sbd", "AntPush-v0", 2, [[False, False]], steps=(500, 500), trained_agent=str(checkpoint))
    runs = table.collect_runs(logs)
    assert [run for run, _ in runs.results["rl-sbd"]["AntPush-v0"]] == [resumed], "one seed, from the resumed folder"
    assert f"{stopped}: resumed in {resumed}, whose row and curve hold it" in runs.skipped
    assert table.run_env_steps(resumed, "AntPush-v0") == 500
    relative = fake_run(
        logs, "rl-sbd", "AntPush-v0", 3, [[False]], trained_agent="logs/rl-sbd/joint_sbd/AntPush-v0_1/" + checkpoint.name
    )
    assert zoo.resumed_from(relative) == (stopped, 300), "a relative -i, read from another folder than the run's"
    steps, success = success_curve(run_logs(resumed), window=5)
    np.testing.assert_array_equal(steps, [100, 200, 300, 400, 500])  # the stopped folder's first three, then two
    assert success[-1] == pytest.approx(2 / 5)


def test_resume_chains_read_from_the_runs_arguments(tmp_path: pathlib.Path) -> None:
    first = fake_run(tmp_path, "rl", "AntPush-v0", 1, [[True]])
    assert zoo.resume_chain(first) == ([first], [])
    outside = tmp_path / "pretrained.zip"  # -i of a model that is not in a run folder: a run of its own
    outside.write_bytes(b"")
    assert zoo.resumed_from(fake_run(tmp_path, "rl", "AntPush-v0", 2, [[True]], trained_agent=str(outside))) is None
    gone = fake_run(tmp_path, "rl", "AntPush-v0", 3, [[True]], trained_agent=str(first / "checkpoint_9_steps.zip"))
    with pytest.raises(FileNotFoundError, match=r"checkpoint_9_steps\.zip, which is gone"):
        zoo.resume_chain(gone)
    with pytest.raises(ValueError, match="not an RL Zoo run folder"):
        zoo.resumed_from(tmp_path)
    # two folders that name each other's checkpoints (copied by hand) would loop
    for run, other in ((first, gone), (gone, first)):
        with zipfile.ZipFile(run / "checkpoint_9_steps.zip", "w") as archive:
            archive.writestr("data", json.dumps({"num_timesteps": 9}))
        (run / "AntPush-v0" / "args.yml").write_text(
            yaml.dump({"env": "AntPush-v0", "trained_agent": str(other / "checkpoint_9_steps.zip")})
        )
    with pytest.raises(ValueError, match="resume chain comes back"):
        zoo.resume_chain(first)


def test_modular_runs_are_charged_their_primitives_once(logs: pathlib.Path) -> None:
    run = logs / "modular-sbd" / "ppo" / "JacoPickPushPlace-v0_1"
    assert table.charged_steps(run) == 800
    assert table.charged_steps(logs / "marl" / "sac" / "AntPush-v0_1") == 0


@pytest.mark.parametrize("charge", [True, False, None])
def test_curves_charge_primitive_steps_as_an_option(logs: pathlib.Path, tmp_path: pathlib.Path, monkeypatch, charge) -> None:
    """Charged only when asked (None: no flag): a small run's curve shifted by 1M primitive steps shows nothing."""
    drawn: dict[str, dict[str, int]] = {}

    def plot(runs, path, primitive_steps=None, **kwargs):
        drawn[pathlib.Path(path).name] = dict(primitive_steps or {})

    monkeypatch.setattr(table, "plot_success_curves", plot)
    flag = {True: ["--charge-primitives"], False: ["--no-charge-primitives"], None: []}[charge]
    assert table.main([str(logs), "--out", str(tmp_path / "r.md"), "--window", "2", *flag]) == 0
    assert drawn["r_JacoPickPushPlace-v0.png"] == {"RL": 0, "Modular-SBD": 800 if charge else 0}


def test_no_runs(tmp_path: pathlib.Path) -> None:
    assert table.main([str(tmp_path / "missing")]) == 2
    assert table.main([str(tmp_path), "--out", str(tmp_path / "r.md")]) == 1


def test_table_of_tiny_real_runs(tmp_path: pathlib.Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    train = ["train", "rl", "AntPush-v0", "--seeds", "0", "1", "-n", "200", "--eval-episodes", "2", "--n-evals", "1"]
    assert methods.main([*train, "--verbose", "0", "--hyperparams", "learning_starts:150", "gradient_steps:2"]) == 0
    assert table.main(["logs", "--out", "results.md", "--window", "5"]) == 0
    text = (tmp_path / "results.md").read_text()
    assert "| AntPush-v0 | RL | 2 | 4 | " in text and (tmp_path / "results_AntPush-v0.png").is_file()


def test_default_output_is_next_to_the_runs(logs: pathlib.Path, tmp_path: pathlib.Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert table.main([str(logs), "--window", "2"]) == 0
    assert "| RL | 0.375 +- 0.484 |  |" in (logs / "results.md").read_text()
    assert (logs / "results_AntPush-v0.png").is_file()
    assert not (tmp_path / "docs").exists(), "the project's docs/results.md is written only when --out names it"
