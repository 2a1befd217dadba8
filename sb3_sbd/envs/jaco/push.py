"""JacoPush-v0: one arm pushes the container across the table to the destination."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.base import JacoEnv, check_arm, quat_distance

# The destination relative to the container's start: the left arm's container goes from (0.3, 0.2)
# to the paper's (0.3, -0.03). The right arm's uses the same offset, so a push primitive fits both arms.
PUSH_OFFSET_XY = (0.0, -0.23)


def upright(quat: np.ndarray) -> bool:
    """Whether a body with world quaternion ``quat`` has its z axis within 60 degrees of vertical."""
    _, x, y, _ = quat
    return 1.0 - 2.0 * (x * x + y * y) > 0.5


class JacoPushEnv(JacoEnv):
    """
    ## Description
    One Kinova Jaco arm (``arm="left"``, the default, or ``"right"``) pushes an open container (14 x 14
    x 5 cm) from in front of it 0.23 m in -y, to the table centre for the left arm (appendix A of Lee et
    al., ICLR 2020). Action and observation as :class:`~sb3_sbd.envs.jaco.pick.JacoPickEnv`, with the
    container (its centre) as the object.

    ## Rewards
    The change per step of ``-100 d(gripper, container) - 500 d(container, destination) - 30 |q - q0|``,
    plus ``10 t_hold + 1000 success - 1e-4 ||a||^2`` every step (``reward_reach``, ``reward_distance``,
    ``reward_rotation``, ``reward_hold``, ``reward_success``, ``reward_ctrl``), with distances to the
    destination in xy and ``t_hold`` the number of consecutive steps the container has been within the
    tolerance.

    ## Episode end
    Success: the container within 0.02 m (xy) of the destination for 10 consecutive steps. Terminated:
    the container tipped over or off the table. Truncated after 100 steps.

    :param arm: ``"left"`` or ``"right"``
    :param tolerance: success radius (m)
    :param hold_steps: consecutive steps within the tolerance needed for success
    :param kwargs: see :class:`~sb3_sbd.envs.jaco.base.JacoEnv`
    """

    def __init__(self, arm: str = "left", tolerance: float = 0.02, hold_steps: int = 10, **kwargs: Any) -> None:
        check_arm(arm)
        self.arm = arm
        self._tolerance = tolerance
        self._hold_steps = hold_steps
        start = scene.object_start("container", arm)
        self.destination = np.array([start[0] + PUSH_OFFSET_XY[0], start[1] + PUSH_OFFSET_XY[1], start[2]])
        super().__init__(
            objects={"container": start},
            agents=[(arm, "container")],
            pickle_kwargs={"arm": arm, "tolerance": tolerance, "hold_steps": hold_steps, **kwargs},
            **kwargs,
        )
        self._grip = self.data.site_xpos[self.model.site(f"{arm}_grip").id]
        self._pos = self.data.xpos[self.model.body("container").id]
        self._quat = self.data.xquat[self.model.body("container").id]
        self._init_quat = np.zeros(4)
        self._hold = 0

    def _reset_task(self) -> None:
        self._init_quat = self._quat.copy()
        self._hold = 0

    def _potentials(self) -> dict[str, float]:
        pos = self._pos
        return {
            "reward_reach": -100.0 * math.dist(self._grip, pos),
            "reward_distance": -500.0 * math.dist(pos[:2], self.destination[:2]),
            "reward_rotation": -30.0 * quat_distance(self._quat, self._init_quat),
        }

    def _evaluate(self) -> tuple[dict[str, float], bool, bool]:
        pos = self._pos
        self._hold = self._hold + 1 if math.dist(pos[:2], self.destination[:2]) < self._tolerance else 0
        success = self._hold >= self._hold_steps
        terms = {"reward_hold": 10.0 * self._hold, "reward_success": 1000.0 * success}
        return terms, scene.off_table(pos) or not upright(self._quat), success
