"""JacoBarMoving-v0: two arms pick up a long bar together, carry it towards themselves and put it down."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.base import JacoEnv

LIFT_HEIGHT = 0.07  # the appendix's "0.7" is a typo for 7 cm
MOVE_DISTANCE = 0.15


class JacoBarMovingEnv(JacoEnv):
    """
    ## Description
    Both Jaco arms pick up a 0.5 m bar lying across the table in front of them (each arm grasps it
    0.2 m from its centre), lift it 7 cm, carry it 0.15 m towards the arms and put it back on the table
    at the target (appendix A of Lee et al., ICLR 2020).

    ## Spaces
    Observation ``Box(-inf, inf, (88,), float64)``: agent "right" (0-43) then "left" (44-87), each laid
    out as JacoPick's observation with the bar's grasp point on that arm's side (``bar_right`` /
    ``bar_left``) as the object, so it sits where JacoPick's block does. Action ``Box(-1, 1, (18,),
    float32)``: right arm 0-8, left arm 9-17. See :attr:`agents`.

    ## Rewards
    Staged, as potential differences ``r = Phi(s') - Phi(s)`` with the paper's coefficients:
    ``reward_reach`` (10, both grips to their grasp points), ``reward_pick`` (30, lift up to 7 cm),
    ``reward_move`` (100, xy progress to the target, counted once lifted), ``reward_place`` (100,
    lowering onto the table, counted once within 0.04 m of the target in xy), ``reward_success``
    (100, once) and ``reward_ctrl``.

    ## Episode end
    Success: the bar has been lifted 7 cm, and is back on the table within 0.04 m of the target in xy
    and height. Terminated: the bar off the table. Truncated after 100 steps.

    :param kwargs: see :class:`~sb3_sbd.envs.jaco.base.JacoEnv`
    """

    def __init__(self, **kwargs: Any) -> None:
        right = scene.object_start("bar", "right")
        start = (right[0], right[1] + scene.BAR_GRASP_OFFSET, right[2])
        # Towards the arms: the arm bases are at smaller x than the objects.
        self.target = np.array([start[0] - MOVE_DISTANCE, start[1], start[2]])
        super().__init__(
            objects={"bar": start},
            agents=[("right", "bar_right"), ("left", "bar_left")],
            pickle_kwargs=kwargs,
            **kwargs,
        )
        self._grips = [self.data.site_xpos[self.model.site(f"{arm}_grip").id] for arm in scene.ARMS]
        self._handles = [self.data.site_xpos[self.model.site(f"bar_{arm}").id] for arm in scene.ARMS]
        self._bar = self.data.xpos[self.model.body("bar").id]
        self._lifted = False
        self._succeeded = False

    def _potentials(self) -> dict[str, float]:
        lift = float(self._bar[2]) - scene.REST_HEIGHT["bar"]
        self._lifted = self._lifted or lift >= LIFT_HEIGHT
        dist_xy = math.dist(self._bar[:2], self.target[:2])
        near = self._lifted and dist_xy < 0.04
        return {
            "reward_reach": -10.0 * sum(math.dist(g, h) for g, h in zip(self._grips, self._handles, strict=True)),
            "reward_pick": 30.0 * min(max(lift, 0.0), LIFT_HEIGHT) / LIFT_HEIGHT,
            "reward_move": -100.0 * dist_xy if self._lifted else -100.0 * MOVE_DISTANCE,
            "reward_place": -100.0 * abs(lift) if near else -100.0 * LIFT_HEIGHT,
        }

    def _reset_task(self) -> None:
        self._lifted = False
        self._succeeded = False

    def is_success(self) -> bool:
        """Lifted once, and now within 0.04 m of the target in xy and in height."""
        close_xy = math.dist(self._bar[:2], self.target[:2]) < 0.04
        return self._lifted and close_xy and abs(float(self._bar[2]) - self.target[2]) < 0.04

    def _evaluate(self) -> tuple[dict[str, float], bool, bool]:
        success = self.is_success()
        terms = {"reward_success": 100.0 * (success and not self._succeeded)}
        self._succeeded = self._succeeded or success
        return terms, scene.off_table(self._bar), success
