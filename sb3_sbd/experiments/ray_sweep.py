"""
Runs of ``python -m sb3_sbd methods train`` as Ray tasks, one per (method, task, seed), on this machine or a Ray
cluster (``pip install "sb3-sbd[ray]"``)::

    python -m sb3_sbd methods train all all --seeds 0 1 2 --ray                 # a local Ray instance: ray.init()
    python -m sb3_sbd methods train all all --seeds 0 1 2 --ray auto            # the cluster this node belongs to
    python -m sb3_sbd methods train all all --seeds 0 1 2 --ray auto --resume   # again, after some runs failed

Each task runs ``rl_zoo3 train`` in its own worker process (Ray's ``max_calls=1``: a fresh interpreter per run)
and asks Ray for ``num_cpus`` CPUs (Ray also sets the task's ``OMP_NUM_THREADS`` to that). The runs write to the
log folder as absolute paths, from the driver's working directory, with RL Zoo's ``--uuid`` so that runs started
at once never pick the same folder: on a cluster both must be at the same path on every node (a shared file
system), and sb3-sbd must be installed on every node. A run that fails (an exception) or is killed (its worker or
node died) is reported with its error; the others go on.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class SweepRun:
    """
    One run of a sweep.

    :param method: the runner's method name
    :param task: the task id
    :param seed: the run's seed
    :param argv: its ``rl_zoo3 train`` arguments
    """

    method: str
    task: str
    seed: int
    argv: tuple[str, ...]

    @property
    def name(self) -> str:
        return f"{self.method} {self.task} seed {self.seed}"


@dataclass(frozen=True)
class RunOutcome:
    """
    How a run of a sweep ended.

    :param run: the run
    :param error: None when it finished; else what went wrong (an exception's type and message, or how Ray lost it)
    """

    run: SweepRun
    error: str | None = None


def train_in_worker(argv: Sequence[str], cwd: str) -> None:
    """
    The body of a Ray task: ``rl_zoo3 train`` with sb3-sbd's algorithms, in the driver's working directory where the
    node has it (relative primitive paths of the yml files are read from there).
    """
    if os.path.isdir(cwd):
        os.chdir(cwd)
    from sb3_sbd.experiments.zoo import train

    train(list(argv))


def run_on_ray(runs: Sequence[SweepRun], address: str | None = None, num_cpus: float = 1.0) -> list[RunOutcome]:
    """
    Run each of ``runs`` as a Ray task and wait for all of them, printing each one's end as it comes.

    :param runs: the runs (their ``-f`` an absolute path every node sees)
    :param address: the Ray cluster (``"auto"``, ``"<head>:6379"``, ``"ray://<head>:10001"``); None starts a local
        Ray instance, unless this process is already connected to one (then it is used, and left running)
    :param num_cpus: the CPUs each run asks for
    :return: the outcomes, in the order the runs ended
    """
    if not num_cpus > 0:
        raise ValueError(f"num_cpus must be positive, got {num_cpus}")
    try:
        import ray
        import ray.exceptions
    except ImportError as e:
        raise ImportError(f"{e}: --ray needs Ray: pip install 'sb3-sbd[ray]'") from e

    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(include_dashboard=False)
        else:
            ray.init(address=address)
    try:
        task = ray.remote(num_cpus=num_cpus, max_calls=1, max_retries=0)(train_in_worker)
        cwd = os.getcwd()
        pending = {task.options(name=run.name).remote(list(run.argv), cwd): run for run in runs}
        print(f"Ray: {len(pending)} runs on {ray.cluster_resources().get('CPU', 0):g} CPUs, {num_cpus:g} each", flush=True)
        outcomes: list[RunOutcome] = []
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            run = pending.pop(ref)
            try:
                ray.get(ref)
                outcome = RunOutcome(run)
            except ray.exceptions.RayTaskError as e:  # the run raised
                cause = e.cause if e.cause is not None else e
                outcome = RunOutcome(run, f"{type(cause).__name__}: {cause}".strip().splitlines()[-1])
            except ray.exceptions.RayError as e:  # its worker or node died, or it was cancelled
                outcome = RunOutcome(run, f"killed ({type(e).__name__}): {str(e).strip().splitlines()[0]}")
            print(f"Ray: {run.name}: " + ("finished" if outcome.error is None else f"FAILED: {outcome.error}"), flush=True)
            outcomes.append(outcome)
    finally:
        if started:
            ray.shutdown()
    return outcomes


def report(outcomes: Sequence[RunOutcome]) -> int:
    """Print which runs failed and how to resume them; 0 when every run finished, else 1."""
    failed = [outcome for outcome in outcomes if outcome.error is not None]
    print(f"Ray: {len(outcomes) - len(failed)} of {len(outcomes)} runs finished", flush=True)
    if not failed:
        return 0
    lines = [f"  {outcome.run.name}: {outcome.error}" for outcome in failed]
    lines.append("Run the same command again with --resume: finished runs are skipped, stopped ones resume from their")
    lines.append("newest checkpoint (where their yml saves checkpoints), the others start again.")
    print(f"{len(failed)} runs failed:\n" + "\n".join(lines), file=sys.stderr)
    return 1
