"""
Training curves of RL Zoo runs from their Monitor files: the share of successful training episodes (stochastic
actions) per window of env steps, one line per run, for runs of different lengths on one axis. A run resumed with
``-i`` into a new folder (``python -m sb3_sbd methods train --resume``) is named by its last folder: the folders it
resumed from come first, up to the checkpoint each was resumed from.

    python -m sb3_sbd plot_training runs/sbd/sac_sbd/JacoPick-v0_1 runs/twin/sac_sbd/JacoPick-v0_1 \\
        --labels "pick, lambda_2 0.01" "pick, lambda_2 0" --out docs/img/training_pick.png
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import numpy as np

from sb3_sbd.analysis.evaluation import RunLogs, has_monitor_files, training_episodes
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.experiments.registry import run_logs


def success_curve(log: RunLogs, window: int) -> tuple[np.ndarray, np.ndarray]:
    """
    (window ends in env steps, share of successful episodes that ended in each window) of a run's Monitor files, a
    resumed run's folders joined at the checkpoints it resumed from.

    :raises ImportError: without pandas (the extra ``plots``)
    """
    with needs_extra("plots", "python -m sb3_sbd plot_training"):
        import pandas  # noqa: F401  # training_episodes reads the Monitor files with it
    for folder in log.folders:
        if not has_monitor_files(folder):
            raise FileNotFoundError(f"{folder} holds no *.monitor.csv: is it an RL Zoo run folder?")
    episodes = training_episodes(log)
    if "is_success" not in episodes:
        raise ValueError(f"{log.folders[-1]}'s Monitor did not record is_success (monitor_kwargs info_keywords)")
    bins = (np.cumsum(episodes["l"].to_numpy()) - 1) // window
    shares = episodes.groupby(bins)["is_success"].mean()
    return (shares.index.to_numpy() + 1) * window, shares.to_numpy(dtype=float)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd plot_training", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("runs", nargs="+", help="RL Zoo run folders (a resumed run's last)")
    parser.add_argument("--labels", nargs="*", default=None, help="one label per run (default: the folder names)")
    parser.add_argument("--window", type=positive_int, default=10_000, help="env steps per point (default 10000)")
    parser.add_argument("--title", default="training success (stochastic actions)")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("logs/training.png"))
    args = parser.parse_args(argv)
    labels = args.labels or args.runs
    if len(labels) != len(args.runs):
        parser.error(f"--labels needs one label per run: {len(args.runs)} runs, {len(labels)} labels")
    for run in args.runs:
        if "+" in run and not pathlib.Path(run).exists():
            parser.error(f"{run}: name a resumed run by its last folder (the folders before it are found), not a+b")
    with needs_extra("plots", "python -m sb3_sbd plot_training"):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for run, label in zip(args.runs, labels, strict=True):
        steps, shares = success_curve(run_logs(run), args.window)
        ax.plot(steps, shares, marker=".", label=label)
        print(f"{label}: " + ", ".join(f"{s // 1000}k {v:.2f}" for s, v in zip(steps, shares, strict=True)))
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"share of successful episodes per {args.window // 1000}k steps")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(args.title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
