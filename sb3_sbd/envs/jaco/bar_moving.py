"""JacoBarMoving-v0: two arms pick up a long bar together, carry it towards themselves and put it down (the
reference's two_jaco_pmp)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.task import JacoTaskEnv, Observed, grip_position

LIFT = 0.07  # the pick stage's target lift of both bar ends
PICKED = 0.02  # the pick stage ends once both ends are within this of the target lift (or above)
#: the move: 0.15 m at 3.14 rad, i.e. towards the arms (the reference's ``move_dist`` and ``move_angle``)
MOVE = (0.15 * math.cos(3.14), 0.15 * math.sin(3.14))
ARRIVED = 0.04  # success: both ends this close (xy) to their targets ...
DOWN = 0.02  # ... and the bar less than this above its start height


class JacoBarMovingEnv(JacoTaskEnv, utils.EzPickle):
    """
    ## Description
    Both Jaco arms pick up a 4 x 51 x 12 cm bar (0.432 kg) lying across the table in front of them, each by
    the end piece on its side, lift it 7 cm, carry it 0.15 m towards the arms and put it down (the paper's
    Jaco Bar-Moving, as its reference implementation ``env/jaco/composite/two_jaco_pmp.py`` defines it).

    ## Spaces
    Observation ``Box(-inf, inf, (88,), float64)``: agent "right" (0-43) then "left" (44-87), each laid out as
    JacoPick's observation with the bar's end piece on that arm's side (``bar_right`` / ``bar_left``, 0.195 m
    from the centre) as the object position and the bar's orientation and velocity; so each arm sees its end
    where JacoPick's block would be. Action ``Box(-1, 1, (18,), float32)``: right arm 0-8, left arm 9-17.

    ## Rewards
    Potential terms, paid as their change, with ``h`` the end pieces' heights and ``h0`` the bar's start
    height: ``reward_reach`` (``-10 max`` over the arms of ``d(grip, its end)``); ``reward_pick`` (``-30 max
    |h - (h0 + 0.07)|`` until both ends are within 0.02 of that height or above it, then frozen);
    ``reward_move`` (-50 until then, then ``-100 max d_xy(end, its target)``, the targets 0.15 m towards the
    arms); ``reward_place`` (-50 until then, then ``-100 max |h - h0|``). ``reward_success``: 100 once;
    ``reward_ctrl``: ``-1e-4 ||a||^2``.

    ## Starting State
    Both arms in the reference's posture with uniform noise +-0.005 on joint positions and velocities; the bar
    centred at (0.3, 0, 0.86) plus a uniform draw in a 5 mm disk.

    ## Episode End
    Success (terminates): after the pick stage, both ends within 0.04 m (xy) of their targets and the bar less
    than 0.02 m above its start height. No other termination; truncation: 100 steps. The test has no orientation
    term (nor has the reference's), so a bar lifted, carried and dropped at the targets passes it; ``max_rotation``
    adds one.

    ``info`` also holds ``picked``, ``arm_contact`` and ``bar_rotation``, the angle (radians) between the bar's
    orientation and its start orientation.

    :param max_rotation: when given, success also needs ``bar_rotation`` below it (radians; e.g. ``math.radians(30)``
        tells a bar put down from one dropped on its side); None (default): the reference's test
    :param kwargs: ``frame_skip`` and the rendering arguments of :class:`~sb3_sbd.envs.jaco.task.JacoTaskEnv`
    """

    potential_terms = ("reward_reach", "reward_pick", "reward_move", "reward_place")

    def __init__(self, max_rotation: float | None = None, **kwargs: Any) -> None:
        if max_rotation is not None and not 0.0 < max_rotation <= math.pi:
            raise ValueError(f"max_rotation must be in (0, pi] radians (or None), got {max_rotation}")
        utils.EzPickle.__init__(self, max_rotation=max_rotation, **kwargs)
        super().__init__(
            arms=["right", "left"],
            objects={"bar": (*scene.BAR_XY, scene.OBJECT_Z)},
            observed={"right": Observed("bar", "bar_right"), "left": Observed("bar", "bar_left")},
            contacts=None,
            success_reward=100.0,
            ctrl_cost_weight=1e-4,
            object_radius=0.005,
            object_yaw=0.0,
            **kwargs,
        )
        d, m = self.data, self.model
        self._grips = [grip_position(self, arm) for arm in scene.ARMS]
        self._ends = [d.geom_xpos[m.geom(f"bar_{arm}").id] for arm in scene.ARMS]
        self._bar = d.xpos[m.body("bar").id]
        self._bar_quat = d.xquat[m.body("bar").id]
        self._start_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.max_rotation = max_rotation
        self._start_height = 0.0
        #: where each end piece goes (xy), and where the bar's centre goes (x, y, start height)
        self.targets = [np.zeros(2), np.zeros(2)]
        self.target = np.zeros(3)
        self._picked = self._placed = False
        self._pick = 0.0

    def _start_task(self) -> None:
        self._start_height = float(self._bar[2])
        self._start_quat = self._bar_quat.copy()
        self.targets = [end[:2] + np.array(MOVE) for end in self._ends]
        self.target = np.array([self._bar[0] + MOVE[0], self._bar[1] + MOVE[1], self._start_height])
        self._picked = self._placed = False
        self._update_task()

    def _update_task(self) -> None:
        lift = self._start_height + LIFT
        if not self._picked:
            self._pick = -30.0 * max(abs(float(end[2]) - lift) for end in self._ends)
            self._picked = all(float(end[2]) - lift > -PICKED for end in self._ends)
        if self._picked and not self._placed:
            arrived = all(math.dist(end[:2], target) < ARRIVED for end, target in zip(self._ends, self.targets, strict=True))
            self._placed = arrived and float(self._bar[2]) - self._start_height < DOWN
            if self._placed and self.max_rotation is not None:
                self._placed = self.bar_rotation() < self.max_rotation

    def _potentials(self) -> dict[str, float]:
        if self._picked:
            move = -100.0 * max(math.dist(end[:2], target) for end, target in zip(self._ends, self.targets, strict=True))
            place = -100.0 * max(abs(float(end[2]) - self._start_height) for end in self._ends)
        else:
            move = place = -50.0
        return {
            "reward_reach": -10.0 * max(math.dist(grip, end) for grip, end in zip(self._grips, self._ends, strict=True)),
            "reward_pick": self._pick,
            "reward_move": move,
            "reward_place": place,
        }

    def _is_success(self) -> bool:
        return self._placed

    def bar_rotation(self) -> float:
        """The angle (radians) of the rotation from the bar's start orientation to its orientation now."""
        cos_half = min(1.0, abs(float(np.dot(self._start_quat, self._bar_quat))))
        return 2.0 * math.acos(cos_half)

    def _diagnostics(self) -> dict[str, Any]:
        return {"arm_contact": self.arm_contact(), "picked": self._picked, "bar_rotation": self.bar_rotation()}
