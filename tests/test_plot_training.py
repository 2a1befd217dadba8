"""Training curves from Monitor files (python -m sb3_sbd plot_training)."""

import json

import numpy as np
import pandas as pd
import pytest
from run_folders import checkpoint, zoo_folder

from sb3_sbd.analysis.evaluation import RunLogs
from sb3_sbd.experiments.diagnostics.plot_training import main, success_curve
from sb3_sbd.experiments.registry import run_logs


def write_monitor(folder, lengths, successes):
    folder.mkdir(parents=True)
    frame = pd.DataFrame({"r": 0.0, "l": lengths, "t": np.arange(len(lengths), dtype=float), "is_success": successes})
    with open(folder / "0.monitor.csv", "w") as file:
        file.write("#" + json.dumps({"t_start": 0, "env_id": "x"}) + "\n")
        frame.to_csv(file, index=False)


def test_success_per_window_of_env_steps(tmp_path):
    write_monitor(tmp_path / "a", [100, 100, 50, 50], [False, False, True, False])
    steps, shares = success_curve(RunLogs((tmp_path / "a",)), window=200)
    np.testing.assert_array_equal(steps, [200, 400])
    np.testing.assert_allclose(shares, [0.0, 0.5])


def test_a_resumed_run_continues_from_its_checkpoint(tmp_path, capsys):
    """The stopped folder's episodes after the checkpoint were taken again by the resumed run: they are left out."""
    first = zoo_folder(tmp_path / "AntPush-v0_1", [1000, 1000, 500, 500, 1000], [False, False, True, False, True])
    second = zoo_folder(tmp_path / "AntPush-v0_2", [1000, 1000], [True, True], checkpoint(first / "c.zip", 3000))
    steps, shares = success_curve(run_logs(second), window=2000)
    np.testing.assert_array_equal(steps, [2000, 4000, 6000])
    np.testing.assert_allclose(shares, [0.0, 2 / 3, 1.0])  # the second folder starts at 3000: its first ends at 4000
    assert main([str(second), "--labels", "ant", "--window", "2000", "--out", str(tmp_path / "c.png")]) == 0
    assert "ant: 2k 0.00, 4k 0.67, 6k 1.00" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main([f"{first}+{second}", "--out", str(tmp_path / "c.png")])
    assert "name a resumed run by its last folder" in capsys.readouterr().err


def test_the_command_writes_its_figure_and_names_bad_folders(tmp_path):
    write_monitor(tmp_path / "a", [100, 100], [False, True])
    out = tmp_path / "curve.png"
    assert main([str(tmp_path / "a"), "--labels", "a", "--window", "100", "--out", str(out)]) == 0
    assert out.stat().st_size > 0
    with pytest.raises(FileNotFoundError, match=r"no \*\.monitor\.csv"):
        main([str(tmp_path), "--out", str(out)])


def test_a_folder_of_a_resumed_run_without_monitor_files_is_named(tmp_path):
    first = zoo_folder(tmp_path / "AntPush-v0_1", [1000, 1000], [False, True])
    second = zoo_folder(tmp_path / "AntPush-v0_2", [1000], [True], checkpoint(first / "c.zip", 2000))
    (first / "0.monitor.csv").unlink()
    with pytest.raises(FileNotFoundError, match=r"AntPush-v0_1 holds no \*\.monitor\.csv"):
        success_curve(run_logs(second), window=1000)
