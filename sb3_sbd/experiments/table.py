"""
Collect finished runs of ``python -m sb3_sbd methods train`` into the paper's Table 1 and its learning curves.

Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020, Table 1:
success rate of each method on each composite task, mean +- the Bernoulli std sqrt(p (1 - p)) of the pooled
evaluation episodes. A run's result is its last evaluation (``evaluations.npz`` of RL Zoo's ``EvalCallback``, which
the runner schedules at the end of training)::

    python -m sb3_sbd table logs/

writes the Markdown table, then one row per task and method with its seeds, the spread across seeds and the paper's
figure, next to the runs (``logs/results.md``, or the file ``--out`` names), and one learning-curve PNG per task
beside it (``logs/results_<task>.png``: training success rate against env steps, every method from step 0;
``--charge-primitives`` shifts the modular methods right by their primitives' training steps, as the paper's
Figure 5 charges them). The method and task pairs without a finished run are listed under the table. A run that
``methods train --resume`` continued into a new folder from the stopped one's checkpoint counts once: its curve
holds the stopped folder's episodes up to the checkpoint, then the new folder's.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sb3_sbd.analysis.evaluation import (
    RunLogs,
    SeedSummary,
    SuccessRate,
    format_table,
    plot_success_curves,
    primitive_training_steps,
)
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.save_util import training_progress
from sb3_sbd.experiments.registry import METHODS, TASKS, primitive_paths, run_logs, skill_interval
from sb3_sbd.experiments.zoo import saved_config

#: The paper's Table 1 (success rate, Bernoulli std of the pooled episodes), by the runner's method names.
PAPER_TABLE_1: dict[str, dict[str, tuple[float, float]]] = {
    **{method: dict.fromkeys(TASKS, (0.0, 0.0)) for method in ("rl", "marl", "rl-sbd", "marl-sbd")},
    "modular": {"JacoPickPushPlace-v0": (0.324, 0.468), "JacoBarMoving-v0": (0.917, 0.276), "AntPush-v0": (0.003, 0.058)},
    "modular-sbd": {"JacoPickPushPlace-v0": (0.902, 0.298), "JacoBarMoving-v0": (0.950, 0.218), "AntPush-v0": (0.323, 0.468)},
}

#: The env steps behind the paper's Table 1 (docs/baselines.md): the non-modular methods train for the modular
#: methods' composition plus their primitives' steps; the modular methods' composition alone is given here.
PAPER_ENV_STEPS: dict[str, dict[str, int]] = {
    **{
        method: {"JacoPickPushPlace-v0": 2_900_000, "JacoBarMoving-v0": 3_200_000, "AntPush-v0": 3_000_000}
        for method in ("rl", "marl", "rl-sbd", "marl-sbd")
    },
    **{
        method: {"JacoPickPushPlace-v0": 2_000_000, "JacoBarMoving-v0": 2_000_000, "AntPush-v0": 1_000_000}
        for method in ("modular", "modular-sbd")
    },
}

_RUN = re.compile(r"^(?P<task>.+)_(?P<id>\d+)(_[0-9a-f-]{36})?$")


@dataclass
class Runs:
    """
    Finished runs found under a log folder.

    :param results: ``{method: {task: [(run folder, last evaluation), ...]}}``, methods and tasks in Table 1's order
    :param skipped: runs left out, with the reason
    :param logs: each finished run's Monitor folders (a resumed run's with those it resumed from)
    """

    results: dict[str, dict[str, list[tuple[pathlib.Path, SuccessRate]]]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    logs: dict[pathlib.Path, RunLogs] = field(default_factory=dict)


def last_evaluation(run: pathlib.Path) -> SuccessRate:
    """
    The last evaluation of an RL Zoo run, from its ``evaluations.npz``.

    :raises ValueError: when the run has no evaluation or its env did not report ``is_success``
    """
    path = run / "evaluations.npz"
    if not path.is_file():
        raise ValueError("no evaluations.npz (train it with an evaluation at its end: python -m sb3_sbd methods train)")
    with np.load(path) as data:
        if "successes" not in data or len(data["successes"]) == 0:
            raise ValueError("its evaluations recorded no is_success")
        return SuccessRate(data["successes"][-1].astype(bool), data["results"][-1], data["ep_lengths"][-1])


def check_finished(run: pathlib.Path, task: str) -> None:
    """
    :raises ValueError: when the run has no final model or its final model did not reach the training target (RL Zoo
        saves one on Ctrl-C too, and its last evaluation is then not the final policy's)
    """
    model = run / f"{task}.zip"
    if not model.is_file():
        raise ValueError(f"no final model {model.name}: the run did not finish")
    reached, target = training_progress(model)
    if reached is None or target is None or reached < target:
        raise ValueError(f"its final model stopped at {reached} of {target} steps: the run was interrupted")


def collect_runs(log_folder: str | pathlib.Path) -> Runs:
    """
    Find the runs laid out as ``<log_folder>/<method>/<algo>/<task>_<n>/`` (the runner's layout).

    :param log_folder: the root given to ``python -m sb3_sbd methods train -f``
    """
    root = pathlib.Path(log_folder)
    if not root.is_dir():
        raise FileNotFoundError(f"No log folder {root}")
    runs = Runs()
    failed: list[tuple[pathlib.Path, str]] = []
    continued: dict[pathlib.Path, pathlib.Path] = {}  # earlier folder of a resumed run -> the run's last folder
    for method, spec in METHODS.items():
        algo_dir = root / method / spec.algo
        found = sorted(algo_dir.iterdir()) if algo_dir.is_dir() else []
        row: dict[str, list[tuple[pathlib.Path, SuccessRate]]] = {}
        for run in found:
            match = _RUN.match(run.name)
            if not run.is_dir() or match is None or match["task"] not in TASKS:
                runs.skipped.append(f"{run}: not a run of one of the tasks {', '.join(TASKS)}")
                continue
            try:
                result = last_evaluation(run)
                check_finished(run, match["task"])
                logs = run_logs(run)
            except (ValueError, FileNotFoundError) as e:
                failed.append((run, str(e)))
                continue
            continued.update((folder.resolve(), run) for folder in logs.folders[:-1])
            runs.logs[run] = logs
            row.setdefault(match["task"], []).append((run, result))
        if row:
            runs.results[method] = {task: row[task] for task in TASKS if task in row}
    for run, reason in failed:
        later = continued.get(run.resolve())
        runs.skipped.append(f"{run}: resumed in {later}, whose row and curve hold it" if later else f"{run}: {reason}")
    return runs


def charged_steps(run: pathlib.Path) -> int:
    """The primitives' training steps of a modular run, from the primitives its saved config names (0 otherwise)."""
    paths = primitive_paths(saved_config(run))
    return primitive_training_steps(paths) if paths else 0


def run_env_steps(run: pathlib.Path, task: str) -> int:
    """
    The env steps a finished run trained for: its final model's steps, times the skill interval T_low for a modular
    run, whose steps are meta steps (an episode that ends inside an interval takes fewer; at most T_low - 1 each).
    """
    reached, _ = training_progress(run / f"{task}.zip")
    return int(reached or 0) * skill_interval(saved_config(run))


def _steps(counts: Sequence[int]) -> str:
    """``"500k"``, ``"2.9M"``, or the range ``"500k-1M"`` of several runs."""
    shown = [f"{n / 1e6:.3g}M" if n >= 1_000_000 else f"{n / 1e3:.3g}k" for n in (min(counts), max(counts))]
    return shown[0] if shown[0] == shown[1] else "-".join(shown)


def results_table(runs: Runs) -> str:
    """
    Table 1 as Markdown (pooled episodes), then one row per task and method: seeds, episodes, the pooled success
    rate with its Bernoulli std, the mean and std of the seeds' success rates, and the paper's figure.
    """
    summaries = {
        m: {task: SeedSummary(tuple(r for _, r in cell)) for task, cell in row.items()} for m, row in runs.results.items()
    }
    lines = [
        "Success rate of the final policies: mean +- std of the pooled deterministic evaluation episodes of all seeds "
        "(std: sqrt(p (1 - p)), as the paper's Table 1).",
        "",
        format_table({METHODS[m].label: row for m, row in summaries.items()}),
        "",
        "Per task and method: the pooled episodes (Bernoulli std), the spread across seeds (mean +- population std of "
        "the seeds' success rates), the env steps each run trained for (a modular run's meta steps x T_low, its "
        "primitives' training not counted) and the paper's Table 1 with the env steps behind it (the non-modular "
        "methods': the modular methods' composition plus their primitives' training):",
        "",
        "| task | method | seeds | episodes | pooled | across seeds | env steps | paper | paper's env steps |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for task in TASKS:
        for method, row in summaries.items():
            if (s := row.get(task)) is None:
                continue
            paper = PAPER_TABLE_1.get(method, {}).get(task)
            paper_steps = PAPER_ENV_STEPS.get(method, {}).get(task)
            cells = [
                task,
                METHODS[method].label,
                str(len(s.per_seed)),
                str(s.pooled.n_episodes),
                f"{s.pooled.mean:.3f} +- {s.pooled.std:.3f}",
                f"{s.mean:.3f} +- {s.std:.3f}",
                _steps([run_env_steps(run, task) for run, _ in runs.results[method][task]]),
                "" if paper is None else f"{paper[0]:.3f} +- {paper[1]:.3f}",
                "" if paper_steps is None else _steps([paper_steps]),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def not_run(runs: Runs) -> list[str]:
    """The method and task pairs of Table 1 without a finished run, as ``"RL on AntPush-v0"``."""
    return [
        f"{spec.label} on {task}"
        for method, spec in METHODS.items()
        for task in TASKS
        if task not in runs.results.get(method, {})
    ]


def plot_curves(
    runs: Runs, out_dir: pathlib.Path, stem: str, window: int = 100, charge_primitives: bool = False
) -> list[pathlib.Path]:
    """
    One learning-curve PNG per task with runs.

    :param charge_primitives: shift the modular methods right by their primitives' training steps (the paper's
        Figure 5); False: every method from step 0
    """
    written = []
    for task in TASKS:
        per_method = {
            METHODS[m].label: [runs.logs[run] for run, _ in row[task]] for m, row in runs.results.items() if task in row
        }
        if not per_method:
            continue
        charged = {
            METHODS[m].label: charged_steps(row[task][0][0]) if charge_primitives else 0
            for m, row in runs.results.items()
            if task in row
        }
        path = out_dir / f"{stem}_{task}.png"
        plot_success_curves(per_method, path, primitive_steps=charged, window=window, title=task)
        written.append(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sb3_sbd table", description=__doc__.split("\n\n")[0].strip())
    parser.add_argument("log_folder", help="root of the runs (the -f of python -m sb3_sbd methods train)")
    parser.add_argument("--out", default=None, help="the Markdown file to write (default: <log_folder>/results.md)")
    parser.add_argument("--window", type=positive_int, default=100, help="episodes of the learning curves' moving average")
    parser.add_argument(
        "--charge-primitives",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="start the modular methods' curves at their primitives' training steps, as the paper's Figure 5 "
        "(default: every curve starts at 0)",
    )
    args = parser.parse_args(argv)
    try:
        runs = collect_runs(args.log_folder)
    except FileNotFoundError as e:
        print(e, file=sys.stderr)
        return 2
    for reason in runs.skipped:
        print(f"skipped {reason}", file=sys.stderr)
    if not runs.results:
        print(f"No finished runs under {args.log_folder}", file=sys.stderr)
        return 1
    out = pathlib.Path(args.out) if args.out else pathlib.Path(args.log_folder) / "results.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    pngs = plot_curves(runs, out.parent, out.stem, args.window, args.charge_primitives)
    missing = not_run(runs)
    text = "\n".join(
        [
            f"# Results: {args.log_folder}",
            "",
            results_table(runs),
            "",
            *([f"No finished run of: {', '.join(missing)}.", ""] if missing else []),
            *(f"![learning curves]({png.name})" for png in pngs),
            "",
        ]
    )
    out.write_text(text)
    print(text)
    print(f"wrote {out}" + "".join(f", {png}" for png in pngs), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
