"""
Film a successful composed episode of a trained meta policy (an RL Zoo run of `python -m sb3_sbd methods train
modular-sbd|modular <task>`, or a shipped one with ``--shipped TASK METHOD``): deterministic episodes from seeds
``--seed``, ``--seed + 1``, ... are run without rendering until one succeeds, then that episode is replayed (same
seed, deterministic, so the same episode) with offscreen rendering at every env step and written as an mp4, one
frame per env step played ``--slowdown`` times slower than real time, the last frame held a second. ``--stills``
also writes three of its frames side by side (the first, the middle and the last) as a PNG.

    python -m sb3_sbd record_success runs/results/modular-sbd/ppo/JacoPickPushPlace-v0_1 \
        --out docs/video/JacoPickPushPlace-v0_Modular-SBD.mp4
    python -m sb3_sbd record_success --shipped JacoBarMoving-v0 modular-sbd --out bar.mp4 --stills bar.png
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import sb3_sbd  # noqa: F401  (registers the envs)
from sb3_sbd.common.checks import positive_int
from sb3_sbd.common.episodes import predictor_policy, run_episode
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.common.rendering import save_video
from sb3_sbd.experiments.registry import load_meta_run


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd record_success", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run_dir", type=pathlib.Path, nargs="?", help="RL Zoo run folder of a meta policy")
    parser.add_argument("--shipped", nargs=2, metavar=("TASK", "METHOD"), help="a shipped meta policy instead of a run")
    parser.add_argument("--model", help="model file in the run folder (default: the final <env>.zip)")
    parser.add_argument("--out", type=pathlib.Path, required=True, help="mp4 to write")
    parser.add_argument("--seed", type=int, default=5000, help="seed of the first episode tried")
    parser.add_argument("--tries", type=positive_int, default=100, help="episodes tried before giving up")
    parser.add_argument("--slowdown", type=positive_int, default=5, help="how many times slower than real time (default 5)")
    parser.add_argument("--stills", type=pathlib.Path, default=None, help="PNG of the first, middle and last frame")
    args = parser.parse_args(argv)
    if (args.run_dir is None) == (args.shipped is None):
        parser.error("give a run folder or --shipped TASK METHOD")
    with needs_extra("video", "python -m sb3_sbd record_success"):  # before the episodes, not after them
        import imageio_ffmpeg  # noqa: F401  (imageio's mp4 writer)
    if args.shipped:
        from rl_zoo3.utils import get_wrapper_class

        from sb3_sbd.experiments.registry import hyperparams
        from sb3_sbd.experiments.shipped_meta import load_shipped_meta_policy

        env_id, method = args.shipped
        model = load_shipped_meta_policy(env_id, method)
        shipped_wrapper = get_wrapper_class(hyperparams(method, env_id))
        if shipped_wrapper is None:
            raise SystemExit(f"The yml entry of {method} on {env_id} has no env_wrapper")
        wrapper = shipped_wrapper
    else:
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
    written = save_video(args.out, frames, frames_env.unwrapped.metadata.get("render_fps", 30), slowdown=args.slowdown)
    print(f"{env_id}: seed {seed} succeeded (replay success: {replayed}); wrote {args.out} ({written})")
    if args.stills:
        import imageio

        picked = [0, len(frames) // 2, len(frames) - 1]
        imageio.imwrite(args.stills, np.concatenate([frames[i] for i in picked], axis=1))
        print(f"wrote {args.stills} (frames {', '.join(map(str, picked))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
