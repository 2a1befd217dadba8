"""AntPush: two ants push a long box onto a goal, keeping its heading."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.ant.base import AntSceneEnv
from sb3_sbd.envs.ant.scene import BOX_PART_HALF_SIZE, BOX_REST_Z, part_offsets

#: reward per metre each ant's torso moves along the push direction (+x)
ANT_WEIGHT = 50.0
#: reward per metre the box centre moves along the push direction
BOX_WEIGHT = 20.0
#: reward per metre the box centre comes closer to the goal
GOAL_WEIGHT = 200.0
#: reward per step for the box's heading, times cos(angle between the box's and the goal's forward axes)
HEADING_WEIGHT = 1.0

DEFAULT_CAMERA_CONFIG = {"lookat": np.array([0.5, 0.0, 0.5]), "distance": 16.0, "azimuth": 90.0, "elevation": -45.0}


class AntPushEnv(AntSceneEnv, utils.EzPickle):
    """
    Two ants (gymnasium's Ant body) push a 1.6 x 8.0 x 1.6 m box, lying across the push direction (+x), onto a
    goal. The box is one rigid body of two parts, one in front of each ant; pushing only one part turns it.

    **Action space** ``Box(-1, 1, (16,), float32)``: actions 0-7 drive ``ant0`` and 8-15 drive ``ant1``, each in the
    order of :class:`~sb3_sbd.envs.ant.move.AntMoveEnv`'s action table.

    **Observation space** ``Box(-inf, inf, (100,), float64)``: 82 robot features, then 18 object features.

    =======  =================================================================================
    Num      Observation
    =======  =================================================================================
    0-40     ``ant0``'s 41 features (AntMove's observation 0-40)
    41-81    ``ant1``'s 41 features
    82-87    box part 0 (the +y half, in front of ``ant0``): centre minus ``ant0``'s torso, forward axis
    88-93    box part 1 (the -y half, in front of ``ant1``): centre minus ``ant1``'s torso, forward axis
    94-96    goal of part 0 minus centre of part 0 (m)
    97-99    goal of part 1 minus centre of part 1 (m)
    =======  =================================================================================

    ``agents`` holds two :class:`~sb3_sbd.envs.agents.AgentLayout`: ``"ant0"`` observes 0-40 and 82-87 and acts
    with 0-7, ``"ant1"`` observes 41-81 and 88-93 and acts with 8-15. Each agent's 47-dim sub-observation is
    exactly what ``AntMove-v0`` observes in the same physical state, so a move primitive drives either ant.
    The goal features (94-99) belong to no agent: they are for the policy that coordinates the primitives.

    **Rewards** (each term in ``info``; they sum to the reward): ``reward_ants`` = 50 x the sum of the ants'
    torso displacements along +x, ``reward_box`` = 20 x the box centre's displacement along +x,
    ``reward_goal`` = 200 x the decrease of the box centre's distance to the goal (floor plane),
    ``reward_heading`` = cos(angle between box and goal forward axes), ``reward_upright`` and ``reward_height`` =
    the sums over both ants of 0.5 x cos(torso up, world z) and -0.5 x |0.6 - torso height|, ``reward_ctrl`` =
    -``ctrl_cost_weight`` x ||a||^2.

    **Start**: box centred at the origin, heading +x; each ant standing ``ant_distance`` behind the box's rear
    face, centred on its part; goal ``goal_distance`` ahead of the box, same heading; ant positions, hinge
    angles, velocities and the goal position perturbed by ``reset_noise_scale``.

    **Episode end**: terminated when either torso height leaves ``healthy_z_range``; truncated after 200 steps
    by the registration's time limit, or when the physics diverges (``info["physics_unstable"]``).
    ``info["is_success"]``: both parts within ``success_distance`` of their goals (floor plane) and the
    heading cosine above ``success_cos``.

    The defaults are the reference implementation's layout; the paper's is ``ant_distance=0.9``,
    ``goal_distance=0.3``, ``success_distance=0.05``, ``success_cos=-1.0`` (see ``docs/envs_ant.md``).

    :param ant_distance: distance from the box's rear face to each ant's torso centre at the start (m)
    :param goal_distance: distance the box centre must travel along +x to reach the goal (m)
    :param success_distance: largest distance of each box part from its goal that counts as success (m)
    :param success_cos: smallest cosine between box and goal headings that counts as success
    :param ctrl_cost_weight: weight of the control penalty
    :param healthy_z_range: torso heights outside this range are a fall (gymnasium's Ant default)
    :param reset_noise_scale: scale of the start-state noise
    :param kwargs: rendering arguments of gymnasium's ``MujocoEnv`` (``render_mode``, ``width``, ``height`` ...)
    """

    reward_terms = (
        "reward_ants",
        "reward_box",
        "reward_goal",
        "reward_heading",
        "reward_upright",
        "reward_height",
        "reward_ctrl",
    )

    def __init__(
        self,
        ant_distance: float = 1.2,
        goal_distance: float = 3.0,
        success_distance: float = 0.5,
        success_cos: float = 0.9,
        ctrl_cost_weight: float = 0.01,
        healthy_z_range: tuple[float, float] = (0.2, 1.0),
        reset_noise_scale: float = 0.01,
        default_camera_config: dict[str, Any] = DEFAULT_CAMERA_CONFIG,
        **kwargs: Any,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            ant_distance,
            goal_distance,
            success_distance,
            success_cos,
            ctrl_cost_weight,
            healthy_z_range,
            reset_noise_scale,
            default_camera_config,
            **kwargs,
        )
        self._ant_distance = ant_distance
        self._goal_distance = goal_distance
        self._success_distance = success_distance
        self._success_cos = success_cos
        super().__init__(
            n_ants=2,
            n_box_parts=2,
            with_goal=True,
            obs_dim=100,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_z_range=healthy_z_range,
            reset_noise_scale=reset_noise_scale,
            default_camera_config=default_camera_config,
            **kwargs,
        )
        self._goal_geoms = tuple(self.model.geom(f"goal_part{k}").id for k in range(2))
        self.agents = (
            AgentLayout("ant0", np.r_[0:41, 82:88], np.arange(0, 8)),
            AgentLayout("ant1", np.r_[41:82, 88:94], np.arange(8, 16)),
        )

    def reset_model(self) -> np.ndarray:
        qpos, qvel = self.init_qpos.copy(), np.zeros(self.model.nv)
        noise = self._reset_noise_scale
        start_x = -(BOX_PART_HALF_SIZE[0] + self._ant_distance)
        for ant, offset in zip(self.ants, part_offsets(2), strict=True):
            self.place_ant(qpos, qvel, ant, np.array([start_x, offset[1]]) + self.np_random.uniform(-noise, noise, 2))
        self.set_box_pose(qpos, np.zeros(2), yaw=0.0)
        goal_xy = np.array([self._goal_distance, 0.0]) + self.np_random.uniform(-noise, noise, 2)
        self.data.mocap_pos[0] = [*goal_xy, BOX_REST_Z]
        self.data.mocap_quat[0] = [1.0, 0.0, 0.0, 0.0]
        self.set_state(qpos, qvel)
        return self._get_obs()

    def _get_obs(self) -> np.ndarray:
        ants = [ant.features(self.data) for ant in self.ants]
        parts = [self.part_features(k, ant) for k, ant in enumerate(self.ants)]
        goals = [self._goal_position(k) - self.part_position(k) for k in range(2)]
        return np.concatenate([*ants, *parts, *goals])

    def _goal_position(self, part: int) -> np.ndarray:
        return self.data.geom_xpos[self._goal_geoms[part]].copy()

    def _measure(self) -> dict[str, np.ndarray]:
        return {
            "ants": np.array([ant.position(self.data)[:2] for ant in self.ants]),
            "box": self.box_position()[:2],
            "goal": self.data.mocap_pos[0, :2].copy(),
        }

    def _reward(self, before: dict[str, np.ndarray], after: dict[str, np.ndarray], action: np.ndarray) -> dict[str, float]:
        postures = np.array([self.posture(ant) for ant in self.ants])
        goal_before = np.linalg.norm(before["goal"] - before["box"])
        goal_after = np.linalg.norm(after["goal"] - after["box"])
        return {
            "reward_ants": ANT_WEIGHT * float(np.sum(after["ants"][:, 0] - before["ants"][:, 0])),
            "reward_box": BOX_WEIGHT * float(after["box"][0] - before["box"][0]),
            "reward_goal": GOAL_WEIGHT * float(goal_before - goal_after),
            "reward_heading": HEADING_WEIGHT * self._heading_cos(),
            "reward_upright": float(postures[:, 0].sum()),
            "reward_height": float(postures[:, 1].sum()),
            "reward_ctrl": -self.control_cost(action),
        }

    def _heading_cos(self) -> float:
        """Cosine between the box's forward axis and the goal's (+x)."""
        return float(self.box_heading()[0])

    def _part_goal_distances(self) -> np.ndarray:
        return np.array([np.linalg.norm((self._goal_position(k) - self.part_position(k))[:2]) for k in range(2)])

    def _diagnostics(self, measured: dict[str, np.ndarray]) -> dict[str, Any]:
        return {
            "box_goal_distance": float(np.linalg.norm(measured["goal"] - measured["box"])),
            "part_goal_distances": self._part_goal_distances(),
            "box_heading_cos": self._heading_cos(),
        }

    def _is_success(self, measured: dict[str, np.ndarray]) -> bool:
        near = bool(np.all(self._part_goal_distances() < self._success_distance))
        return near and self._heading_cos() > self._success_cos
