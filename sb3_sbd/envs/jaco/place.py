"""
JacoPlaceCenter-v0 and JacoPlaceTowardsArm-v0: the right arm, holding the block, puts it on the table
at a destination.

Start states: by default the block is put between the open fingers at the start posture and the fingers
are closed on it for a short settling phase (no pick run needed). Alternatively, ``start_states`` names
an ``.npz`` file of held states (``qpos``, ``qvel``, ``model``), e.g. the final states of successful
JacoPick episodes, written by :func:`save_start_states` or by running this module::

    python -m sb3_sbd.envs.jaco.place --out place_starts.npz --episodes 50
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.base import JacoEnv, yaw_quat
from sb3_sbd.envs.jaco.scripted import ArmController

HELD_HEIGHT = 0.94
_SETTLE_STEPS = 20
_FREEZE_STEPS = 6
_LIFT = 0.04
_FINGER_PRESHAPE = 0.8
_FINGER_BODIES = tuple(f"right_hand_b_finger_{i}" for i in (1, 2, 3))


def model_signature(model: mujoco.MjModel) -> str:
    """A short identifier of a model's state layout: sizes and joint names."""
    joints = ",".join(model.joint(i).name for i in range(model.njnt))
    return f"nq={model.nq};nv={model.nv};joints={joints}"


def held_state(env: gym.Env) -> np.ndarray:
    """The current ``[qpos, qvel]`` of a JacoPick (right arm) or place env, to save as a start state."""
    data = env.unwrapped.data  # type: ignore[attr-defined]
    return np.concatenate([data.qpos, data.qvel])


def save_start_states(path: str | Path, env: gym.Env, states: Sequence[np.ndarray]) -> None:
    """
    Write held states (from :func:`held_state`) to an ``.npz`` file that the place envs accept.

    :param path: the file to write
    :param env: a JacoPick (right arm) or place env, whose model the states belong to
    :param states: the ``[qpos, qvel]`` vectors
    """
    model = env.unwrapped.model  # type: ignore[attr-defined]
    stacked = np.asarray(states, dtype=np.float64)
    np.savez(path, qpos=stacked[:, : model.nq], qvel=stacked[:, model.nq :], model=model_signature(model))


class _JacoPlaceEnv(JacoEnv):
    """
    ## Description
    The right Jaco arm starts holding the 5 cm block above 0.94 m and must put it down on the table at
    the destination, still holding it (appendix A of Lee et al., ICLR 2020). Spaces as JacoPick's
    (:class:`~sb3_sbd.envs.jaco.pick.JacoPickEnv`): observation 44, action 9.

    ## Rewards
    The change per step of ``-500 d_xy(block, goal) - 500 |z - z_goal|``, plus ``500 success - 1e-4 ||a||^2``
    every step (``reward_distance``,
    ``reward_height``, ``reward_success``, ``reward_ctrl`` in ``info``), with ``z_goal`` the block's
    resting height on the table.

    ## Episode end
    Success: the block within 0.04 m (xy) of the goal, resting on the table, touched by at least two
    fingers. Terminated: the block falls (no finger touches it while it is off the table) or leaves
    the table. Truncated after 100 steps.

    :param start_states: optional ``.npz`` file of held states (see :func:`save_start_states`)
    :param goal_tolerance: success radius in xy (m)
    :param kwargs: see :class:`~sb3_sbd.envs.jaco.base.JacoEnv`
    """

    goal_xy: tuple[float, float] = (0.0, 0.0)

    def __init__(self, start_states: str | Path | None = None, goal_tolerance: float = 0.04, **kwargs: Any) -> None:
        self._goal_tolerance = goal_tolerance
        contacts = {f"finger_{i}": ("subtree", body, "geom", "block") for i, body in enumerate(_FINGER_BODIES, 1)}
        super().__init__(
            objects={"block": scene.object_start("block", "right")},
            agents=[("right", "block")],
            contacts=contacts,
            pickle_kwargs={"start_states": start_states, "goal_tolerance": goal_tolerance, **kwargs},
            **kwargs,
        )
        self.goal = np.array([*self.goal_xy, scene.REST_HEIGHT["block"]])
        self._block_pos = self.data.xpos[self.model.body("block").id]
        self._grip = self.data.site_xpos[self.model.site("right_grip").id]
        self._hand_quat = self.data.xquat[self.model.body("right_hand_hand").id]
        self._fingers = np.array([self.model.actuator(f"right_{j}").id for j in scene.FINGER_JOINTS])
        self._arm_dofs = np.array([self.model.joint(f"right_{j}").dofadr[0] for j in scene.ARM_JOINTS])
        self._start_states = None if start_states is None else self._load_states(start_states)

    def _load_states(self, path: str | Path) -> np.ndarray:
        with np.load(path) as f:
            missing = {"qpos", "qvel", "model"} - set(f.files)
            if missing:
                raise ValueError(f"Start-state file {path} lacks {sorted(missing)}")
            qpos, qvel, signature = f["qpos"], f["qvel"], str(f["model"])
        if signature != model_signature(self.model):
            raise ValueError(f"Start-state file {path} was written for another model ({signature[:60]}...)")
        if qpos.ndim != 2 or qpos.shape[1] != self.model.nq or qvel.shape != (len(qpos), self.model.nv) or len(qpos) == 0:
            raise ValueError(
                f"Start-state file {path}: expected qpos (N, {self.model.nq}) and qvel (N, {self.model.nv}), "
                f"got {qpos.shape} and {qvel.shape}"
            )
        block_z = qpos[:, self._free_qpos["block"] + 2]
        if not np.all(np.isfinite(qpos)) or not np.all(np.isfinite(qvel)) or np.any(block_z <= HELD_HEIGHT):
            raise ValueError(f"Start-state file {path}: every state must be finite with the block above {HELD_HEIGHT} m")
        return np.concatenate([qpos, qvel], axis=1)

    def _reset_task(self) -> None:
        if self._start_states is not None:
            state = self._start_states[self.np_random.integers(len(self._start_states))]
            self.set_state(state[: self.model.nq], state[self.model.nq :])
            return
        self._grasp_block()

    def _grasp_block(self) -> None:
        """Put the block between the open fingers, close them on it and let the grasp settle."""
        d = self.data
        adr = self._free_qpos["block"]
        # The fingertips close ~1 cm below the block centre; the block's faces align with the hand's.
        d.qpos[adr : adr + 3] = self._grip + np.array([0.0, 0.0, 0.012])
        hand_yaw = 2.0 * math.atan2(self._hand_quat[3], self._hand_quat[0])
        d.qpos[adr + 3 : adr + 7] = yaw_quat(hand_yaw)
        # Fingers nearly closed (on a 5 cm block they touch at ~0.95 rad), so the close is short.
        d.qpos[self._robot_qpos["right"][6:]] = _FINGER_PRESHAPE
        mujoco.mj_forward(self.model, d)
        hold = d.qpos[self._robot_qpos["right"][:6]].copy()
        block_qpos = d.qpos[adr : adr + 7].copy()
        block_dof = self._free_qvel["block"]
        lift = ArmController(self, "right")
        lift_target = self._grip + np.array([0.0, 0.0, _LIFT])
        d.ctrl[self._fingers] = 1.0
        for step in range(_SETTLE_STEPS):
            if step < _FREEZE_STEPS:
                # Joint PD (in units of the torque limits) holds the arm and the block stays in place
                # until the fingers have closed on it.
                d.ctrl[:6] = np.clip(
                    2.0 * (hold - d.qpos[self._robot_qpos["right"][:6]]) - 0.2 * d.qvel[self._arm_dofs], -1, 1
                )
                d.qpos[adr : adr + 7] = block_qpos
                d.qvel[block_dof : block_dof + 6] = 0.0
            else:
                # Then lift it clear of the held height, as after a pick.
                d.ctrl[:6] = lift.action(lift_target, hand_yaw - math.pi / 2)
            mujoco.mj_step(self.model, d, nstep=self.frame_skip)
        d.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, d)

    def _held(self) -> bool:
        return sum(self.contacts(f"finger_{i}") > 0 for i in (1, 2, 3)) >= 2

    def _potentials(self) -> dict[str, float]:
        block = self._block_pos
        return {
            "reward_distance": -500.0 * math.dist(block[:2], self.goal[:2]),
            "reward_height": -500.0 * abs(float(block[2]) - self.goal[2]),
        }

    def _evaluate(self) -> tuple[dict[str, float], bool, bool]:
        block = self._block_pos
        on_table = abs(float(block[2]) - self.goal[2]) < 0.005
        success = math.dist(block[:2], self.goal[:2]) < self._goal_tolerance and on_table and self._held()
        touched = any(self.contacts(f"finger_{i}") for i in (1, 2, 3))
        fell = not touched and not on_table
        return {"reward_success": 500.0 * success}, fell or scene.off_table(block), success


class JacoPlaceCenterEnv(_JacoPlaceEnv):
    __doc__ = (_JacoPlaceEnv.__doc__ or "") + "\n    Destination: the table centre in front of the arms, (0.3, -0.02).\n"
    goal_xy = (0.3, -0.02)


class JacoPlaceTowardsArmEnv(_JacoPlaceEnv):
    __doc__ = (_JacoPlaceEnv.__doc__ or "") + "\n    Destination: towards the right arm's base, (0.15, -0.2).\n"
    goal_xy = (0.15, -0.2)


def _collect(out: str, episodes: int, seed: int) -> None:
    from sb3_sbd.envs.jaco.scripted import ScriptedPick

    env = gym.make("JacoPick-v0", arm="right")
    policy = ScriptedPick(env)
    states = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        policy.reset()
        done, info = False, dict[str, Any]()
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        core: JacoEnv = env.unwrapped  # type: ignore[assignment]
        if info.get("is_success") and core.data.xpos[core.model.body("block").id][2] > HELD_HEIGHT:
            states.append(held_state(env))
    save_start_states(out, env, states)
    print(f"Wrote {len(states)} held states from {episodes} scripted pick episodes to {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Write place start states from successful scripted pick episodes")
    parser.add_argument("--out", required=True, help="output .npz file")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    _collect(args.out, args.episodes, args.seed)
