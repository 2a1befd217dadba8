"""
Show that the behavior embedding z changes what a shipped primitive does: for a handful of z, run the primitive
from the same start states, plot the hand trajectories (the SBD primitive beside its diversity-0 twin where that is
shipped) and print the spread of final hand and object positions across z against the spread across start states,
and the success rate of those episodes. A name is a shipped primitive or the model zip of an RL Zoo run.

    python -m sb3_sbd plot_diversity --names jaco/pick-right jaco/push-left --out docs/img
    python -m sb3_sbd plot_diversity --names logs/sac_sbd/JacoPlaceCenter-v0_1/JacoPlaceCenter-v0.zip
"""

from __future__ import annotations

import argparse
import functools
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import sb3_sbd
from sb3_sbd.callbacks import mean_pairwise_distance
from sb3_sbd.episodes import run_episode
from sb3_sbd.primitives.ship import run_facts

# Per-agent observation layout of the Jaco envs (docs/envs_jaco.md): arm 18, hand 13 (position first), object 13.
HAND, OBJECT = slice(18, 21), slice(31, 34)


def trajectories(name: str, latents: np.ndarray, seeds: list[int]) -> tuple[np.ndarray, float]:
    """
    Observations of every step, shape (n_latents, n_seeds, steps + 1, obs_dim) (an episode ending early is padded),
    and the success rate of the episodes.
    """
    primitive = sb3_sbd.as_primitive(name)
    entry = primitive.metadata.get("manifest") or run_facts(pathlib.Path(name).parent, pathlib.Path(name).name)
    env = gym.make(entry["env_id"], **entry["env_kwargs"])
    limit = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 100
    out = np.zeros((len(latents), len(seeds), limit + 1, primitive.obs_dim))
    successes = []
    for i, z in enumerate(latents):
        for j, seed in enumerate(seeds):
            episode = run_episode(env, functools.partial(primitive.act, z=z), seed)
            out[i, j, : episode.length + 1] = episode.observations
            out[i, j, episode.length + 1 :] = episode.observations[-1]
            successes.append(episode.success)
    return out, float(np.mean(successes))


def spreads(obs: np.ndarray, part: slice) -> tuple[float, float]:
    """(mean pairwise distance across z of the seed-averaged final positions, mean across-seed spread per z)."""
    finals = obs[:, :, -1, part]
    return mean_pairwise_distance(finals.mean(axis=1)), float(np.mean([mean_pairwise_distance(f) for f in finals]))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd plot_diversity", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--names", nargs="+", default=["jaco/pick-right", "jaco/place-center", "jaco/push-left"])
    parser.add_argument("--latents", type=int, default=5, help="number of z values (drawn from N(0, I), seed 0)")
    parser.add_argument("--seeds", type=int, default=5, help="start states per z")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("logs/diversity"), help="folder of the figures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    latents = np.random.default_rng(0).standard_normal((args.latents, 5))
    seeds = list(range(args.seeds))
    columns = ("primitive", "hand spread across z (m)", "across starts (m)", "object spread across z (m)", "across starts (m)")
    print("| " + " | ".join((*columns, "success")) + " |")
    print("| --- | --- | --- | --- | --- | --- |")
    shipped = sb3_sbd.shipped_primitives()
    for name in args.names:
        variants = [name, *(twin for twin in (f"{name}-div0",) if twin in shipped)]  # the diversity-0 twin, if shipped
        fig, axes = plt.subplots(1, len(variants), figsize=(4.5 * len(variants), 4), sharex=True, sharey=True, squeeze=False)
        for ax, variant in zip(axes[0], variants, strict=True):
            obs, success = trajectories(variant, latents, seeds)
            hand, hand_within = spreads(obs, HAND)
            obj, obj_within = spreads(obs, OBJECT)
            print(f"| {variant} | {hand:.3f} | {hand_within:.3f} | {obj:.3f} | {obj_within:.3f} | {success:.2f} |")
            for i in range(len(latents)):
                color = plt.cm.viridis(i / max(len(latents) - 1, 1))
                ax.plot(obs[i, 0, :, HAND.start], obs[i, 0, :, HAND.start + 2], color=color, label=f"z{i}")
                ax.scatter(obs[i, :, -1, HAND.start], obs[i, :, -1, HAND.start + 2], color=color, s=12)
            ax.set_title(f"{variant}\nfinal-hand spread across z {hand:.3f} m (starts {hand_within:.3f} m)", fontsize=9)
            ax.set_xlabel("hand x relative to arm base (m)")
        axes[0, 0].set_ylabel("hand height relative to arm base (m)")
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
