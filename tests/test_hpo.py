"""rl_zoo3 train --optimize over sb3-sbd's algorithms (experiments.hpo): samplers, two workers sharing a PostgreSQL study."""

import glob
import os
import pathlib
import pwd
import shutil
import socket
import subprocess
import sys
import tempfile

import optuna
import pytest
import rl_zoo3.exp_manager  # noqa: F401  (the package's RL Zoo hook registers the samplers when this is imported)
import rl_zoo3.hyperparams_opt as zoo_opt
from optuna.distributions import FloatDistribution
from optuna.trial import FixedTrial

from sb3_sbd.composition import MetaPolicy
from sb3_sbd.experiments import hpo

ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}
SAC_SBD_PARAMS = {"learning_rate", "diversity_coef", "discriminator_loss_weight"}


def postgres_bin() -> pathlib.Path | None:
    """The folder of PostgreSQL's server programs (initdb, pg_ctl): on the PATH, else Debian's."""
    found = shutil.which("pg_ctl") or next(iter(sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"), reverse=True)), None)
    return pathlib.Path(found).resolve().parent if found else None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def postgres_url():
    """A throwaway PostgreSQL cluster in a temporary folder, on 127.0.0.1 only, trust auth; stopped and deleted after."""
    bindir = postgres_bin()
    if bindir is None:
        pytest.skip("PostgreSQL's server programs (initdb, pg_ctl) are not installed: apt-get install postgresql")
    as_user: dict = {}
    if os.geteuid() == 0:  # the server refuses to run as root: run it as the postgres account
        try:
            account = pwd.getpwnam("postgres")
        except KeyError:
            pytest.skip("running as root and there is no postgres account to run the PostgreSQL server as")
        as_user = {"user": account.pw_uid, "group": account.pw_gid}
    root = pathlib.Path(tempfile.mkdtemp(prefix="sb3-sbd-pg-"))
    if as_user:
        os.chown(root, as_user["user"], as_user["group"])
    data, port = root / "data", free_port()
    run = {"check": True, "capture_output": True, "text": True, "timeout": 120, **as_user}
    try:
        subprocess.run([bindir / "initdb", "-D", data, "-U", "sb3sbd", "--auth=trust", "--no-sync", "-E", "UTF8"], **run)
        options = f"-c listen_addresses=127.0.0.1 -p {port} -k {root} -c fsync=off"
        start = [bindir / "pg_ctl", "-D", data, "-l", root / "server.log", "-o", options, "-w", "-t", "60", "start"]
        subprocess.run(start, **run)
        yield f"postgresql://sb3sbd@127.0.0.1:{port}/postgres"
    finally:
        if (data / "postmaster.pid").exists():
            subprocess.run([bindir / "pg_ctl", "-D", data, "-m", "immediate", "-w", "stop"], **{**run, "check": False})
        shutil.rmtree(root, ignore_errors=True)


def test_samplers_are_registered_as_rl_zoo_expects():
    for algo in ("sac_sbd", "joint_sbd"):
        assert zoo_opt.HYPERPARAMS_SAMPLER[algo] is hpo.sample_sac_sbd_params
        assert zoo_opt.HYPERPARAMS_CONVERTER[algo] is hpo.convert_sac_sbd_params
    hpo.register_samplers()  # idempotent: RL Zoo's PPO sampler is wrapped once
    assert zoo_opt.HYPERPARAMS_SAMPLER["ppo"]._sb3_sbd_rl_zoo.__module__ == "rl_zoo3.hyperparams_opt"


def test_sac_sbd_sampler_draws_lambda_2_the_discriminator_weight_and_the_learning_rate():
    trial = FixedTrial({"learning_rate": 3e-4, "diversity_coef": 0.01, "discriminator_loss_weight": 10.0})
    params = hpo.sample_sac_sbd_params(trial, 9, 1, {})
    assert params == {"learning_rate": 3e-4, "diversity_coef": 0.01, "discriminator_loss_weight": 10.0}
    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0)).ask()
    hpo.sample_sac_sbd_params(trial, 9, 1, {})
    assert trial.distributions == {
        "learning_rate": FloatDistribution(1e-5, 2e-3, log=True),
        "diversity_coef": FloatDistribution(1e-3, 1.0, log=True),
        "discriminator_loss_weight": FloatDistribution(0.1, 30.0, log=True),
    }


def test_ppo_sampler_tunes_the_meta_ppo_schedule_for_a_meta_policy_only(monkeypatch):
    meta = {"n_steps": 1000, "n_minibatches": 4, "n_epochs": 13, "learning_rate": 3e-4, "clip_range": 0.2, "ent_coef": 1e-4}
    sampler = zoo_opt.HYPERPARAMS_SAMPLER["ppo"]
    monkeypatch.setattr(hpo._experiment, "hyperparams", {"policy": MetaPolicy}, raising=False)
    params = sampler(FixedTrial(meta), 7, 1, {})
    assert params == {**{k: v for k, v in meta.items() if k != "n_minibatches"}, "batch_size": 250}
    assert "policy_kwargs" not in params, "the meta policy's networks stay the yml's"
    assert zoo_opt.HYPERPARAMS_CONVERTER["ppo"](meta) == params, "--trial-id reads a trial back the same way"
    monkeypatch.setattr(hpo._experiment, "hyperparams", {"policy": "sb3_sbd.composition.meta_policy.MetaPolicy"})
    assert sampler(FixedTrial(meta), 7, 2, {})["batch_size"] == 500, "a minibatch splits the rollouts of all envs"
    monkeypatch.setattr(hpo._experiment, "hyperparams", {"policy": "MlpPolicy"})
    with pytest.raises(ValueError):  # RL Zoo's own PPO sampler, which asks for other parameters
        sampler(FixedTrial(meta), 7, 1, {})


@pytest.mark.slow
def test_two_workers_share_one_study_on_postgresql(postgres_url, tmp_path):
    """Two `rl_zoo3 train --optimize` processes at once, one trial each, on a study created beforehand (as optuna advises)."""
    optuna.create_study(storage=postgres_url, study_name="sbd", direction="maximize")
    worker = [sys.executable, "-m", "rl_zoo3.cli", "train", "--algo", "sac_sbd", "--env", "JacoPick-v0", "-n", "200"]
    worker += ["--optimize", "--n-trials", "1", "--sampler", "random", "--pruner", "none", "--n-evaluations", "1"]
    worker += ["--eval-episodes", "1", "--storage", postgres_url, "--study-name", "sbd", "--no-optim-plots", "-f", "logs"]
    worker += ["--hyperparams", "gradient_steps:5"]
    output = {"stdout": subprocess.PIPE, "stderr": subprocess.STDOUT, "text": True}
    processes = [subprocess.Popen([*worker, "--seed", str(seed)], cwd=tmp_path, env=ENV, **output) for seed in (1, 2)]
    outputs = [process.communicate(timeout=600)[0] for process in processes]
    for process, output in zip(processes, outputs, strict=True):
        assert process.returncode == 0, output[-6000:]
    study = optuna.load_study(storage=postgres_url, study_name="sbd")
    trials = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert sorted(trial.number for trial in trials) == [0, 1], "each worker ran one trial of the one study"
    assert all(set(trial.params) == SAC_SBD_PARAMS for trial in trials)
    assert trials[0].params != trials[1].params
