"""
Where a sweep of ``python -m sb3_sbd.methods train`` stands for one (method, task, seed): finished, stopped with a
checkpoint to resume from, or not run. ``train ... --resume`` skips the finished ones, resumes the stopped ones from
their newest checkpoint (``rl_zoo3 train ... -i <checkpoint>``, which trains on to the run's target: see
:mod:`sb3_sbd.checkpoints`; a resumed run evaluates once, at its end, where ``python -m sb3_sbd.table`` reads its
result) and trains the others from the start, so that the same command continues a sweep after some of its runs
failed or were killed. Runs whose yml saves no checkpoints (``sb3_sbd.checkpoints.ResumableCheckpointCallback``)
start again.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass
from typing import Literal

from sb3_sbd.checkpoints import read_checkpoint_record
from sb3_sbd.safe_yaml import load_yaml
from sb3_sbd.save_util import training_progress


@dataclass(frozen=True)
class RunState:
    """
    Where the runs of one (method, task, seed) stand.

    :param status: ``"finished"`` (a run reached its target), ``"stopped"`` (none did; one left a checkpoint) or
        ``"new"`` (no run, or none left a checkpoint)
    :param path: the finished run folder, or the checkpoint to resume from; None for ``"new"``
    :param steps: the checkpoint's step count (``"stopped"``; 0 otherwise)
    """

    status: Literal["finished", "stopped", "new"]
    path: pathlib.Path | None = None
    steps: int = 0


def finished(run: pathlib.Path, task: str) -> bool:
    """Whether an RL Zoo run folder holds a final model that reached its training target."""
    model = run / f"{task}.zip"
    if not model.is_file():
        return False
    try:
        reached, target = training_progress(model)
    except ValueError:  # a zip cut short by a kill
        return False
    return reached is not None and target is not None and reached >= target


def run_state(algo_folder: str | pathlib.Path, task: str, seed: int) -> RunState:
    """
    Where the runs of a task and seed stand in the folder of one method's runs (``<logs>/<method>/<algo>``, whose run
    folders are ``<task>_<n>`` or ``<task>_<n>_<uuid>``; each run's seed is read from its ``<task>/args.yml``).

    :param algo_folder: the folder RL Zoo puts the runs in
    :param task: the env id
    :param seed: the run's ``--seed``
    """
    checkpoints: list[tuple[int, float, pathlib.Path]] = []
    for run in sorted(pathlib.Path(algo_folder).glob(f"{task}_*")):
        args_file = run / task / "args.yml"
        if not args_file.is_file():
            continue
        try:
            args = load_yaml(args_file)
        except ValueError:
            continue
        if not isinstance(args, dict) or args.get("env") != task or args.get("seed") != seed:
            continue
        if finished(run, task):
            return RunState("finished", run)
        for zip_file in run.glob("*_steps.zip"):
            try:
                record = read_checkpoint_record(zip_file)
            except ValueError:  # a corrupt zip: an older checkpoint serves
                continue
            if record is not None:
                checkpoints.append((record["num_timesteps"], zip_file.stat().st_mtime, zip_file))
    if checkpoints:
        steps, _, newest = max(checkpoints)
        return RunState("stopped", newest, steps)
    return RunState("new")
