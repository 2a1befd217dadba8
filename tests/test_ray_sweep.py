"""python -m sb3_sbd methods train --ray ADDRESS: one Ray task per run, on a local Ray cluster the tests start and stop."""

import os
import subprocess
import sys

import pytest
import ray

from sb3_sbd.experiments import table
from sb3_sbd.experiments.ray_sweep import SweepRun, report, run_on_ray

TINY = ["-n", "200", "--eval-episodes", "2", "--n-evals", "1", "--verbose", "0"]
TINY += ["--hyperparams", "learning_starts:150", "gradient_steps:2"]


@pytest.fixture(scope="module")
def ray_cluster():
    """A Ray cluster of 2 CPUs on this machine, its head started by this process; its address."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_two_runs_as_ray_tasks_land_in_one_table(ray_cluster, tmp_path):
    """A second driver process sends two seeds to the cluster; both runs land where the table reads them."""
    command = [sys.executable, "-m", "sb3_sbd", "methods", "train", "rl", "AntPush-v0", "--seeds", "0", "1", *TINY]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(
        [*command, "--ray", ray_cluster], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Ray: 2 runs on 2 CPUs, 1 each" in result.stdout and "Ray: 2 of 2 runs finished" in result.stdout
    runs = sorted((tmp_path / "logs" / "rl" / "sac").iterdir())
    assert len(runs) == 2 and all(len(run.name) == len("AntPush-v0_1_") + 36 for run in runs), "one uuid folder each"
    assert table.main([str(tmp_path / "logs"), "--out", str(tmp_path / "results.md"), "--window", "5"]) == 0
    assert "| AntPush-v0 | RL | 2 | 4 | " in (tmp_path / "results.md").read_text()


@pytest.mark.slow
def test_a_failing_run_is_reported_with_its_error(ray_cluster, tmp_path, capsys):
    argv = ["--algo", "sac", "--env", "AntPush-v0", "-f", str(tmp_path), "-n", "10", "--hyperparams", "no_such_setting:1"]
    outcomes = run_on_ray([SweepRun("rl", "AntPush-v0", 0, tuple(argv))])
    ((outcome),) = outcomes
    assert outcome.error is not None and "TypeError" in outcome.error and "no_such_setting" in outcome.error
    assert report(outcomes) == 1
    captured = capsys.readouterr()
    assert "Ray: rl AntPush-v0 seed 0: FAILED: TypeError" in captured.out
    assert "rl AntPush-v0 seed 0: TypeError" in captured.err and "--resume" in captured.err
    assert ray.is_initialized(), "a Ray instance it did not start is left running"


def test_cpus_per_run_must_be_positive():
    with pytest.raises(ValueError, match="num_cpus must be positive, got 0"):
        run_on_ray([], num_cpus=0)
