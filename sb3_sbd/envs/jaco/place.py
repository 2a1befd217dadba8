"""
JacoPlaceCenter-v0 and JacoPlaceTowardsArm-v0: one arm, holding the block, puts it down at a destination
(the reference's two_jaco_place, destination at the centre or towards the arm).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.place_starts import HELD_HEIGHT, load_start_states, start_state_path, to_left_arm
from sb3_sbd.envs.jaco.task import JacoTaskEnv, Observed, check_arm, grip_position

IN_HAND = 0.08  # the block counts as held while within this distance of the grip centre
MOVE_DONE_XY = 0.06  # the move stage ends once the block is this close to the destination (xy) ...
SUCCESS_XY = 0.04
SUCCESS_Z = 0.03


class JacoPlaceEnv(JacoTaskEnv, utils.EzPickle):
    """
    ## Description
    One Kinova Jaco arm (``arm="right"``, the default, or ``"left"``) starts holding the 4 x 12 x 12 cm
    block above 0.94 m and must put it down on the table at the destination without letting go
    (``env/jaco/primitives/two_jaco_place.py`` of the paper's reference implementation). Spaces as
    :class:`~sb3_sbd.envs.jaco.pick.JacoPickEnv`: observation 44, action 9.

    ## Rewards
    With ``d_xy`` the block's horizontal distance to the destination, ``z`` its height, ``z0`` its height at
    the start. Potential terms, paid as their change:

    - ``reward_xy``: ``-500 d_xy``;
    - ``reward_z``: in the move stage ``-500 max(0, z0 - z)`` (no descending), in the place stage
      ``-500 |z - 0.86|``; the move stage ends once ``d_xy < 0.06`` with ``z > 0.94``;
    - ``reward_grasp``: ``-100 x`` the number of fingers that touched the block at the start and no longer do.

    Per step: ``reward_move_done`` (+50 on the step the move stage ends), ``reward_success`` (500 once),
    ``reward_ctrl`` (``-1e-4 ||a||^2``).

    ## Starting State
    A held state drawn from ``start_states`` (default: the shipped file of scripted successful picks, see
    :mod:`sb3_sbd.envs.jaco.place_starts`; for the left arm the same states moved to it), joint velocities
    uniform in +-0.005.

    ## Episode End
    Success (terminates): in the place stage, the block within 0.04 m (xy) and 0.03 m (height) of the
    destination and still within 0.08 m of the grip centre. Failure (terminates): the block more than 0.08
    m from the grip centre, or below 0.8 m. Truncation: 100 steps.

    ``info`` also holds ``stage`` (``"move"`` or ``"place"``), ``goal_distance`` (xy) and ``arm_contact``.

    :param arm: the driven arm, ``"right"`` or ``"left"``
    :param start_states: an ``.npz`` file of right-arm held states, or the name of a shipped one
        (``"place_starts_jaco2.npz"``; default: ``place_starts.npz``, scripted picks)
    :param kwargs: ``frame_skip`` and the rendering arguments of :class:`~sb3_sbd.envs.jaco.task.JacoTaskEnv`
    """

    potential_terms = ("reward_xy", "reward_z", "reward_grasp")
    step_terms = ("reward_move_done",)
    #: the destination of each arm (the reference's ``dest_pos``)
    destinations: dict[str, tuple[float, float, float]] = {}

    def __init__(self, arm: str = "right", start_states: str | Path | None = None, **kwargs: Any) -> None:
        utils.EzPickle.__init__(self, arm=arm, start_states=start_states, **kwargs)
        self.arm = check_arm(arm)
        self.goal = np.array(self.destinations[arm])
        super().__init__(
            arms=[arm],
            objects={"block": (*scene.OBJECT_XY[arm], scene.OBJECT_Z)},
            observed={arm: Observed("block")},
            contacts=scene.finger_contacts(arm, "block"),
            success_reward=500.0,
            ctrl_cost_weight=1e-4,
            object_radius=0.0,
            object_yaw=0.0,
            **kwargs,
        )
        states = load_start_states(start_state_path(start_states), self.model)
        self._start_states = to_left_arm(states, self.model) if arm == "left" else states
        self._grip = grip_position(self, arm)
        self._block = self.data.xpos[self.model.body("block").id]
        self._start_z = 0.0
        self._start_grasp = 0
        self._move_done = False
        self._just_moved = False

    def _sample_start(self) -> tuple[np.ndarray, np.ndarray]:
        qpos = self._start_states[self.np_random.integers(len(self._start_states))].copy()
        return qpos, self._velocity_noise()

    def _grasp_count(self) -> int:
        return sum(self.contacts(f"finger_{i}") > 0 for i in (1, 2, 3))

    def _start_task(self) -> None:
        self._start_z = float(self._block[2])
        self._start_grasp = self._grasp_count()
        self._move_done = self._just_moved = False

    def _update_task(self) -> None:
        block = self._block
        self._just_moved = not self._move_done and self.goal_distance() < MOVE_DONE_XY and float(block[2]) > HELD_HEIGHT
        self._move_done = self._move_done or self._just_moved

    def goal_distance(self) -> float:
        """The block's horizontal distance to the destination."""
        return math.dist((self._block[0], self._block[1]), (self.goal[0], self.goal[1]))

    def _potentials(self) -> dict[str, float]:
        z = float(self._block[2])
        height = abs(z - self.goal[2]) if self._move_done else max(0.0, self._start_z - z)
        return {
            "reward_xy": -500.0 * self.goal_distance(),
            "reward_z": -500.0 * height,
            "reward_grasp": -100.0 * max(0, self._start_grasp - self._grasp_count()),
        }

    def _step_rewards(self) -> dict[str, float]:
        return {"reward_move_done": 50.0 if self._just_moved else 0.0}

    def _in_hand(self) -> bool:
        return math.dist(self._block, self._grip) < IN_HAND

    def _is_success(self) -> bool:
        near = self.goal_distance() < SUCCESS_XY and abs(float(self._block[2]) - self.goal[2]) < SUCCESS_Z
        return self._move_done and near and self._in_hand()

    def _is_failure(self) -> bool:
        return not self._in_hand() or self._block[2] < scene.TABLE_TOP_Z

    def _diagnostics(self) -> dict[str, Any]:
        stage = "place" if self._move_done else "move"
        return {"arm_contact": self.arm_contact(), "stage": stage, "goal_distance": self.goal_distance()}


class JacoPlaceCenterEnv(JacoPlaceEnv):
    __doc__ = (JacoPlaceEnv.__doc__ or "") + "\n    Destination: (0.3, -0.02, 0.86) for either arm (the reference's centre).\n"
    destinations = {"right": (0.3, -0.02, scene.OBJECT_Z), "left": (0.3, -0.02, scene.OBJECT_Z)}


class JacoPlaceTowardsArmEnv(JacoPlaceEnv):
    __doc__ = (JacoPlaceEnv.__doc__ or "") + "\n    Destination: (0.05, -+0.2, 0.86), 0.25 m from the start towards the arm.\n"
    destinations = {"right": (0.05, -0.2, scene.OBJECT_Z), "left": (0.05, 0.2, scene.OBJECT_Z)}
