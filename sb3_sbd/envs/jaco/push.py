"""JacoPush-v0: one arm pushes the tray across the table to the destination (the reference's two_jaco_push)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.task import JacoTaskEnv, Observed, check_arm, grip_position

#: where the tray must go, for either arm (the reference's ``target_pos``)
DESTINATION = (0.3, -0.03, scene.OBJECT_Z)
REACHED = 0.1  # the reach term turns constant once the grip centre has come this close to the tray
TOLERANCE = 0.02  # the tray counts as at the destination within this distance
HOLD_STEPS = 10  # success: at the destination for more than this many steps


def reference_quat_distance(quat: np.ndarray, start: np.ndarray) -> float:
    """
    The reference's orientation measure of the push tray. It builds a rotation from each (w, x, y, z)
    quaternion by reading (w, x, y) as the rotation axis and z as the angle (pyquaternion's axis-angle
    constructor), and returns the geodesic distance (half the relative rotation angle) between the two.
    For a tray that only turns about the vertical by ``a`` from a level start this is ``sin(a / 2) / 2``.
    """

    def build(q: np.ndarray) -> np.ndarray:
        axis = q[:3] / np.linalg.norm(q[:3])
        return np.concatenate([[math.cos(q[3] / 2)], math.sin(q[3] / 2) * axis])

    return math.acos(min(1.0, max(-1.0, float(build(quat) @ build(start)))))


class JacoPushEnv(JacoTaskEnv, utils.EzPickle):
    """
    ## Description
    One Kinova Jaco arm (``arm="left"``, the default, or ``"right"``) pushes a tray (22 x 22 cm floor, 6 cm
    walls, 0.26 m outside, 1 kg, friction 0.05) from in front of it to the destination (0.3, -0.03) and
    keeps it there (``env/jaco/primitives/two_jaco_push.py`` of the paper's reference implementation; the
    left arm pushes it 0.23 m in -y, the right arm 0.17 m in +y). Spaces as
    :class:`~sb3_sbd.envs.jaco.pick.JacoPickEnv`, the tray's body origin (the centre of its walls' top) as
    the object.

    ## Rewards
    Potential terms, paid as their change: ``reward_reach`` (``-100 d(grip, tray)`` until that distance
    first drops below 0.1 m, then the constant -5), ``reward_distance`` (``-500 d(tray, destination)`` in
    3-D), ``reward_rotation`` (``-30 x`` the reference's orientation measure of the tray against its start,
    :func:`reference_quat_distance`). ``reward_success``: 1000 once; ``reward_ctrl``: ``-1e-4 ||a||^2``.

    ## Starting State
    Both arms in the reference's posture with uniform noise +-0.005 on joint positions and velocities; the
    tray at (0.3, +-0.2, 0.86) plus a uniform draw in a 1 cm disk.

    ## Episode End
    Success (terminates): the tray within 0.02 m of the destination for more than 10 steps. Failure
    (terminates): the tray leaves the 0.02 m zone after entering it. Truncation: 100 steps.

    ``info`` also holds ``destination_distance``, ``hold_steps`` and ``arm_contact``.

    :param arm: the driven arm, ``"left"`` or ``"right"``
    :param kwargs: ``frame_skip`` and the rendering arguments of :class:`~sb3_sbd.envs.jaco.task.JacoTaskEnv`
    """

    potential_terms = ("reward_reach", "reward_distance", "reward_rotation")

    def __init__(self, arm: str = "left", **kwargs: Any) -> None:
        utils.EzPickle.__init__(self, arm=arm, **kwargs)
        self.arm = check_arm(arm)
        self.destination = np.array(DESTINATION)
        super().__init__(
            arms=[arm],
            objects={"container": (*scene.OBJECT_XY[arm], scene.OBJECT_Z)},
            observed={arm: Observed("container")},
            contacts=None,
            success_reward=1000.0,
            ctrl_cost_weight=1e-4,
            object_radius=0.01,
            object_yaw=0.0,
            **kwargs,
        )
        self._grip = grip_position(self, arm)
        self._pos, self._quat = self.object_pose("container")
        self._start_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._reached = False
        self._hold_steps = 0

    def _start_task(self) -> None:
        self._start_quat = self._quat.copy()
        self._hold_steps = 0
        self._reached = math.dist(self._grip, self._pos) < REACHED

    def destination_distance(self) -> float:
        """The tray's distance to the destination (3-D)."""
        return math.dist(self._pos, self.destination)

    def _update_task(self) -> None:
        self._reached = self._reached or math.dist(self._grip, self._pos) < REACHED
        if self.destination_distance() < TOLERANCE:
            self._hold_steps += 1

    def _potentials(self) -> dict[str, float]:
        reach = 0.05 if self._reached else math.dist(self._grip, self._pos)
        return {
            "reward_reach": -100.0 * reach,
            "reward_distance": -500.0 * self.destination_distance(),
            "reward_rotation": -30.0 * reference_quat_distance(self._quat, self._start_quat),
        }

    def _is_success(self) -> bool:
        return self._hold_steps > HOLD_STEPS

    def _is_failure(self) -> bool:
        return self._hold_steps > 0 and self.destination_distance() >= TOLERANCE

    def _diagnostics(self) -> dict[str, Any]:
        return {
            "arm_contact": self.arm_contact(),
            "destination_distance": self.destination_distance(),
            "hold_steps": self._hold_steps,
        }
