"""
The six methods of Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill Behavior Diversification",
ICLR 2020, on its three composite tasks, run through RL Zoo: one hyperparameter file per method, one entry per task.

This module is the method runner, ``python -m sb3_sbd methods``. The tasks, the methods and their configs are
:mod:`sb3_sbd.experiments.registry` (whose names this module also gives, as before the registry was split off).

Each run is ``rl_zoo3 train --algo <algo> --env <task> -conf hyperparams/<file> -f <logs>/<method> --seed <seed>``,
so runs land where RL Zoo puts them: ``<logs>/<method>/<algo>/<task>_<n>/``. This module only checks the names,
checks that a modular method's primitives exist (a method and task without them is skipped: the rest runs, then it
says how to make them and exits with 2), and chooses the evaluation schedule that ``python -m sb3_sbd table`` reads
(the last evaluation is the final policy's)::

    python -m sb3_sbd methods list
    python -m sb3_sbd methods train rl-sbd AntPush-v0 --seeds 0 1 2
    python -m sb3_sbd methods train all all -n 20000 --eval-episodes 10     # a quick pass over everything
    python -m sb3_sbd methods train all all -n 20000 --eval-episodes 10 --resume   # after a Ctrl-C: the rest
    python -m sb3_sbd methods primitives modular-sbd JacoPickPushPlace-v0  # trains the primitives it needs
    python -m sb3_sbd methods train all all --seeds 0 1 2 --ray auto       # one Ray task per run (experiments.ray_sweep)

``train`` says before each run which of how many it is and, after the first, about how long the rest will take.
Ctrl-C stops the whole sweep, not only the run it is in: RL Zoo saves that run's model (and, where its yml has a
:class:`~sb3_sbd.common.checkpoints.ResumableCheckpointCallback`, a checkpoint), and the runner says how to go on:
the same command with ``--resume`` skips the runs that finished and resumes the interrupted one from its newest
checkpoint (a run without checkpoints starts again). With ``--ray`` the runs go to Ray as tasks, the same
``--resume`` applying to each.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import signal
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from sb3_sbd.common.checkpoints import checkpoint_steps, latest_checkpoint
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.safe_yaml import load_yaml
from sb3_sbd.experiments.ray_sweep import SweepRun, report, run_on_ray
from sb3_sbd.experiments.recipes import command_line, find_recipe
from sb3_sbd.experiments.registry import (
    METHODS,
    TASKS,
    check_task,
    get_method,
    hyperparams,
    missing_primitives,
    missing_primitives_message,
    primitive_recipe,
)

# The registry's other names, importable from here as before it was split off from this module.
from sb3_sbd.experiments.registry import Method as Method
from sb3_sbd.experiments.registry import hierarchical_kwargs as hierarchical_kwargs
from sb3_sbd.experiments.registry import load_meta_run as load_meta_run
from sb3_sbd.experiments.registry import primitive_available as primitive_available
from sb3_sbd.experiments.registry import primitive_command as primitive_command
from sb3_sbd.experiments.registry import primitive_paths as primitive_paths
from sb3_sbd.experiments.zoo import read_run
from sb3_sbd.experiments.zoo import train as zoo_train


def expand(names: Iterable[str], valid: Sequence[str]) -> list[str]:
    """Names with ``all`` replaced by every valid one."""
    out: list[str] = []
    for name in names:
        out += list(valid) if name == "all" else [name]
    return out


def train_argv(
    method: str,
    task: str,
    seed: int,
    log_folder: str | pathlib.Path,
    n_timesteps: int | None = None,
    eval_episodes: int = 100,
    n_evals: int = 10,
) -> list[str]:
    """
    The ``rl_zoo3 train`` arguments of one run: ``n_evals`` evaluations of ``eval_episodes`` deterministic episodes,
    evenly spaced, the last at the end of training.

    :param method: runner name of the method
    :param task: composite task id
    :param seed: the run's seed
    :param log_folder: root of the runs (the method's runs go to ``<log_folder>/<method>``)
    :param n_timesteps: training steps (default: the yml's budget; meta steps for the modular methods)
    :param eval_episodes: episodes of each evaluation (the paper: 100)
    :param n_evals: evaluations per run
    """
    spec = get_method(method)
    steps = int(n_timesteps or hyperparams(method, task)["n_timesteps"])
    argv = ["--algo", spec.algo, "--env", check_task(task), "-conf", str(spec.config_path)]
    argv += ["-f", str(pathlib.Path(log_folder) / method), "--seed", str(seed)]
    argv += ["--eval-episodes", str(eval_episodes), "--eval-freq", str(max(1, steps // max(1, n_evals)))]
    return [*argv, "-n", str(steps)] if n_timesteps else argv


def run_steps(method: str, task: str, n_timesteps: int | None = None) -> int:
    """The steps a run of the method on the task trains for (``n_timesteps``, else the yml's budget)."""
    return int(n_timesteps or hyperparams(method, task)["n_timesteps"])


def run_folders(log_folder: str | pathlib.Path, method: str, task: str, seed: int) -> list[pathlib.Path]:
    """
    The RL Zoo run folders of a method on a task with that seed under a runner's log folder
    (``<log_folder>/<method>/<algo>/<task>_<n>``, the seed read from ``<task>/args.yml``), oldest first.
    """
    algo_dir = pathlib.Path(log_folder) / method / get_method(method).algo
    found = []
    for folder in algo_dir.glob(f"{task}_*") if algo_dir.is_dir() else []:
        args_file = folder / task / "args.yml"
        suffix = folder.name.removeprefix(f"{task}_")
        if not suffix.split("_")[0].isdigit() or not args_file.is_file():
            continue
        try:
            args = dict(load_yaml(args_file))
        except (ValueError, TypeError):
            continue
        if args.get("seed") == seed:
            found.append(folder)
    return sorted(found, key=lambda folder: int(folder.name.removeprefix(f"{task}_").split("_")[0]))


def finished_run(folders: Sequence[pathlib.Path], steps: int) -> pathlib.Path | None:
    """The first of these run folders whose final model reached ``steps`` (its training target), or None."""
    for folder in folders:
        try:
            run = read_run(folder)
        except (FileNotFoundError, ValueError):
            continue
        if run.finished and run.target == steps:
            return folder
    return None


def resume_point(folders: Sequence[pathlib.Path]) -> pathlib.Path | None:
    """The newest checkpoint of these run folders (the last folder that has one), or None."""
    for folder in reversed(folders):
        if (checkpoint := latest_checkpoint(folder)) is not None:
            return checkpoint
    return None


def resume_argv(checkpoint: pathlib.Path, target: int) -> list[str]:
    """
    The arguments that resume a run from a checkpoint: ``-i`` and one evaluation at the end of the steps left
    (RL Zoo's evaluation callback counts from 0 in the resumed process, so the run's ``--eval-freq`` would skip it),
    the one ``python -m sb3_sbd table`` reads.
    """
    return ["-i", str(checkpoint), "--eval-freq", str(max(1, target - checkpoint_steps(checkpoint)))]


def _duration(seconds: float) -> str:
    minutes = round(seconds / 60)
    return f"{seconds:.0f} s" if seconds < 90 else f"{minutes} min" if minutes < 90 else f"{seconds / 3600:.1f} h"


class _StopOnCtrlC:
    """
    Within the block, Ctrl-C (SIGINT) raises ``KeyboardInterrupt`` as usual, which RL Zoo catches to save the run,
    and is remembered, so that the caller stops the sweep instead of starting the next run.
    """

    def __init__(self) -> None:
        self.interrupted = False
        self._previous: Any = None

    def _handler(self, signum: int, frame: Any) -> None:
        self.interrupted = True
        raise KeyboardInterrupt

    def __enter__(self) -> _StopOnCtrlC:
        try:
            self._previous = signal.signal(signal.SIGINT, self._handler)
        except ValueError:  # not the main thread: signals stay as they are
            self._previous = None
        return self

    def __exit__(self, kind: Any, value: Any, traceback: Any) -> bool:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if kind is KeyboardInterrupt:  # outside RL Zoo's learn (building the envs): the same stop
            self.interrupted = True
            return True
        return False


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m sb3_sbd methods", description=__doc__.split("\n\n")[0].strip())
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("list", help="the methods, their RL Zoo algorithm and config, and the tasks")
    for name, help_ in (
        ("train", "train methods on tasks through RL Zoo (extra arguments go to rl_zoo3 train)"),
        ("primitives", "train the missing primitives a modular method needs on a task"),
    ):
        sub = commands.add_parser(name, help=help_)
        sub.add_argument("method", help=f"one of {', '.join(METHODS)}, or all")
        sub.add_argument("task", help=f"one of {', '.join(TASKS)}, or all")
        sub.add_argument(
            "-n", "--n-timesteps", type=positive_int, default=None, help="training steps (default: the yml's budget)"
        )
    commands.choices["primitives"].add_argument(
        "-params", "--hyperparams", nargs="+", default=[], help="key:value settings for rl_zoo3, after the recipe's"
    )
    train = commands.choices["train"]
    train.add_argument("--seeds", type=int, nargs="+", default=[0], help="one run per seed")
    train.add_argument("-f", "--log-folder", default="logs", help="root of the runs: <log-folder>/<method>/<algo>/<task>_<n>")
    train.add_argument("--eval-episodes", type=positive_int, default=100, help="deterministic episodes per evaluation")
    train.add_argument("--n-evals", type=positive_int, default=10, help="evaluations per run, the last at the end of training")
    train.add_argument(
        "--resume",
        action="store_true",
        help="skip the runs that finished (same method, task, seed and steps under the log folder) and resume an "
        "interrupted one from its newest checkpoint: the same command again after a Ctrl-C",
    )
    train.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run each (method, task, seed) as a Ray task: on a local Ray instance, or on the cluster at ADDRESS (auto, "
        "<head>:6379, ray://<head>:10001); the log folder must be at the same path on every node",
    )
    train.add_argument("--ray-cpus", type=float, default=1.0, help="CPUs each Ray task asks for")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args, zoo_args = build_parser().parse_known_args(argv)
    if args.command == "list":
        for name, spec in METHODS.items():
            print(f"{name:12s} {spec.label:12s} --algo {spec.algo:10s} -conf {spec.config_path}")
        print("tasks:", ", ".join(TASKS))
        return 0
    try:
        methods = expand([args.method], list(METHODS))
        tasks = [check_task(t) for t in expand([args.task], TASKS)]
        for method in methods:
            get_method(method)
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    if args.command == "primitives":
        for method in methods:
            for task in tasks:
                for path in missing_primitives(method, task):
                    found = primitive_recipe(path)
                    if found is None:
                        print(f"{path} is not a path of a recipe (experiments.recipes): train it yourself", file=sys.stderr)
                        return 2
                    steps = ["-n", str(args.n_timesteps)] if args.n_timesteps else []
                    run = [*found[0].train_argv(found[1], hyperparams=args.hyperparams), *steps, *zoo_args]
                    print(command_line(run))
                    zoo_train(run)
                    if find_recipe(path) is not None:  # a shipped name: composition finds it once it is shipped
                        print(f"Ship it: python -m sb3_sbd ship {found[1]}/sac_sbd/{found[0].env_id}_<n> --name {path}")
        return 0
    missing = {(m, t): paths for m in methods for t in tasks if (paths := missing_primitives(m, t))}
    if missing:
        skipped = ", ".join(f"{get_method(m).label} on {t}" for m, t in missing)
        print(f"Skipping {skipped}: primitives missing (how to make them is printed at the end)", file=sys.stderr)
    planned = [(m, t, seed) for m in methods for t in tasks if (m, t) not in missing for seed in args.seeds]
    status = 0
    if args.ray is not None:
        status = report(run_on_ray(ray_runs(planned, args, zoo_args), args.ray or None, args.ray_cpus))
    elif sweep(planned, args, zoo_args):
        return 130
    if missing:
        print("\n".join(missing_primitives_message(m, t, paths) for (m, t), paths in missing.items()), file=sys.stderr)
        return 2
    return status


@dataclass(frozen=True)
class PlannedRun:
    """
    One run of a sweep as ``--resume`` finds it.

    :param argv: its ``rl_zoo3 train`` arguments (with ``-i`` where it resumes)
    :param checkpoint: the checkpoint it resumes from, or None
    :param finished: with ``--resume``, the folder of a run of it that reached its target (then it is skipped)
    """

    argv: list[str]
    checkpoint: pathlib.Path | None = None
    finished: pathlib.Path | None = None


def plan_run(method: str, task: str, seed: int, log_folder: str | pathlib.Path, args: argparse.Namespace) -> PlannedRun:
    """
    The run of a method on a task with a seed, as :func:`sweep` and :func:`ray_runs` start it: with ``--resume``,
    skipped when a run reached its target, else resumed from the newest checkpoint of its folders (if any).
    """
    argv = train_argv(method, task, seed, log_folder, args.n_timesteps, args.eval_episodes, args.n_evals)
    if not args.resume:
        return PlannedRun(argv)
    folders = run_folders(log_folder, method, task, seed)
    steps = run_steps(method, task, args.n_timesteps)
    if (done := finished_run(folders, steps)) is not None:
        return PlannedRun(argv, finished=done)
    if (checkpoint := resume_point(folders)) is not None:
        return PlannedRun([*argv, *resume_argv(checkpoint, steps)], checkpoint)
    return PlannedRun(argv)


def ray_runs(planned: Sequence[tuple[str, str, int]], args: argparse.Namespace, zoo_args: Sequence[str]) -> list[SweepRun]:
    """
    The planned runs as Ray tasks (:mod:`sb3_sbd.experiments.ray_sweep`): with an absolute log folder and RL Zoo's ``--uuid``,
    since Ray tasks may start in another folder, several at once; with ``--resume`` the finished runs are left out
    and an interrupted one resumes from its newest checkpoint, as in :func:`sweep`.
    """
    log_folder = os.path.abspath(args.log_folder)
    runs = []
    for method, task, seed in planned:
        plan = plan_run(method, task, seed, log_folder, args)
        if plan.finished is not None:
            print(f"{get_method(method).label} on {task}, seed {seed}: finished already in {plan.finished}, skipped")
            continue
        runs.append(SweepRun(method, task, seed, (*plan.argv, *zoo_args, "--uuid")))
    return runs


def sweep(planned: Sequence[tuple[str, str, int]], args: argparse.Namespace, zoo_args: Sequence[str]) -> bool:
    """
    Run the planned (method, task, seed) runs one after the other, each announced with its place in the sweep and,
    after the first, an estimate of the time left; return whether Ctrl-C stopped the sweep (then say how to go on).
    """
    steps = [run_steps(m, t, args.n_timesteps) for m, t, _ in planned]
    print(f"{len(planned)} run{'s' * (len(planned) != 1)}, {sum(steps):,} steps in all (meta steps for the modular methods)")
    spent, trained = 0.0, 0
    for k, ((method, task, seed), n) in enumerate(zip(planned, steps, strict=True), 1):
        label = f"run {k} of {len(planned)}: {get_method(method).label} on {task}, seed {seed}, {n:,} steps"
        plan = plan_run(method, task, seed, args.log_folder, args)
        if plan.finished is not None:
            print(f"{label}: finished already in {plan.finished}, skipped")
            continue
        run, checkpoint = plan.argv, plan.checkpoint
        left = sum(steps[k - 1 :])
        estimate = f"; about {_duration(spent / trained * left)} left at the speed so far" if trained else ""
        print(f"{label}{' (resumed from ' + str(checkpoint) + ')' if checkpoint else ''}{estimate}", flush=True)
        print(command_line([*run, *zoo_args]))
        start = time.monotonic()
        with _StopOnCtrlC() as ctrl_c:
            zoo_train([*run, *zoo_args])
        if ctrl_c.interrupted:
            latest = run_folders(args.log_folder, method, task, seed)[-1:]
            where = f" in {latest[0]}" if latest else ""
            saved = resume_point(latest) if latest else None
            then = f"resumes it from {saved}" if saved else "starts it again (its yml saves no checkpoint)"
            print(
                f"\nStopped by Ctrl-C in {label}{where}. {k - 1} run(s) before it finished. The same command with "
                f"--resume skips the finished runs, {then}, and runs the {len(planned) - k} after it.",
                file=sys.stderr,
            )
            return True
        spent += time.monotonic() - start
        trained += n
    return False


if __name__ == "__main__":
    sys.exit(main())
