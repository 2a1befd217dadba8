"""JacoPick-v0: one arm picks up the block in front of it and holds it above the pick height."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.base import JacoEnv, check_arm, quat_distance


class JacoPickEnv(JacoEnv):
    """
    ## Description
    One Kinova Jaco arm (``arm="right"``, the default, or ``"left"``) picks up a 5 cm block that lies on
    the table in front of it and holds it above the pick height; the other arm stays idle (zero
    torque, gravity compensated). Appendix A of "Learning to Coordinate Manipulation Skills via Skill
    Behavior Diversification" (Lee et al., ICLR 2020).

    ## Action Space
    ``Box(-1, 1, (9,), float32)``: torques as fractions of the limits (N m).

    | Num | Action                      | Limit (N m) | Actuator            |
    | --- | --------------------------- | ----------- | ------------------- |
    | 0-2 | torques of joints 1-3       | 30.5        | ``{arm}_joint_1-3`` |
    | 3-5 | torques of joints 4-6       | 6.8         | ``{arm}_joint_4-6`` |
    | 6-8 | torques of fingers 1-3      | 5.0         | ``{arm}_hand_finger_1-3`` |

    ## Observation Space
    ``Box(-inf, inf, (44,), float64)``, positions relative to the arm's base (world-aligned axes):

    | Num   | Observation                                   | Unit  |
    | ----- | --------------------------------------------- | ----- |
    | 0-8   | joint positions: 6 arm joints, 3 fingers      | rad   |
    | 9-17  | joint velocities, clipped to +-30             | rad/s |
    | 18-20 | hand position                                 | m     |
    | 21-24 | hand orientation (world quaternion w, x, y, z)| -     |
    | 25-27 | hand linear velocity (world)                  | m/s   |
    | 28-30 | hand angular velocity (world)                 | rad/s |
    | 31-33 | block position                                | m     |
    | 34-37 | block orientation (world quaternion)          | -     |
    | 38-40 | block linear velocity                         | m/s   |
    | 41-43 | block angular velocity                        | rad/s |

    ## Rewards
    The change per step of the potential ``500 (z - z0) - 100 d(gripper, block) - 1000 d_xy(block, block0)
    - 1000 |q - q0|``, plus ``10 t_hold + 100 success - 1e-4 ||a||^2`` every step, with ``t_hold`` the
    number of consecutive steps the block has been above the pick height; ``info`` holds each term
    (``reward_height``, ``reward_reach``, ``reward_xy_drift``, ``reward_rotation``, ``reward_hold``,
    ``reward_success``, ``reward_ctrl``).

    ## Start state
    The arm in the start posture (grip centre 0.1 m above the block, hand pointing down, fingers open)
    plus uniform joint noise; the block at 0.46 m ahead, 0.04 m right of the arm base with uniform
    xy and yaw noise.

    ## Episode end
    Success (``info["is_success"]``): the block held above the pick height for ``hold_steps`` steps.
    Terminated on failure: the block dropped after a lift, or off the table. Truncated after 100 steps
    (the registration's ``max_episode_steps``).

    :param arm: ``"right"`` or ``"left"``
    :param pick_height: the height (m) the block must be held above
    :param hold_steps: consecutive steps above the pick height needed for success
    :param drift_coef: weight of the block's xy displacement in the potential (the paper: 1000)
    :param rotation_coef: weight of the block's rotation in the potential (the paper: 1000)
    :param kwargs: see :class:`~sb3_sbd.envs.jaco.base.JacoEnv`
    """

    def __init__(
        self,
        arm: str = "right",
        pick_height: float = 0.93,
        hold_steps: int = 20,
        drift_coef: float = 1000.0,
        rotation_coef: float = 1000.0,
        **kwargs: Any,
    ) -> None:
        check_arm(arm)
        self.arm = arm
        self._pick_height = pick_height
        self._hold_steps = hold_steps
        self._drift_coef = drift_coef
        self._rotation_coef = rotation_coef
        super().__init__(
            objects={"block": scene.object_start("block", arm)},
            agents=[(arm, "block")],
            pickle_kwargs={
                "arm": arm,
                "pick_height": pick_height,
                "hold_steps": hold_steps,
                "drift_coef": drift_coef,
                "rotation_coef": rotation_coef,
                **kwargs,
            },
            **kwargs,
        )
        self._grip = self.data.site_xpos[self.model.site(f"{arm}_grip").id]
        self._block_pos = self.data.xpos[self.model.body("block").id]
        self._block_quat = self.data.xquat[self.model.body("block").id]
        self._init_pos = np.zeros(3)
        self._init_quat = np.zeros(4)
        self._hold = 0
        self._lifted = False

    def _reset_task(self) -> None:
        self._init_pos = self._block_pos.copy()
        self._init_quat = self._block_quat.copy()
        self._hold = 0
        self._lifted = False

    def _potentials(self) -> dict[str, float]:
        block = self._block_pos
        return {
            "reward_height": 500.0 * (float(block[2]) - float(self._init_pos[2])),
            "reward_reach": -100.0 * math.dist(self._grip, block),
            "reward_xy_drift": -self._drift_coef * math.dist(block[:2], self._init_pos[:2]),
            "reward_rotation": -self._rotation_coef * quat_distance(self._block_quat, self._init_quat),
        }

    def _evaluate(self) -> tuple[dict[str, float], bool, bool]:
        z = float(self._block_pos[2])
        above = z > self._pick_height
        self._hold = self._hold + 1 if above else 0
        self._lifted = self._lifted or above
        success = self._hold >= self._hold_steps
        dropped = self._lifted and z < self._init_pos[2] + 0.01
        terms = {"reward_hold": 10.0 * self._hold, "reward_success": 100.0 * success}
        return terms, dropped or scene.off_table(self._block_pos), success
