"""
Show that the behavior embedding z changes what a primitive does: for a handful of z, run it from the same start
states, plot the trajectories of the hand and the object (Jaco) or of the torso (Ant), the SBD primitive beside its
diversity-0 twin with one axis range for every panel of a row, and print the spread of their final positions
across z at each start against the spread across starts (:mod:`sb3_sbd.analysis.diversity`, the probe of the shipped
manifest). A name is a shipped primitive or the model zip of an RL Zoo run (then ``--twins`` names the twins' zips).

    python -m sb3_sbd plot_diversity --names jaco/pick-right jaco/push-left --out docs/img
    python -m sb3_sbd plot_diversity --names runs/a/checkpoint_200000_steps.zip --twins runs/b/checkpoint_200000_steps.zip
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym

import sb3_sbd
from sb3_sbd.analysis.diversity import Part, Rollouts, probe, probed_parts
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.experiments.ship import run_facts

#: (part of :func:`probed_parts`, horizontal axis, vertical axis, label, frame) of each row of panels, by the prefix
#: of the env id
ROWS: dict[str, tuple[tuple[str, int, int, str, str], ...]] = {
    "Jaco": (
        ("hand", 0, 2, "hand x / height", "from the arm base"),
        ("object", 0, 1, "object x / y", "from the arm base"),
    ),
    "Ant": (("torso", 0, 1, "torso x / y", "world"),),
}


def run_probe(name: str, n_latents: int, seed: int, n_starts: int) -> tuple[str, dict[str, Part], Rollouts]:
    """
    The env id of the primitive, the parts the probe measures in that env (:func:`probed_parts`), and the primitive's
    deterministic episodes of :func:`sb3_sbd.analysis.diversity.probe` there.
    """
    primitive = sb3_sbd.as_primitive(name)
    entry = primitive.metadata.get("manifest") or run_facts(pathlib.Path(name).parent, pathlib.Path(name).name)
    env = gym.make(entry["env_id"], **entry["env_kwargs"])
    return entry["env_id"], probed_parts(env) or {}, probe(primitive, env, seed, n_latents, n_starts)


def rows_of(env_id: str) -> tuple[tuple[str, int, int, str, str], ...]:
    """The rows of panels for an env id; a ``ValueError`` for an env the probe does not know."""
    for prefix, rows in ROWS.items():
        if env_id.startswith(prefix):
            return rows
    raise ValueError(f"plot_diversity draws the {' and '.join(ROWS)} primitives, not one of {env_id}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd plot_diversity", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--names", nargs="+", default=["jaco/pick-right", "jaco/place-center", "jaco/push-left"])
    parser.add_argument("--twins", nargs="*", default=None, help="the twin of each name (default: its shipped -div0)")
    parser.add_argument("--latents", type=positive_int, default=5, help="number of z values, drawn from N(0, I)")
    parser.add_argument("--starts", type=positive_int, default=5, help="start states per z")
    parser.add_argument("--seed", type=int, default=0, help="seed of the z draws; start seeds are seed + 100 + i")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("logs/diversity"), help="folder of the figures")
    args = parser.parse_args(argv)
    if args.twins is not None and len(args.twins) != len(args.names):
        parser.error(f"--twins needs one twin per name: {len(args.names)} names, {len(args.twins)} twins")
    with needs_extra("plots", "python -m sb3_sbd plot_diversity"):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    args.out.mkdir(parents=True, exist_ok=True)
    columns = ["primitive", "part", "final across z (m)", "final across starts (m)", "trajectory across z (m)", "success"]
    print("| " + " | ".join(columns) + " |")
    print("|" + " --- |" * len(columns))
    shipped = sb3_sbd.shipped_primitives()
    for k, name in enumerate(args.names):
        twins = [args.twins[k]] if args.twins is not None else [t for t in (f"{name}-div0",) if t in shipped]
        variants = [name, *twins]
        probes = [run_probe(variant, args.latents, args.seed, args.starts) for variant in variants]
        rows = rows_of(probes[0][0])
        fig, axes = plt.subplots(len(rows), len(variants), figsize=(4.5 * len(variants), 4 * len(rows)), squeeze=False)
        for column, (variant, (_, parts, result)) in enumerate(zip(variants, probes, strict=True)):
            for row, (part_name, x, y, label, frame) in enumerate(rows):
                part = parts[part_name]
                across, starts = result.spread_across_latents(part), result.spread_across_starts(part)
                track_spread = result.trajectory_spread_across_latents(part)
                figures = f"{across:.3f} | {starts:.3f} | {track_spread:.3f} | {result.successes.mean():.2f}"
                print(f"| {variant} | {part_name} | {figures} |")
                ax = axes[row, column]
                for i in range(args.latents):
                    color = plt.cm.viridis(i / max(args.latents - 1, 1))
                    track = result.tracks(part)[i, 0]
                    ax.plot(track[:, x], track[:, y], color=color, label=f"z{i}")
                    finals = result.finals(part)[i]
                    ax.scatter(finals[:, x], finals[:, y], color=color, s=12)
                ax.set_title(
                    f"{pathlib.Path(variant).name if column else variant}\n{label}: final spread across z "
                    f"{across:.3f} m (starts {starts:.3f} m)",
                    fontsize=8,
                )
                ax.set_xlabel(f"{label.split(' / ')[0]} (m, {frame})")
        for row in range(len(rows)):  # one axis range for every panel of a row
            lows = [min(ax.get_xlim()[0] for ax in axes[row]), min(ax.get_ylim()[0] for ax in axes[row])]
            highs = [max(ax.get_xlim()[1] for ax in axes[row]), max(ax.get_ylim()[1] for ax in axes[row])]
            for ax in axes[row]:
                ax.set_xlim(lows[0], highs[0])
                ax.set_ylim(lows[1], highs[1])
            axes[row, 0].set_ylabel(rows[row][3].split(" / ")[1] + " (m)")
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        stem = name if name in shipped else pathlib.Path(name).parent.name  # a run's folder name
        path = args.out / f"diversity_{stem.replace('/', '_')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"<!-- wrote {path} -->")
    return 0


if __name__ == "__main__":
    sys.exit(main())
