"""JacoPick-v0: one arm picks up the block in front of it and holds it in the air (the reference's two_jaco_pick)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.common.checks import check_real
from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.task import JacoTaskEnv, Observed, check_arm, grip_position

REACHED = 0.04  # the reach term switches off once the grip centre has come this close to the block
IN_HAND = 0.06  # grip-centre distance below which the block counts as in the hand
IN_AIR = 0.02  # lift above the nominal start height above which the block counts as in the air
HOLD_HEIGHT = 0.12  # lift above which an in-hand step counts as held
PICK_CAP = 0.2  # the pick term grows with the lift up to this height
MAX_DRIFT = 0.2  # the episode fails when the block's xy moves this far from its start


class JacoPickEnv(JacoTaskEnv, utils.EzPickle):
    """
    ## Description
    One Kinova Jaco arm (``arm="right"``, the default, or ``"left"``) picks up the 4 x 12 x 12 cm block
    (0.216 kg) standing on the table in front of it and holds it in the air; the other arm is idle. The
    paper's (Lee et al., ICLR 2020) pick primitive, as its reference implementation defines it
    (``env/jaco/primitives/two_jaco_pick.py``).

    ## Action Space
    ``Box(-1, 1, (9,), float32)``: motor commands, times the gear (N m).

    | Num | Action                     | Gear (N m) | Actuator                 |
    | --- | -------------------------- | ---------- | ------------------------ |
    | 0-1 | joints 1, 2                | 15         | ``{arm}_joint_1``, ``_2`` |
    | 2-4 | joints 3, 4, 5             | 10         | ``{arm}_joint_3`` ... ``_5`` |
    | 5   | joint 6 (hand roll)        | 2          | ``{arm}_joint_6``        |
    | 6-8 | fingers 1-3 (close > 0)    | 10         | ``{arm}_finger_1`` ... ``_3`` |

    ## Observation Space
    ``Box(-inf, inf, (44,), float64)``, positions relative to the arm's base (world axes):

    | Num   | Observation                                         | Unit  |
    | ----- | --------------------------------------------------- | ----- |
    | 0-8   | joint positions: 6 arm joints, 3 fingers            | rad   |
    | 9-17  | joint velocities, clipped to +-30                   | rad/s |
    | 18-20 | hand position                                       | m     |
    | 21-24 | hand orientation (world quaternion w, x, y, z)      | -     |
    | 25-27 | hand linear velocity (world, clipped)               | m/s   |
    | 28-30 | hand angular velocity (world, clipped)              | rad/s |
    | 31-33 | block position                                      | m     |
    | 34-37 | block orientation (world quaternion)                | -     |
    | 38-43 | block free-joint velocity (linear world, angular local, clipped) | m/s, rad/s |

    ## Rewards
    With ``d`` the grip-centre-to-block distance and ``lift`` the block's height above 0.86 m. Potential
    terms, paid as their change ``Phi(s') - Phi(s)``:

    - ``reward_reach``: ``-100 d`` until ``d`` first drops below 0.04 m, then 0;
    - ``reward_pick``: ``500 min(lift, 0.2)`` while the block is in the hand (``d < 0.06``) and in the air
      (``lift >= 0.02``), else 0;
    - ``reward_orientation``: ``300 cos`` of the angle between the hand-to-grip-centre vector and -z;
    - ``reward_hold``: ``10 x`` the number of held steps (in the hand, ``lift > 0.12``; cumulative);
    - ``reward_in_hand``: ``in_hand_coef`` while the block is in the hand, else 0 (the reference's
      ``in_hand_reward``, shipped at 0);
    - ``reward_gripper``: ``-gripper_coef x`` the mean cosine of the angles at the block between the three pairs
      of finger bodies (the reference's ``gripper_reward``, shipped at 0): higher when the fingers surround it.

    Per-step terms, only while the block is in the hand and in the air: ``reward_stability_xy``
    (``-1000 x`` the block's xy move in the step) and ``reward_stability_rotation`` (``1000 (cos_up +
    cos_forward - 2)`` between its axes before and after the step). ``reward_success``: 100 once;
    ``reward_ctrl``: ``-1e-4 ||a||^2``.

    ## Starting State
    Both arms in the reference's posture (grip centre 0.11 m from the block) with uniform noise +-0.005 on
    joint positions and velocities; the block at (0.3, -+0.2, 0.86) plus a uniform draw in a 1.5 cm disk,
    yaw within +-3 degrees.

    ## Episode End
    Success (terminates, ``info["is_success"]``): held for 20 steps in all and in the hand and in the air
    now. Failure (terminates): the block's xy more than 0.2 m from its start, or the block below 0.8 m.
    Truncation: 100 steps (the registration's ``max_episode_steps``).

    ``info`` also holds ``grip_distance``, ``lift``, ``hold_steps`` and ``arm_contact``.

    :param arm: the driven arm, ``"right"`` or ``"left"``
    :param stability_xy_coef: weight of ``reward_stability_xy`` (the reference: 1000)
    :param stability_rotation_coef: weight of ``reward_stability_rotation`` (the reference: 1000)
    :param in_hand_coef: weight of ``reward_in_hand`` (the reference: 0)
    :param gripper_coef: weight of ``reward_gripper`` (the reference: 0)
    :param kwargs: ``frame_skip`` and the rendering arguments of :class:`~sb3_sbd.envs.jaco.task.JacoTaskEnv`
    """

    potential_terms = ("reward_reach", "reward_pick", "reward_orientation", "reward_hold", "reward_in_hand", "reward_gripper")
    step_terms = ("reward_stability_xy", "reward_stability_rotation")

    def __init__(
        self,
        arm: str = "right",
        stability_xy_coef: float = 1000.0,
        stability_rotation_coef: float = 1000.0,
        in_hand_coef: float = 0.0,
        gripper_coef: float = 0.0,
        **kwargs: Any,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            arm=arm,
            stability_xy_coef=stability_xy_coef,
            stability_rotation_coef=stability_rotation_coef,
            in_hand_coef=in_hand_coef,
            gripper_coef=gripper_coef,
            **kwargs,
        )
        self.arm = check_arm(arm)
        self._xy_coef = check_real(stability_xy_coef, "stability_xy_coef", "JacoPickEnv: ", minimum=0.0)
        self._rotation_coef = check_real(stability_rotation_coef, "stability_rotation_coef", "JacoPickEnv: ", minimum=0.0)
        self._in_hand_coef = check_real(in_hand_coef, "in_hand_coef", "JacoPickEnv: ")
        self._gripper_coef = check_real(gripper_coef, "gripper_coef", "JacoPickEnv: ")
        super().__init__(
            arms=[arm],
            objects={"block": (*scene.OBJECT_XY[arm], scene.OBJECT_Z)},
            observed={arm: Observed("block")},
            contacts=None,
            success_reward=100.0,
            ctrl_cost_weight=1e-4,
            object_radius=0.015,
            object_yaw=0.05236,
            **kwargs,
        )
        m, d = self.model, self.data
        self._grip = grip_position(self, arm)
        self._hand = d.xpos[m.body(f"{arm}_hand").id]
        self._block = d.xpos[m.body("block").id]
        self._block_rot = d.xmat[m.body("block").id]
        self._fingers = [d.xpos[m.body(f"{arm}_finger_{k}").id] for k in (1, 2, 3)]
        self._start_xy = (0.0, 0.0)
        self._last_xy = (0.0, 0.0)
        self._last_rot = self._block_rot.copy()
        self._reached = self._in_hand = self._in_air = False
        self._hold_steps = 0
        self.grip_distance = self._lift = 0.0
        self._stability = (0.0, 0.0)

    def _start_task(self) -> None:
        block = self._block
        self._start_xy = self._last_xy = (float(block[0]), float(block[1]))
        self._last_rot[:] = self._block_rot
        self._hold_steps = 0
        self._stability = (0.0, 0.0)
        self._reached = False
        self._measure()

    def _measure(self) -> None:
        """The in-hand and in-air tests of the current state, and the reach latch."""
        self.grip_distance = math.dist(self._grip, self._block)
        self._lift = float(self._block[2]) - scene.OBJECT_Z
        self._in_hand = self.grip_distance < IN_HAND
        self._in_air = self._lift >= IN_AIR
        self._reached = self._reached or self.grip_distance < REACHED

    def _update_task(self) -> None:
        self._measure()
        if self._in_hand and self._in_air and self._lift > HOLD_HEIGHT:
            self._hold_steps += 1
        # The block's move in this step, measured whether or not it is paid (the reference's order).
        xy = (float(self._block[0]), float(self._block[1]))
        moved = math.dist(xy, self._last_xy)
        # cos between the block's up axes plus cos between its forward axes, before and after the step: the
        # rows 3 and 2 of the rotation matrices (the reference's up/forward vectors of a quaternion)
        turned = float(self._block_rot[3:9] @ self._last_rot[3:9]) - 2.0
        self._last_xy = xy
        self._last_rot[:] = self._block_rot
        gated = self._in_hand and self._in_air
        self._stability = (-self._xy_coef * moved, self._rotation_coef * turned) if gated else (0.0, 0.0)

    def _potentials(self) -> dict[str, float]:
        grip, hand = self._grip, self._hand
        down = float(hand[2] - grip[2]) / math.dist(grip, hand)  # cos(grip - hand, -z)
        return {
            "reward_reach": 0.0 if self._reached else -100.0 * self.grip_distance,
            "reward_pick": 500.0 * min(self._lift, PICK_CAP) if self._in_hand and self._in_air else 0.0,
            "reward_orientation": 300.0 * down,
            "reward_hold": 10.0 * self._hold_steps,
            "reward_in_hand": self._in_hand_coef if self._in_hand else 0.0,
            "reward_gripper": -self._gripper_coef * self._finger_spread() if self._gripper_coef else 0.0,
        }

    def _finger_spread(self) -> float:
        """Mean cosine of the angles at the block between finger pairs (1, 2), (2, 3), (3, 1)."""
        rays = [finger - self._block for finger in self._fingers]
        units = [ray / max(float(np.linalg.norm(ray)), 1e-9) for ray in rays]
        return float(np.mean([np.clip(units[i] @ units[(i + 1) % 3], -1.0, 1.0) for i in range(3)]))

    def _step_rewards(self) -> dict[str, float]:
        return {"reward_stability_xy": self._stability[0], "reward_stability_rotation": self._stability[1]}

    def _is_success(self) -> bool:
        return self._in_hand and self._in_air and self._hold_steps >= 20

    def _is_failure(self) -> bool:
        block = self._block
        return math.dist((block[0], block[1]), self._start_xy) > MAX_DRIFT or block[2] < scene.TABLE_TOP_Z

    def _diagnostics(self) -> dict[str, Any]:
        return {
            "arm_contact": self.arm_contact(),
            "grip_distance": self.grip_distance,
            "lift": self._lift,
            "hold_steps": self._hold_steps,
        }
