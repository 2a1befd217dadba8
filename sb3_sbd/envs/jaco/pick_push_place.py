"""JacoPickPushPlace-v0: the right arm picks the block, the left arm pushes the tray under it, the block goes in
(the reference's two_jaco_ppp)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.push import DESTINATION
from sb3_sbd.envs.jaco.task import JacoTaskEnv, Observed, grip_position

STAGE_STEPS = 25  # the reference's reach, pick and place durations
PICK_HEIGHT = 0.12
ON_TABLE = 0.003  # the tray counts as on the table within this height of its start


def mean_finger_cosine(block: np.ndarray, fingers: list[np.ndarray]) -> float:
    """The mean cosine of the angles at the block between the pairs of fingers (1, 2), (2, 3), (3, 1)."""
    rays = [(f - block) / np.linalg.norm(f - block) for f in fingers]
    return float(np.mean([np.clip(rays[i] @ rays[(i + 1) % 3], -1.0, 1.0) for i in range(3)]))


class JacoPickPushPlaceEnv(JacoTaskEnv, utils.EzPickle):
    """
    ## Description
    Both Jaco arms: the right arm picks up the 4 x 12 x 12 cm block in front of it, the left arm pushes the
    tray under it, and the block is put into the tray (the paper's Jaco Pick-Push-Place, as its reference
    implementation ``env/jaco/composite/two_jaco_ppp.py`` defines it).

    ## Spaces
    Observation ``Box(-inf, inf, (88,), float64)``: agent "right" (0-43: right arm, hand, block) then agent
    "left" (44-87: left arm, hand, tray), each laid out as the primitives' observations; action
    ``Box(-1, 1, (18,), float32)``: right arm 0-8, left arm 9-17. See :attr:`agents`.

    ## Rewards
    One potential term, paid as its change: ``reward_staged = min(reach + gripper + pick + place, push)``,
    whose parts follow a clock of 25-step stages (``t`` = steps taken; ``info`` holds each part's level):

    - reach ``-10 | d(right grip, block start) - max(0, 1 - t / 25) d0 |`` (``d0``: that distance at the start);
    - gripper ``-100 x`` the mean cosine between the rays from the block to pairs of right fingers, frozen after
      step 50;
    - pick ``-10 |z - (z0 + 0.12 p)|`` with ``p = clip((t - 25) / 50, 0, 1)``, frozen once ``p`` reaches 1;
    - place ``-10`` from step 75 on (the reference's state-dependent place branch is unreachable);
    - push ``-30 d_xy(tray, target)``, the target moving from the tray's start to the block's current xy with
      ``clip((t - 25) / 75, 0, 1)``.

    ``reward_success``: 50 once; no control cost (the reference's weight is 0).

    ## Starting State
    Both arms in the reference's posture with uniform noise +-0.005 on joint positions and velocities; the
    block at (0.3, -0.2, 0.86), the tray at (0.3, 0.2, 0.86).

    ## Episode End
    Success (terminates): the tray on the table (within 3 mm of its start height) and the block touching the
    tray's inside floor. No other termination; truncation: 150 steps.

    ``info`` also holds ``stage_reach``, ``stage_gripper``, ``stage_pick``, ``stage_place``, ``stage_push`` and
    ``arm_contact``.

    :param kwargs: ``frame_skip`` and the rendering arguments of :class:`~sb3_sbd.envs.jaco.task.JacoTaskEnv`
    """

    potential_terms = ("reward_staged",)

    def __init__(self, **kwargs: Any) -> None:
        utils.EzPickle.__init__(self, **kwargs)
        super().__init__(
            arms=["right", "left"],
            objects={
                "block": (*scene.OBJECT_XY["right"], scene.OBJECT_Z),
                "container": (*scene.OBJECT_XY["left"], scene.OBJECT_Z),
            },
            observed={"right": Observed("block"), "left": Observed("container")},
            contacts={"block_in_container": ("geom", "block", "geom", "container_inside")},
            success_reward=50.0,
            ctrl_cost_weight=0.0,
            object_radius=0.0,
            object_yaw=0.0,
            **kwargs,
        )
        #: where the push primitive takes the tray (the reward's push target follows the block instead)
        self.destination = np.array(DESTINATION)
        d, m = self.data, self.model
        self._grip = grip_position(self, "right")
        self._fingers = [d.xpos[m.body(f"right_finger_{i}").id] for i in (1, 2, 3)]
        self._block = d.xpos[m.body("block").id]
        self._tray = d.xpos[m.body("container").id]
        self._block_start = np.zeros(3)
        self._tray_start = np.zeros(3)
        self._reach_start = 0.0
        self._gripper = self._pick = 0.0

    def _start_task(self) -> None:
        self._block_start = self._block.copy()
        self._tray_start = self._tray.copy()
        self._reach_start = math.dist(self._grip, self._block_start)
        self._update_task()

    def _pick_progress(self) -> float:
        return min(1.0, max(0.0, (self.elapsed_steps - STAGE_STEPS) / (2 * STAGE_STEPS)))

    def _update_task(self) -> None:
        # the gripper and pick levels are frozen when their stages end (the reference's memoised values)
        if self.elapsed_steps <= 2 * STAGE_STEPS:
            self._gripper = -100.0 * mean_finger_cosine(self._block, self._fingers)
        progress = self._pick_progress()
        if progress < 1.0:
            height = self._block_start[2] + PICK_HEIGHT * progress
            self._pick = -10.0 * abs(float(self._block[2]) - height)

    def stages(self) -> dict[str, float]:
        """The levels of the staged reward's parts in the current state."""
        t = self.elapsed_steps
        reach_target = max(0.0, 1.0 - t / STAGE_STEPS) * self._reach_start
        push_progress = min(1.0, max(0.0, (t - STAGE_STEPS) / (3 * STAGE_STEPS)))
        tray_target = self._block[:2] * push_progress + self._tray_start[:2] * (1.0 - push_progress)
        return {
            "stage_reach": -10.0 * abs(math.dist(self._grip, self._block_start) - reach_target),
            "stage_gripper": self._gripper,
            "stage_pick": self._pick,
            "stage_place": -10.0 if self._pick_progress() >= 1.0 else 0.0,
            "stage_push": -30.0 * math.dist(self._tray[:2], tray_target),
        }

    def _potentials(self) -> dict[str, float]:
        s = self.stages()
        arm = s["stage_reach"] + s["stage_gripper"] + s["stage_pick"] + s["stage_place"]
        return {"reward_staged": min(arm, s["stage_push"])}

    def _is_success(self) -> bool:
        on_table = abs(float(self._tray[2]) - self._tray_start[2]) < ON_TABLE
        return on_table and self.contacts("block_in_container") > 0

    def _diagnostics(self) -> dict[str, Any]:
        return {"arm_contact": self.arm_contact(), **self.stages()}
