"""AntMove: the move primitives, one ant walking in a fixed direction past or through a block."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.ant.base import AntSceneEnv

#: world direction of each primitive (unit vector in the floor plane)
DIRECTIONS: dict[str, tuple[float, float]] = {"right": (1.0, 0.0), "left": (-1.0, 0.0), "up": (0.0, 1.0), "down": (0.0, -1.0)}
#: reward per metre the torso moves along the direction
FORWARD_WEIGHT = 50.0
#: reward per metre the block moves along the direction
BLOCK_WEIGHT = 20.0

DEFAULT_CAMERA_CONFIG = {"lookat": np.array([0.0, 0.0, 0.5]), "distance": 22.0, "azimuth": 90.0, "elevation": -60.0}


class AntMoveEnv(AntSceneEnv, utils.EzPickle):
    """
    One ant of gymnasium's Ant body learns to walk in one world direction (a move primitive of the paper's
    Ant Push task). A block the size of one half of AntPush's box (1.6 x 4.0 x 1.6 m) lies at the origin with a
    random heading; the ant starts behind it, so walking in the direction often means pushing the block, which
    is rewarded so that the ant does not learn to walk around it.

    **Action space** ``Box(-1, 1, (8,), float32)``: torques on the eight hinges, in gymnasium's Ant order (gear 150).

    ===  ========================  =================
    Num  Action                    Joint
    ===  ========================  =================
    0    torso / back right hip    ``hip_4``
    1    back right knee           ``ankle_4``
    2    torso / front left hip    ``hip_1``
    3    front left knee           ``ankle_1``
    4    torso / front right hip   ``hip_2``
    5    front right knee          ``ankle_2``
    6    torso / back left hip     ``hip_3``
    7    back left knee            ``ankle_3``
    ===  ========================  =================

    **Observation space** ``Box(-inf, inf, (47,), float64)``: the ant's 41 features, then the block's 6.

    =======  =========================================================================
    Num      Observation
    =======  =========================================================================
    0        torso height (m)
    1-4      torso orientation quaternion (w, x, y, z)
    5-12     hinge angles: hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3, hip_4, ankle_4 (rad)
    13-15    torso linear velocity (world frame, m/s)
    16-18    torso angular velocity (torso frame, rad/s)
    19-26    hinge velocities, in the order of 5-12 (rad/s)
    27-40    accelerations of the 14 velocities 13-26
    41-43    block centre minus torso centre (world frame, m)
    44-46    block forward (x) axis (world frame)
    =======  =========================================================================

    ``agents`` holds one :class:`~sb3_sbd.envs.agents.AgentLayout` named ``"ant"`` covering all of it; the same 47
    features, in the same order, are what each ant of ``AntPush-v0`` observes of itself and its half of the box.

    **Rewards** (each term in ``info``; they sum to the reward): ``reward_forward`` = 50 x torso displacement
    along the direction, ``reward_block`` = 20 x block displacement along the direction, ``reward_upright`` =
    0.5 x cos(torso up, world z), ``reward_height`` = -0.5 x |0.6 - torso height|, ``reward_ctrl`` =
    -``ctrl_cost_weight`` x ||a||^2.

    **Start**: the block at the origin with a uniform random heading; the ant standing in gymnasium's
    ``init_qpos`` pose, facing +x, ``start_distance`` behind the block along the direction and up to
    ``lateral_range`` to either side, hinge angles and velocities perturbed by ``reset_noise_scale``.

    **Episode end**: terminated when the torso height leaves ``healthy_z_range`` (a fall); truncated after 200
    steps by the registration's time limit, or when the physics diverges (``info["physics_unstable"]``).
    ``info["is_success"]``: the torso has moved at least ``success_distance`` along the direction since the
    start and the ant has not fallen.

    :param direction: ``"right"`` (+x), ``"left"`` (-x), ``"up"`` (+y) or ``"down"`` (-y)
    :param start_distance: range of the ant's start distance behind the block centre (m)
    :param lateral_range: largest sideways offset of the ant's start (m)
    :param success_distance: displacement along the direction that counts as success (m)
    :param ctrl_cost_weight: weight of the control penalty
    :param healthy_z_range: torso heights outside this range are a fall (gymnasium's Ant default)
    :param reset_noise_scale: scale of the start-state noise
    :param kwargs: rendering arguments of gymnasium's ``MujocoEnv`` (``render_mode``, ``width``, ``height`` ...)
    """

    reward_terms = ("reward_forward", "reward_block", "reward_upright", "reward_height", "reward_ctrl")

    def __init__(
        self,
        direction: str = "right",
        start_distance: tuple[float, float] = (3.5, 5.5),
        lateral_range: float = 5.0,
        success_distance: float = 2.0,
        ctrl_cost_weight: float = 0.01,
        healthy_z_range: tuple[float, float] = (0.2, 1.0),
        reset_noise_scale: float = 0.1,
        default_camera_config: dict[str, Any] = DEFAULT_CAMERA_CONFIG,
        **kwargs: Any,
    ) -> None:
        if direction not in DIRECTIONS:
            raise ValueError(f"Unknown AntMove direction {direction!r}: expected one of {sorted(DIRECTIONS)}")
        utils.EzPickle.__init__(
            self,
            direction,
            start_distance,
            lateral_range,
            success_distance,
            ctrl_cost_weight,
            healthy_z_range,
            reset_noise_scale,
            default_camera_config,
            **kwargs,
        )
        self.direction = direction
        self._unit = np.array(DIRECTIONS[direction])
        self._start_distance = start_distance
        self._lateral_range = lateral_range
        self._success_distance = success_distance
        self._start_xy = np.zeros(2)
        super().__init__(
            n_ants=1,
            n_box_parts=1,
            with_goal=False,
            obs_dim=47,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_z_range=healthy_z_range,
            reset_noise_scale=reset_noise_scale,
            default_camera_config=default_camera_config,
            **kwargs,
        )
        self.agents = (AgentLayout.contiguous("ant", 0, 47, 0, 8),)

    def reset_model(self) -> np.ndarray:
        qpos, qvel = self.init_qpos.copy(), np.zeros(self.model.nv)
        behind = self.np_random.uniform(*self._start_distance)
        sideways = self.np_random.uniform(-self._lateral_range, self._lateral_range)
        normal = np.array([-self._unit[1], self._unit[0]])
        self._start_xy = -behind * self._unit + sideways * normal
        self.place_ant(qpos, qvel, self.ants[0], self._start_xy)
        self.set_box_pose(qpos, np.zeros(2), yaw=self.np_random.uniform(-np.pi, np.pi))
        self.set_state(qpos, qvel)
        return self._get_obs()

    def _get_obs(self) -> np.ndarray:
        ant = self.ants[0]
        return np.concatenate([ant.features(self.data), self.part_features(0, ant)])

    def _measure(self) -> dict[str, np.ndarray]:
        return {"ant": self.ants[0].position(self.data)[:2], "block": self.box_position()[:2]}

    def _reward(self, before: dict[str, np.ndarray], after: dict[str, np.ndarray], action: np.ndarray) -> dict[str, float]:
        upright, height = self.posture(self.ants[0])
        return {
            "reward_forward": FORWARD_WEIGHT * float((after["ant"] - before["ant"]) @ self._unit),
            "reward_block": BLOCK_WEIGHT * float((after["block"] - before["block"]) @ self._unit),
            "reward_upright": upright,
            "reward_height": height,
            "reward_ctrl": -self.control_cost(action),
        }

    def _diagnostics(self, measured: dict[str, np.ndarray]) -> dict[str, Any]:
        return {
            "x_position": float(measured["ant"][0]),
            "y_position": float(measured["ant"][1]),
            "displacement": self._displacement(measured),
            "block_distance": float(np.linalg.norm(measured["block"] - measured["ant"])),
        }

    def _is_success(self, measured: dict[str, np.ndarray]) -> bool:
        return self._displacement(measured) >= self._success_distance and self.is_healthy

    def _displacement(self, measured: dict[str, np.ndarray]) -> float:
        """How far the torso has moved along the direction since the start (m)."""
        return float((measured["ant"] - self._start_xy) @ self._unit)
