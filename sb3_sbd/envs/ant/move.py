"""AntMove: the move primitives, one ant walking in a fixed world direction, a block in its way."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.common.checks import check_flag, check_real
from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.ant.base import AntEnv

#: world direction of each primitive (unit vector in the floor plane)
DIRECTIONS: dict[str, tuple[float, float]] = {"right": (1.0, 0.0), "left": (-1.0, 0.0), "up": (0.0, 1.0), "down": (0.0, -1.0)}
#: reward per metre the torso moves along the direction
FORWARD_WEIGHT = 50.0
#: ``OFFSET_WEIGHT * (1 - min(MAX_OFFSET, offset))``, offset = distance of the torso from its start line
OFFSET_WEIGHT = 1.0
MAX_OFFSET = 2.0
#: the episode ends when the torso is farther than this from the block along x or y (m)
AREA_HALF_SIZE = 5.5
#: the reference perturbs an action with this probability, by uniform noise of this half-width
ACTION_NOISE_PROBABILITY = 0.1
ACTION_NOISE = 0.01

DEFAULT_CAMERA_CONFIG = {"lookat": np.array([0.0, 0.0, 0.5]), "distance": 22.0, "azimuth": 90.0, "elevation": -60.0}


class AntMoveEnv(AntEnv):
    """
    One ant learns to walk in one world direction (a move primitive of the paper's Ant Push task), as the
    reference's ``ant_forward`` env: a 5 kg block the size of one half of AntPush's box (1.6 x 4.0 x 1.6 m) lies
    at the origin with a random heading, the ant starts 3-5 m behind it.

    **Action space** ``Box(-1, 1, (8,), float32)``: torques on the eight hinges (gear 150), the reference's order.

    ===  ========================  =================
    Num  Action                    Joint
    ===  ========================  =================
    0    back right hip            ``hip_4``
    1    back right ankle          ``ankle_4``
    2    front left hip            ``hip_1``
    3    front left ankle          ``ankle_1``
    4    front right hip           ``hip_2``
    5    front right ankle         ``ankle_2``
    6    back left hip             ``hip_3``
    7    back left ankle           ``ankle_3``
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
    44-46    the block's forward vector: second row of its rotation matrix, (sin yaw, cos yaw, 0) upright
    =======  =========================================================================

    ``agents`` holds one :class:`~sb3_sbd.envs.agents.AgentLayout` named ``"ant"`` covering all of it; the same 47
    features, in the same order, are what each ant of ``AntPush-v0`` observes of itself and its half of the box.

    **Rewards** (each term in ``info``; they sum to the reward):

    - ``reward_forward``: 50 x torso displacement along the direction in the step (m)
    - ``reward_offset``: 1 - min(2, offset), offset = distance of the torso from the line through its start
      point along the direction (m)
    - ``reward_upright``: 0.5 x cos(torso up axis, world z)
    - ``reward_height``: -0.5 x |torso height - 0.6|
    - ``reward_block``: ``block_weight`` x block displacement along the direction (0 by default, as the
      reference computes this term and does not pay it; the paper's appendix pays 20 x)
    - ``reward_ctrl``: -``ctrl_cost_weight`` (1e-3) x ||a||^2 of the action clipped to [-1, 1]
    - ``reward_fall``: -10 on the step the torso height leaves ``healthy_z_range``
    - ``reward_success``: always 0 (the reference pays no success)

    **Start** (the reference's): the block at the origin with a uniform random heading; the ant in its standing
    pose, facing +x, 3-5 m behind the block along the direction and up to 5 m to either side, torso height 0.58;
    uniform noise of half-width ``reset_noise_scale`` on every other position coordinate (hinge angles, torso
    orientation) and on every velocity (ant and block).

    **Episode end**: terminated when the torso height leaves ``healthy_z_range`` (a fall) or the torso is more
    than 5.5 m from the block along x or y; truncated after 200 steps by the registration's time limit, or when
    the physics diverges (``info["physics_unstable"]``).

    **Action noise** (the reference's): with probability 0.1 per step the action gets uniform noise of half-width
    0.01 before it is clipped and applied (the control cost is that of the policy's action); ``action_noise=False``
    turns it off.

    ``info["is_success"]`` (not in the reference, which has no success test for this primitive): the torso has
    been at least ``success_distance`` along the direction from its start at some step of the episode. It is a
    diagnostic for training curves: it pays nothing and does not end the episode.

    :param direction: ``"right"`` (+x), ``"left"`` (-x), ``"up"`` (+y) or ``"down"`` (-y)
    :param block_weight: weight of the block-displacement term (0: the reference's code; 20: the paper)
    :param success_distance: displacement along the direction that ``info["is_success"]`` reports (m)
    :param action_noise: whether to perturb actions as the reference does
    :param ctrl_cost_weight: weight of the control penalty
    :param healthy_z_range: torso heights outside this range are a fall
    :param reset_noise_scale: half-width of the start-state noise
    :param kwargs: rendering arguments of gymnasium's ``MujocoEnv`` (``render_mode``, ``width``, ``height`` ...)
    """

    potential_terms = ("reward_forward", "reward_block")
    step_terms = ("reward_offset", "reward_upright", "reward_height", "reward_fall")
    success_ends_episode = False

    def __init__(
        self,
        direction: str = "right",
        block_weight: float = 0.0,
        success_distance: float = 2.0,
        action_noise: bool = True,
        ctrl_cost_weight: float = 1e-3,
        healthy_z_range: tuple[float, float] = (0.35, 0.9),
        reset_noise_scale: float = 0.05,
        default_camera_config: dict[str, Any] = DEFAULT_CAMERA_CONFIG,
        **kwargs: Any,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            direction=direction,
            block_weight=block_weight,
            success_distance=success_distance,
            action_noise=action_noise,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_z_range=healthy_z_range,
            reset_noise_scale=reset_noise_scale,
            default_camera_config=default_camera_config,
            **kwargs,
        )
        if direction not in DIRECTIONS:
            raise ValueError(f"Unknown AntMove direction {direction!r}: expected one of {sorted(DIRECTIONS)}")
        self.direction = direction
        self._unit = np.array(DIRECTIONS[direction])
        self._block_weight = check_real(block_weight, "block_weight", "AntMoveEnv: ")
        self._success_distance = check_real(success_distance, "success_distance", "AntMoveEnv: ", minimum=0.0, strict=True)
        self._action_noise = check_flag(action_noise, "action_noise", "AntMoveEnv: ")
        self._start_xy = np.zeros(2)
        super().__init__(
            n_ants=1,
            n_box_parts=1,
            with_goal=False,
            agents=(AgentLayout.contiguous("ant", 0, 47, 0, 8),),
            observation_dim=47,
            success_reward=0.0,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_z_range=healthy_z_range,
            reset_noise_scale=reset_noise_scale,
            default_camera_config=default_camera_config,
            **kwargs,
        )

    def _reset_task(self) -> None:
        qpos, qvel = np.zeros(self.model.nq), self.start_noise(self.model.nv)
        # The reference draws x in U(-5, -3) and y in U(-5, 5) for "right" and maps them onto the other directions:
        # 3-5 m behind the block along the direction, up to 5 m to either side.
        behind = self.np_random.uniform(3.0, 5.0)
        sideways = self.np_random.uniform(-5.0, 5.0)
        self._start_xy = -behind * self._unit + sideways * np.abs(self._unit[::-1])
        self.ants[0].write_start(qpos, self._start_xy, self.start_noise(15))
        self.set_box_pose(qpos, np.zeros(2), yaw=self.np_random.uniform(0.0, 2.0 * np.pi))
        self.set_state(qpos, qvel)

    def _apply_action(self, action: np.ndarray) -> None:
        if self._action_noise and self.np_random.random() < ACTION_NOISE_PROBABILITY:
            action = np.clip(action + self.np_random.uniform(-ACTION_NOISE, ACTION_NOISE, size=action.shape), -1.0, 1.0)
        self.data.ctrl[:] = action

    def _get_obs(self) -> np.ndarray:
        ant = self.ants[0]
        return np.concatenate([ant.features(self.data), self.part_features(0, ant)])

    # views (read at once by their callers, never kept): these run several times per step
    def _torso_xy(self) -> np.ndarray:
        return self.data.xpos[self.ants[0].torso, :2]

    def _block_xy(self) -> np.ndarray:
        return self.data.geom_xpos[self._part_geoms[0], :2]

    def _potentials(self) -> dict[str, float]:
        return {
            "reward_forward": FORWARD_WEIGHT * float(self._torso_xy() @ self._unit),
            "reward_block": self._block_weight * float(self._block_xy() @ self._unit),
        }

    def _step_rewards(self) -> dict[str, float]:
        upright, height = self.posture(self.ants[0])
        return {
            "reward_offset": OFFSET_WEIGHT * (1.0 - min(MAX_OFFSET, self._offset())),
            "reward_upright": upright,
            "reward_height": height,
            "reward_fall": self.fall_penalty(),
        }

    def _is_success(self) -> bool:
        return self._displacement() >= self._success_distance

    def _is_failure(self) -> bool:
        # a fall, or the end of the area: the torso more than 5.5 m from the block along x or y (no penalty)
        return super()._is_failure() or bool(np.any(np.abs(self._block_xy() - self._torso_xy()) > AREA_HALF_SIZE))

    def _diagnostics(self) -> dict[str, Any]:
        torso = self._torso_xy()
        return {
            "x_position": float(torso[0]),
            "y_position": float(torso[1]),
            "displacement": self._displacement(),
            "offset": self._offset(),
            "block_displacement": float(self._block_xy() @ self._unit),  # the block starts at the origin
        }

    def _displacement(self) -> float:
        """How far the torso has moved along the direction since the start (m)."""
        return float((self._torso_xy() - self._start_xy) @ self._unit)

    def _offset(self) -> float:
        """Distance of the torso from the line through its start point along the direction (m)."""
        moved = self._torso_xy() - self._start_xy
        return float(abs(moved[0] * self._unit[1]) + abs(moved[1] * self._unit[0]))
