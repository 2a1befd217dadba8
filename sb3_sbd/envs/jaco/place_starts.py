"""
The start states of the place tasks: block held in the hand, taken from successful pick episodes.

The reference trains its place primitives from the second half of the states of successful pick episodes
whose block is above 0.94 m (``init_qpos_dir``, ``save_qpos``), episodes of its own trained SBD pick. The package
ships two such files for the right arm: ``place_starts.npz``, from scripted picks
(:class:`~sb3_sbd.envs.jaco.scripted.ScriptedPick`), the default, and ``place_starts_jaco2.npz``, from the shipped
SBD pick ``jaco2/pick-right`` (each episode with its own z ~ N(0, I)), as the reference. Regenerate them with::

    python -m sb3_sbd.envs.jaco.place_starts --episodes 50 --seed 0 --every 4
    python -m sb3_sbd.experiments.place_starts --primitive jaco2/pick-right --out place_starts_jaco2.npz

A file holds ``qpos`` (N, nq) of the JacoPick scene (right arm) and ``model``, the signature of the scene's
joint layout. Left-arm starts are the same states moved to the left arm (:func:`to_left_arm`). The place envs'
``start_states`` takes a path or the name of a shipped file (:func:`start_state_path`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_sbd.common.checks import positive_int
from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.pick import JacoPickEnv
from sb3_sbd.envs.jaco.scripted import ScriptedPick

#: the folder of the shipped start-state files
SHIPPED_DIR = Path(__file__).parents[2] / "assets" / "jaco"
DEFAULT_PATH = SHIPPED_DIR / "place_starts.npz"
#: a start state's block must be above this height (the reference's ``dest z + 0.08``)
HELD_HEIGHT = scene.OBJECT_Z + 0.08


def model_signature(model: mujoco.MjModel) -> str:
    """A short identifier of a model's state layout: sizes and joint names."""
    joints = ",".join(model.joint(i).name for i in range(model.njnt))
    return f"nq={model.nq};nv={model.nv};joints={joints}"


def start_state_path(start_states: str | Path | None) -> Path:
    """
    The file of a place env's ``start_states``: None for the default file, a path, or the file name of a shipped file
    (``"place_starts_jaco2.npz"``), so that an RL Zoo ``--env-kwargs`` entry works wherever the package is installed.

    :raises FileNotFoundError: when neither the path nor a shipped file of that name exists
    """
    if start_states is None:
        return DEFAULT_PATH
    path = Path(start_states)
    if path.exists():
        return path
    if path.name == str(start_states) and (SHIPPED_DIR / path.name).exists():
        return SHIPPED_DIR / path.name
    shipped = ", ".join(sorted(f.name for f in SHIPPED_DIR.glob("*.npz")))
    raise FileNotFoundError(f"No start-state file {start_states!r}: neither a path nor a shipped file ({shipped})")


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


#: a new episode's policy: observation -> action
Actor = Callable[[np.ndarray], np.ndarray]
#: given the pick env, what gives each new episode its policy
PolicyMaker = Callable[[gym.Env], Callable[[], Actor]]


def collect_start_states(
    episodes: int, seed: int, every: int, make_policy: PolicyMaker | None = None
) -> tuple[np.ndarray, mujoco.MjModel, int]:
    """
    Run a right-arm pick for ``episodes`` seeds; from each successful episode keep every ``every``-th state of its
    second half whose block is above :data:`HELD_HEIGHT`.

    :param make_policy: the pick that acts, given the env (a trained primitive:
        :func:`sb3_sbd.experiments.place_starts.primitive_policy`); None: the scripted pick
    :return: the states, the scene's model, the number of successful episodes
    :raises ValueError: when no episode succeeds
    """
    env = gym.make("JacoPick-v0", arm="right")
    core: JacoPickEnv = env.unwrapped  # type: ignore[assignment]
    new_episode = (make_policy or scripted_policy)(env)
    block = core.model.joint("block").qposadr[0] + 2
    kept, successes = [], 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        policy = new_episode()
        states, done, info = [], False, dict[str, Any]()
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            states.append(core.data.qpos.copy())
            done = terminated or truncated
        if info["is_success"]:
            successes += 1
            half = np.array(states[len(states) // 2 :])
            kept.append(half[half[:, block] > HELD_HEIGHT][::every])
    if not kept:
        raise ValueError(f"None of the {episodes} pick episodes succeeded: no start states to keep")
    return np.concatenate(kept), core.model, successes


def scripted_policy(env: gym.Env) -> Callable[[], Actor]:
    """Each episode's policy: the scripted pick, reset."""
    policy = ScriptedPick(env)

    def episode() -> Actor:
        policy.reset()
        return policy

    return episode


def save_start_states(out: str | Path, qpos: np.ndarray, model: mujoco.MjModel) -> Path:
    """Write a start-state file (a bare file name goes to the package's assets/jaco); return its path."""
    path = Path(out) if Path(out).parent != Path() else SHIPPED_DIR / out
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, qpos=qpos, model=model_signature(model))
    return path


def arguments(description: str | None) -> argparse.ArgumentParser:
    """The options of the start-state commands (this module's and :mod:`sb3_sbd.experiments.place_starts`)."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--out", default=DEFAULT_PATH.name, help="output .npz file; a bare file name goes to the package's assets/jaco"
    )
    parser.add_argument("--episodes", type=positive_int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=positive_int, default=4, help="keep every n-th state (the file stays small)")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    args = arguments(__doc__).parse_args(argv)
    qpos, model, successes = collect_start_states(args.episodes, args.seed, args.every)
    out = save_start_states(args.out, qpos, model)
    print(f"Wrote {len(qpos)} held states from {successes}/{args.episodes} successful scripted picks to {out}")


if __name__ == "__main__":
    main()
