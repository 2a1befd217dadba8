"""Training curves from Monitor files (python -m sb3_sbd plot_training)."""

import json

import numpy as np
import pandas as pd
import pytest

from sb3_sbd.experiments.diagnostics.plot_training import main, success_curve


def write_monitor(folder, lengths, successes):
    folder.mkdir(parents=True)
    frame = pd.DataFrame({"r": 0.0, "l": lengths, "t": np.arange(len(lengths), dtype=float), "is_success": successes})
    with open(folder / "0.monitor.csv", "w") as file:
        file.write("#" + json.dumps({"t_start": 0, "env_id": "x"}) + "\n")
        frame.to_csv(file, index=False)


def test_success_per_window_continues_a_resumed_run(tmp_path):
    write_monitor(tmp_path / "a", [100, 100, 50, 50], [False, False, True, False])
    write_monitor(tmp_path / "b", [100, 100], [True, True])
    steps, shares = success_curve([tmp_path / "a"], window=200)
    np.testing.assert_array_equal(steps, [200, 400])
    np.testing.assert_allclose(shares, [0.0, 0.5])
    steps, shares = success_curve([tmp_path / "a", tmp_path / "b"], window=200)
    np.testing.assert_array_equal(steps, [200, 400, 600])
    np.testing.assert_allclose(shares, [0.0, 2 / 3, 1.0])  # b starts at 300: its first episode ends at 400


def test_the_command_writes_its_figure_and_names_bad_folders(tmp_path):
    write_monitor(tmp_path / "a", [100, 100], [False, True])
    out = tmp_path / "curve.png"
    assert main([str(tmp_path / "a"), "--labels", "a", "--window", "100", "--out", str(out)]) == 0
    assert out.stat().st_size > 0
    with pytest.raises(FileNotFoundError, match=r"no \*\.monitor\.csv"):
        main([str(tmp_path), "--out", str(out)])
