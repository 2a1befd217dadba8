"""JacoPickPushPlace-v0: the right arm picks the block, the left arm pushes the container to the centre,
the right arm places the block in it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.base import JacoEnv
from sb3_sbd.envs.jaco.push import PUSH_OFFSET_XY, upright

_FINGERS = {f"finger_{i}": ("subtree", f"right_hand_b_finger_{i}", "geom", "block") for i in (1, 2, 3)}


class JacoPickPushPlaceEnv(JacoEnv):
    """
    ## Description
    Both Jaco arms: the right arm picks up the block in front of it, the left arm pushes the container
    from its side to the centre (0.3, -0.03), and the right arm puts the block into the container
    (appendix A of Lee et al., ICLR 2020).

    ## Spaces
    Observation ``Box(-inf, inf, (88,), float64)``: agent "right" (0-43: right arm, hand, block) then
    agent "left" (44-87: left arm, hand, container), each laid out as JacoPick's observation; action
    ``Box(-1, 1, (18,), float32)``: right arm 0-8, left arm 9-17. See :attr:`agents`.

    ## Rewards
    Staged, as differences of a potential between consecutive steps (``r = Phi(s') - Phi(s)``), one
    term per stage with the paper's coefficients: ``reward_reach`` (10, right grip to block),
    ``reward_contact`` (10, at least two right fingers on the block), ``reward_pick`` (10, block lift,
    up to 0.1 m), ``reward_push`` (10, container to the centre), ``reward_place`` (10, block over the
    container, counted once the block has been lifted), ``reward_success`` (50, once) and
    ``reward_ctrl`` (``-1e-4 ||a||^2``).

    ## Episode end
    Success: the block touches the container's inner floor and the container stands upright on the
    table. Terminated: an object off the table or the container tipped over. Truncated after 150 steps.

    :param kwargs: see :class:`~sb3_sbd.envs.jaco.base.JacoEnv`
    """

    def __init__(self, **kwargs: Any) -> None:
        container = scene.object_start("container", "left")
        self.destination = np.array([container[0] + PUSH_OFFSET_XY[0], container[1] + PUSH_OFFSET_XY[1], container[2]])
        super().__init__(
            objects={"block": scene.object_start("block", "right"), "container": container},
            agents=[("right", "block"), ("left", "container")],
            contacts={**_FINGERS, "block_in_container": ("geom", "block", "geom", "container_floor")},
            pickle_kwargs=kwargs,
            **kwargs,
        )
        self._grip = self.data.site_xpos[self.model.site("right_grip").id]
        self._block = self.data.xpos[self.model.body("block").id]
        self._container = self.data.xpos[self.model.body("container").id]
        self._container_quat = self.data.xquat[self.model.body("container").id]
        self._lifted = False
        self._succeeded = False

    def _potentials(self) -> dict[str, float]:
        lift = float(self._block[2]) - scene.REST_HEIGHT["block"]
        self._lifted = self._lifted or lift > 0.05
        held = sum(self.contacts(name) > 0 for name in _FINGERS) >= 2
        return {
            "reward_reach": -10.0 * math.dist(self._grip, self._block),
            "reward_contact": 10.0 * held,
            "reward_pick": 10.0 * min(max(lift, 0.0), 0.1) / 0.1,
            "reward_push": -10.0 * math.dist(self._container[:2], self.destination[:2]),
            "reward_place": -10.0 * math.dist(self._block[:2], self._container[:2]) if self._lifted else 0.0,
        }

    def _reset_task(self) -> None:
        self._lifted = False
        self._succeeded = False

    def is_success(self) -> bool:
        """The block touches the container's floor and the container stands upright on the table."""
        on_table = abs(float(self._container[2]) - scene.REST_HEIGHT["container"]) < 0.01
        return self.contacts("block_in_container") > 0 and on_table and upright(self._container_quat)

    def _evaluate(self) -> tuple[dict[str, float], bool, bool]:
        success = self.is_success()
        terms = {"reward_success": 50.0 * (success and not self._succeeded)}
        self._succeeded = self._succeeded or success
        failed = scene.off_table(self._block) or scene.off_table(self._container) or not upright(self._container_quat)
        return terms, failed, success
