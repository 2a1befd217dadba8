"""AntPush: two ants push a long box onto a goal, keeping its heading."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import utils

from sb3_sbd.common.checks import check_real
from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.ant.base import AntEnv
from sb3_sbd.envs.ant.scene import BOX_START_Z

#: ``APPROACH_WEIGHT`` x the decrease of an ant's distance to its box part (floor plane), until that distance first
#: drops below ``APPROACH_LATCH``
APPROACH_WEIGHT = 50.0
APPROACH_LATCH = 2.0
#: reward per metre the box centre comes closer to the goal centre
GOAL_WEIGHT = 200.0
#: ``-HEADING_WEIGHT * (1 - cos)``, cos between the box's and the goal's forward vectors
HEADING_WEIGHT = 10.0
#: paid every step for each box part within ``success_distance`` of its goal
PART_AT_GOAL_REWARD = 2.0
#: paid once, on the step of success (the episode then ends)
SUCCESS_REWARD = 500.0
#: where the ants and the goal start (the reference's): ant ``k`` behind box part ``k``
ANT_STARTS = ((-2.0, 2.0), (-2.0, -2.0))
GOAL_START = (3.0, 0.0)

DEFAULT_CAMERA_CONFIG = {"lookat": np.array([0.5, 0.0, 0.5]), "distance": 16.0, "azimuth": 90.0, "elevation": -45.0}


class AntPushEnv(AntEnv):
    """
    Two ants push a 1.6 x 8.0 x 1.6 m box of two 5 kg parts, lying across the push direction (+x), 3 m onto a
    goal, as the reference's ``ant_push`` env. Pushing only one part turns the box.

    **Action space** ``Box(-1, 1, (16,), float32)``: actions 0-7 drive ``ant0`` and 8-15 drive ``ant1``, each in the
    order of :class:`~sb3_sbd.envs.ant.move.AntMoveEnv`'s action table.

    **Observation space** ``Box(-inf, inf, (100,), float64)``, the reference's ``ant_1, ant_2, box_1, box_2, goal_1,
    goal_2``:

    =======  =================================================================================
    Num      Observation
    =======  =================================================================================
    0-40     ``ant0``'s 41 features (AntMove's observation 0-40)
    41-81    ``ant1``'s 41 features
    82-87    box part 0 (the +y half, in front of ``ant0``): centre minus ``ant0``'s torso, box forward vector
    88-93    box part 1 (the -y half, in front of ``ant1``): centre minus ``ant1``'s torso, box forward vector
    94-96    goal of part 0 minus centre of part 0 (m)
    97-99    goal of part 1 minus centre of part 1 (m)
    =======  =================================================================================

    ``agents`` holds two :class:`~sb3_sbd.envs.agents.AgentLayout`: ``"ant0"`` observes 0-40 and 82-87 and acts
    with 0-7, ``"ant1"`` observes 41-81 and 88-93 and acts with 8-15. Each agent's 47-dim sub-observation is
    exactly what ``AntMove-v0`` observes in the same physical state, so a move primitive drives either ant.
    :attr:`meta_obs_indices` (0-93) is what the reference's meta policy observes: everything but the goal features.

    **Rewards** (each term in ``info``; they sum to the reward):

    - ``reward_approach_ant0``, ``reward_approach_ant1``: 50 x the decrease of the ant's distance to its box part
      (torso to part centre, floor plane), until that distance first drops below 2 m, 0 from then on
    - ``reward_goal``: 200 x the decrease of the distance from the box centre to the goal centre
    - ``reward_heading``: -10 x (1 - cos), cos between the box's and the goal's forward vectors
    - ``reward_part0_at_goal``, ``reward_part1_at_goal``: 2 per step while that part's centre is within
      ``success_distance`` of its goal
    - ``reward_upright_ant<k>``: 0.5 x cos(torso up axis, world z); ``reward_height_ant<k>``: -0.5 x |torso
      height - 0.6|
    - ``reward_ctrl``: -``ctrl_cost_weight`` (1e-3) x ||a||^2 of the action clipped to [-1, 1]
    - ``reward_fall``: -10 on the step either torso height leaves ``healthy_z_range``
    - ``reward_success``: 500 on the step of success

    **Start** (the reference's): box centred at the origin, heading +x; ants standing at (-2, 2) and (-2, -2)
    (1.2 m behind the box's rear face, each centred on its part) with uniform noise of half-width 0.01 on x and
    y, torso height 0.58; goal at (3, 0) with the same noise; uniform noise of half-width ``reset_noise_scale``
    on every other position coordinate (hinge angles, torso orientations) and on every velocity.

    **Episode end**: terminated on success, or when either torso height leaves ``healthy_z_range``; truncated
    after 200 steps by the registration's time limit, or when the physics diverges (``info["physics_unstable"]``).
    Success (``info["is_success"]``): both parts within ``success_distance`` of their goals (3-D distance of the
    centres) and the heading cos above ``success_cos``.

    :param success_distance: largest distance of each box part from its goal that counts as at the goal (m)
    :param success_cos: smallest cosine between box and goal headings that counts as success
    :param ctrl_cost_weight: weight of the control penalty
    :param healthy_z_range: torso heights outside this range are a fall
    :param reset_noise_scale: half-width of the start-state noise (also that of the ant and goal positions)
    :param kwargs: rendering arguments of gymnasium's ``MujocoEnv`` (``render_mode``, ``width``, ``height`` ...)
    """

    potential_terms = ("reward_approach_ant0", "reward_approach_ant1", "reward_goal")
    step_terms = (
        "reward_heading",
        "reward_part0_at_goal",
        "reward_part1_at_goal",
        "reward_upright_ant0",
        "reward_upright_ant1",
        "reward_height_ant0",
        "reward_height_ant1",
        "reward_fall",
    )

    def __init__(
        self,
        success_distance: float = 0.5,
        success_cos: float = 0.9,
        ctrl_cost_weight: float = 1e-3,
        healthy_z_range: tuple[float, float] = (0.35, 0.9),
        reset_noise_scale: float = 0.01,
        default_camera_config: dict[str, Any] = DEFAULT_CAMERA_CONFIG,
        **kwargs: Any,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            success_distance=success_distance,
            success_cos=success_cos,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_z_range=healthy_z_range,
            reset_noise_scale=reset_noise_scale,
            default_camera_config=default_camera_config,
            **kwargs,
        )
        #: the success test's thresholds (read by the stage analysis of composed runs)
        self.success_distance = check_real(success_distance, "success_distance", "AntPushEnv: ", minimum=0.0, strict=True)
        self.success_cos = check_real(success_cos, "success_cos", "AntPushEnv: ", minimum=-1.0, maximum=1.0)
        #: per ant: whether its distance to its part has dropped below APPROACH_LATCH in this episode
        self._approached = np.zeros(2, dtype=bool)
        #: per ant: its approach potential, frozen at its value on the last step before the latch
        self._frozen_approach = np.zeros(2)
        self._last_reach = np.zeros(2)
        super().__init__(
            n_ants=2,
            n_box_parts=2,
            with_goal=True,
            agents=(
                AgentLayout("ant0", np.r_[0:41, 82:88], np.arange(0, 8)),
                AgentLayout("ant1", np.r_[41:82, 88:94], np.arange(8, 16)),
            ),
            observation_dim=100,
            success_reward=SUCCESS_REWARD,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_z_range=healthy_z_range,
            reset_noise_scale=reset_noise_scale,
            default_camera_config=default_camera_config,
            **kwargs,
        )
        self._goal_geoms = tuple(self.model.geom(f"goal_part{k}").id for k in range(2))
        self._goal_body = self.model.body("goal").id
        #: observation indices of the reference's meta policy: the agents' features, not the goal's
        self.meta_obs_indices = np.arange(94)
        self.meta_obs_indices.setflags(write=False)

    def _reset_task(self) -> None:
        qpos, qvel = np.zeros(self.model.nq), self.start_noise(self.model.nv)
        for ant, xy in zip(self.ants, ANT_STARTS, strict=True):
            ant.write_start(qpos, np.array(xy) + self.start_noise(2), self.start_noise(15))
        self.set_box_pose(qpos, np.zeros(2), yaw=0.0)
        self.data.mocap_pos[0] = [*(np.array(GOAL_START) + self.start_noise(2)), BOX_START_Z]
        self.data.mocap_quat[0] = [1.0, 0.0, 0.0, 0.0]
        self.set_state(qpos, qvel)
        self._approached[:] = False
        self._last_reach = self._reach()

    def _update_task(self) -> None:
        super()._update_task()
        reach = self._reach()
        # the reference latches before it pays: the step that first comes within 2 m already pays nothing, so the
        # potential keeps the value it had before that step
        newly = ~self._approached & (reach < APPROACH_LATCH)
        self._frozen_approach[newly] = -APPROACH_WEIGHT * self._last_reach[newly]
        self._approached |= newly
        self._last_reach = reach

    def _get_obs(self) -> np.ndarray:
        ants = [ant.features(self.data) for ant in self.ants]
        parts = [self.part_features(k, ant) for k, ant in enumerate(self.ants)]
        goals = [self._goal_position(k) - self.part_position(k) for k in range(2)]
        return np.concatenate([*ants, *parts, *goals])

    def _goal_position(self, part: int) -> np.ndarray:
        return self.data.geom_xpos[self._goal_geoms[part]].copy()

    def _reach(self) -> np.ndarray:
        """Per ant: distance from its torso to its box part's centre in the floor plane (m)."""
        xpos, geom_xpos = self.data.xpos, self.data.geom_xpos
        # math.dist on rows as lists: numpy's norm costs more than the arithmetic on vectors this short, and math.dist
        # reads a numpy row entry by entry, which costs more than tolist (the same floats, so the same distances)
        return np.array(
            [
                math.dist(xpos[ant.torso, :2].tolist(), geom_xpos[g, :2].tolist())
                for ant, g in zip(self.ants, self._part_geoms, strict=True)
            ]
        )

    def _box_goal_distance(self) -> float:
        return math.dist(self.data.xpos[self._goal_body].tolist(), self.data.xpos[self._box_body].tolist())

    def _part_goal_distances(self) -> np.ndarray:
        geom_xpos = self.data.geom_xpos
        return np.array(
            [
                math.dist(geom_xpos[g].tolist(), geom_xpos[p].tolist())
                for g, p in zip(self._goal_geoms, self._part_geoms, strict=True)
            ]
        )

    def _heading_cos(self) -> float:
        """Cosine between the box's and the goal's forward vectors."""
        xmat = self.data.xmat  # row 1 of each rotation matrix (entries 3-5), as views
        return float(xmat[self._box_body, 3:6] @ xmat[self._goal_body, 3:6])

    def _potentials(self) -> dict[str, float]:
        approach = np.where(self._approached, self._frozen_approach, -APPROACH_WEIGHT * self._reach())
        return {
            "reward_approach_ant0": float(approach[0]),
            "reward_approach_ant1": float(approach[1]),
            "reward_goal": -GOAL_WEIGHT * self._box_goal_distance(),
        }

    def _step_rewards(self) -> dict[str, float]:
        at_goal = self._part_goal_distances() < self.success_distance
        terms = {
            "reward_heading": -HEADING_WEIGHT * (1.0 - self._heading_cos()),
            "reward_part0_at_goal": PART_AT_GOAL_REWARD * float(at_goal[0]),
            "reward_part1_at_goal": PART_AT_GOAL_REWARD * float(at_goal[1]),
        }
        for k, ant in enumerate(self.ants):
            terms[f"reward_upright_ant{k}"], terms[f"reward_height_ant{k}"] = self.posture(ant)
        terms["reward_fall"] = self.fall_penalty()
        return terms

    def _is_success(self) -> bool:
        near = bool(np.all(self._part_goal_distances() < self.success_distance))
        return near and self._heading_cos() > self.success_cos

    def _diagnostics(self) -> dict[str, Any]:
        return {
            "box_goal_distance": self._box_goal_distance(),
            "part_goal_distances": self._part_goal_distances(),
            "box_heading_cos": self._heading_cos(),
            "box_displacement": self.box_position()[:2],  # the box starts at the origin
            "ant_part_distances": self._reach(),
            "approached": self._approached.copy(),
        }
