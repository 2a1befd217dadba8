"""
Film a successful composed episode of a trained meta policy (an RL Zoo run of `python -m sb3_sbd.methods train
modular-sbd|modular <task>`): deterministic episodes from seeds ``--seed``, ``--seed + 1``, ... are run without
rendering until one succeeds, then that episode is replayed (same seed, deterministic, so the same episode) with
offscreen rendering at every env step and written as an mp4.

    MUJOCO_GL=egl python -m sb3_sbd record_success runs/results/modular-sbd/ppo/JacoPickPushPlace-v0_1 \
        --out docs/video/JacoPickPushPlace-v0_Modular-SBD.mp4
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym
import imageio

import sb3_sbd  # noqa: F401  (registers the envs)
from sb3_sbd.checks import positive_int
from sb3_sbd.episodes import predictor_policy, run_episode
from sb3_sbd.methods import load_meta_run


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd record_success", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run_dir", type=pathlib.Path, help="RL Zoo run folder of a meta policy")
    parser.add_argument("--model", help="model file in the run folder (default: the final <env>.zip)")
    parser.add_argument("--out", type=pathlib.Path, required=True, help="mp4 to write")
    parser.add_argument("--seed", type=int, default=5000, help="seed of the first episode tried")
    parser.add_argument("--tries", type=positive_int, default=100, help="episodes tried before giving up")
    args = parser.parse_args(argv)
    env_id, wrapper, model = load_meta_run(args.run_dir, args.model)

    env = wrapper(gym.make(env_id))  # one env for all tries: each reset with its seed starts the same episode
    for seed in range(args.seed, args.seed + args.tries):
        if run_episode(env, predictor_policy(model), seed).success:
            break
    else:
        raise SystemExit(f"No success in {args.tries} deterministic episodes (seeds {args.seed}-{seed}): nothing to film")
    frames_env = gym.wrappers.RenderCollection(gym.make(env_id, render_mode="rgb_array"))
    replayed = run_episode(wrapper(frames_env), predictor_policy(model), seed).success
    frames = frames_env.render()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(args.out, frames, fps=frames_env.unwrapped.metadata.get("render_fps", 30))  # type: ignore[arg-type]
    print(f"{env_id}: seed {seed} succeeded (replay success: {replayed}); wrote {args.out} ({len(frames)} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
