"""
Scripted controllers for the Jaco tasks: proofs that the tasks are physically solvable.

An operational-space controller moves an arm's grip centre to a target position with the hand pointing
down at a target yaw; each task script is a short sequence of such targets plus finger commands. The
scripts read the simulator state (privileged information) through the unwrapped env.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.base import JacoEnv


def _yaw_of(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def square_yaw(quat: np.ndarray) -> float:
    """The yaw of a square object (block, container), folded into [-pi/4, pi/4)."""
    return (_yaw_of(quat) + math.pi / 4) % (math.pi / 2) - math.pi / 4


class ArmController:
    """
    Operational-space control of one arm's grip centre: ``tau = J^T Lambda (Kp e - Kd J dq)``.

    The hand points down; ``yaw`` turns it about the vertical from the start posture (fingers closing
    along x). Gravity is compensated by the model, so no gravity term is needed.

    :param env: an (unwrapped) Jaco env
    :param arm: the arm to control
    :param kp: position gain (1/s^2); the orientation gain is half of it
    """

    def __init__(self, env: JacoEnv, arm: str, kp: float = 300.0) -> None:
        self.model, self.data = env.model, env.data
        self.site = self.model.site(f"{arm}_grip").id
        self.hand = self.model.body(f"{arm}_hand_hand").id
        self.dofs = np.array([self.model.joint(f"{arm}_{j}").dofadr[0] for j in scene.ARM_JOINTS])
        self.limits = np.array(scene.TORQUE_LIMITS[:6])
        self.kp = kp
        self._jac = np.zeros((6, self.model.nv))
        self._mass = np.zeros((self.model.nv, self.model.nv))

    def action(self, target: np.ndarray, yaw: float = 0.0) -> np.ndarray:
        """Arm torques (as fractions of the limits, 6 values) that drive the grip centre to ``target``."""
        m, d = self.model, self.data
        mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self.site)
        jac = self._jac[:, self.dofs]
        mujoco.mj_fullM(m, d, self._mass)
        mass = self._mass[np.ix_(self.dofs, self.dofs)]
        rot = d.xmat[self.hand].reshape(3, 3)
        c, s = math.cos(yaw), math.sin(yaw)
        # Start-posture hand frame (x, y, z axes = world y, -x, z), turned by yaw about z.
        desired = np.array([[-s, -c, 0.0], [c, -s, 0.0], [0.0, 0.0, 1.0]])
        ori_err = 0.5 * sum(np.cross(rot[:, i], desired[:, i]) for i in range(3))
        err = np.concatenate([target - d.site_xpos[self.site], ori_err])
        vel = jac @ d.qvel[self.dofs]
        gains = np.array([self.kp] * 3 + [self.kp / 2] * 3)
        acc = gains * err - 2.0 * np.sqrt(gains) * vel
        lam = np.linalg.inv(jac @ np.linalg.solve(mass, jac.T) + 1e-4 * np.eye(6))
        tau = jac.T @ lam @ acc
        return np.clip(tau / self.limits, -1.0, 1.0)


class ScriptedPick:
    """
    Pick the block: descend onto it, close the fingers, lift well above the pick height and hold.

    :param env: a JacoPick env (wrapped or not)
    :param grasp_offset: grip-centre height relative to the block centre when the fingers close (m)
    :param lift_height: the height the grip centre is lifted to (m)
    """

    def __init__(self, env: Any, grasp_offset: float = -0.01, lift_height: float = 1.02, close_steps: int = 25) -> None:
        self.env = env.unwrapped
        self.arm = self.env.agents[0].name
        self.ctrl = ArmController(self.env, self.arm)
        self.grasp_offset = grasp_offset
        self.lift_height = lift_height
        self.close_steps = close_steps
        self.block = self.env.model.body("block").id
        self.finger_dofs = np.array([self.env.model.joint(f"{self.arm}_{j}").dofadr[0] for j in scene.FINGER_JOINTS])
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``)."""
        self.t = 0
        self.closed_at: int | None = None
        self.grasp_xy = np.zeros(2)

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        d = self.env.data
        block = d.xpos[self.block]
        yaw = square_yaw(d.xquat[self.block])
        target = block + np.array([0.0, 0.0, self.grasp_offset])
        fingers = -1.0
        reached = np.linalg.norm(d.site_xpos[self.ctrl.site] - target) < 0.01
        if self.closed_at is None and (reached or self.t >= 40):
            self.closed_at = self.t
            self.grasp_xy = target[:2].copy()
        if self.closed_at is not None:
            fingers = 1.0
            finger_qvel = d.qvel[self.finger_dofs]
            # Lift once the fingers have stalled on the block (or after a time-out).
            stalled = self.t - self.closed_at >= 4 and float(np.abs(finger_qvel).max()) < 0.5
            if stalled or self.t - self.closed_at >= self.close_steps:
                target = np.array([*self.grasp_xy, self.lift_height])
        self.t += 1
        return np.concatenate([self.ctrl.action(target, yaw), [fingers] * 3])


class ScriptedPlace:
    """
    Place the held block: carry it over the goal at its current height, then lower it onto the table.

    :param env: a JacoPlaceCenter or JacoPlaceTowardsArm env (wrapped or not)
    """

    def __init__(self, env: Any) -> None:
        self.env = env.unwrapped
        self.ctrl = ArmController(self.env, "right")
        self.block = self.env.model.body("block").id

    def reset(self) -> None:
        """Start a new episode (nothing to forget: the script is a function of the state)."""

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        d = self.env.data
        block, grip = d.xpos[self.block], d.site_xpos[self.ctrl.site]
        offset = grip - block
        goal = self.env.goal
        if math.dist(block[:2], goal[:2]) > 0.015:
            target = np.array([goal[0], goal[1], max(float(block[2]), 0.96)]) + offset
        else:
            target = goal + offset - np.array([0.0, 0.0, 0.003])
        quat = d.xquat[self.ctrl.hand]
        yaw = 2.0 * math.atan2(quat[3], quat[0]) - math.pi / 2
        return np.concatenate([self.ctrl.action(target, yaw), [1.0] * 3])


class ScriptedPush:
    """
    Push the container: go behind it (on the far side from the destination), lower the closed hand
    next to it and push it towards the destination, slowing down as it gets close.

    :param env: a JacoPush env (wrapped or not)
    :param push_height: the grip-centre height while pushing (m)
    """

    def __init__(self, env: Any, push_height: float = 0.85) -> None:
        self.env = env.unwrapped
        self.arm = self.env.agents[0].name
        self.ctrl = ArmController(self.env, self.arm)
        self.container = self.env.model.body("container").id
        self.push_height = push_height
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``)."""
        self.lowered = False
        box, dest = self.env.data.xpos[self.container][:2], self.env.destination[:2]
        self.direction = (dest - box) / max(1e-6, math.dist(dest, box))

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        d = self.env.data
        box, grip = d.xpos[self.container], d.site_xpos[self.ctrl.site]
        dest = self.env.destination
        # The push direction is fixed at reset: recomputed near the destination it would flip.
        direction = self.direction
        # Behind the container: its half width plus the hand's radius, opposite the push direction.
        behind = box[:2] - (scene.CONTAINER_INNER_HALF + scene.CONTAINER_WALL + 0.045) * direction
        if not self.lowered:
            # Stay above the walls until the hand is past the container's edge, then drop beside it.
            past_edge = float((box[:2] - grip[:2]) @ direction) > scene.CONTAINER_INNER_HALF + 0.02
            target = np.array([*behind, self.push_height if past_edge else 0.95])
            self.lowered = grip[2] < self.push_height + 0.015
        else:
            # Drive the hand so that the container's error shrinks (proportional, capped speed).
            error = dest[:2] - box[:2]
            step = np.clip(2.0 * error, -0.1, 0.1)
            target = np.array([behind[0] + step[0], behind[1] + step[1], self.push_height])
        return np.concatenate([self.ctrl.action(target), [1.0] * 3])
