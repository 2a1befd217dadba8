"""
The start states of the place tasks: block held in the hand, taken from successful pick episodes.

The reference trains its place primitives from the second half of the states of successful pick episodes
whose block is above 0.94 m (``init_qpos_dir``, ``save_qpos``). The package ships such a file for the right
arm, made from scripted picks (:class:`~sb3_sbd.envs.jaco.scripted.ScriptedPick`); regenerate it with::

    python -m sb3_sbd.envs.jaco.place_starts --episodes 50 --seed 0 --every 4

A file holds ``qpos`` (N, nq) of the JacoPick scene (right arm) and ``model``, the signature of the scene's
joint layout. Left-arm starts are the same states moved to the left arm (:func:`to_left_arm`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_sbd.common.checks import positive_int
from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.pick import JacoPickEnv
from sb3_sbd.envs.jaco.scripted import ScriptedPick

DEFAULT_PATH = Path(__file__).parents[2] / "assets" / "jaco" / "place_starts.npz"
#: a start state's block must be above this height (the reference's ``dest z + 0.08``)
HELD_HEIGHT = scene.OBJECT_Z + 0.08


def model_signature(model: mujoco.MjModel) -> str:
    """A short identifier of a model's state layout: sizes and joint names."""
    joints = ",".join(model.joint(i).name for i in range(model.njnt))
    return f"nq={model.nq};nv={model.nv};joints={joints}"


def load_start_states(path: str | Path, model: mujoco.MjModel) -> np.ndarray:
    """
    The held states of a start-state file, checked against ``model``.

    :raises ValueError: when the file lacks a key, was written for another model, or holds a state that is not
        finite or whose block is not above :data:`HELD_HEIGHT`
    """
    with np.load(path) as f:
        missing = {"qpos", "model"} - set(f.files)
        if missing:
            raise ValueError(f"Start-state file {path} lacks {sorted(missing)}")
        qpos, signature = f["qpos"], str(f["model"])
    if signature != model_signature(model):
        raise ValueError(f"Start-state file {path} was written for another model ({signature[:60]}...)")
    if qpos.ndim != 2 or qpos.shape[1] != model.nq or len(qpos) == 0:
        raise ValueError(f"Start-state file {path}: expected qpos of shape (N, {model.nq}), got {qpos.shape}")
    block_z = qpos[:, model.joint("block").qposadr[0] + 2]
    if not np.all(np.isfinite(qpos)) or np.any(block_z <= HELD_HEIGHT):
        raise ValueError(f"Start-state file {path}: every state must be finite with the block above {HELD_HEIGHT} m")
    return qpos


def to_left_arm(qpos: np.ndarray, model: mujoco.MjModel) -> np.ndarray:
    """Right-arm held states moved to the left arm: the arms swap postures, the block moves with its arm."""
    moved = qpos.copy()
    right, left = (int(model.joint(f"{arm}_joint_1").qposadr[0]) for arm in ("right", "left"))
    moved[..., right : right + 9], moved[..., left : left + 9] = qpos[..., left : left + 9], qpos[..., right : right + 9]
    block = int(model.joint("block").qposadr[0])
    moved[..., block + 1] += scene.MOUNTS["left"][1] - scene.MOUNTS["right"][1]
    return moved


def collect_start_states(episodes: int, seed: int, every: int) -> tuple[np.ndarray, mujoco.MjModel, int]:
    """
    Run the scripted pick (right arm) for ``episodes`` seeds; from each successful episode keep every
    ``every``-th state of its second half whose block is above :data:`HELD_HEIGHT`.

    :return: the states, the scene's model, the number of successful episodes
    """
    env = gym.make("JacoPick-v0", arm="right")
    core: JacoPickEnv = env.unwrapped  # type: ignore[assignment]
    policy = ScriptedPick(env)
    block = core.model.joint("block").qposadr[0] + 2
    kept, successes = [], 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        policy.reset()
        states, done, info = [], False, dict[str, Any]()
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            states.append(core.data.qpos.copy())
            done = terminated or truncated
        if info["is_success"]:
            successes += 1
            half = np.array(states[len(states) // 2 :])
            kept.append(half[half[:, block] > HELD_HEIGHT][::every])
    return np.concatenate(kept), core.model, successes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(DEFAULT_PATH), help="output .npz file (default: the shipped file)")
    parser.add_argument("--episodes", type=positive_int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=positive_int, default=4, help="keep every n-th state (the file stays small)")
    args = parser.parse_args()
    qpos, model, successes = collect_start_states(args.episodes, args.seed, args.every)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, qpos=qpos, model=model_signature(model))
    print(f"Wrote {len(qpos)} held states from {successes}/{args.episodes} successful scripted picks to {args.out}")


if __name__ == "__main__":
    main()
