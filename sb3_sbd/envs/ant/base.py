"""What every Ant task shares on the multi-agent base: the scene, the ants' posture and fall terms, the box's features."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from sb3_sbd.common.checks import check_real, is_real
from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.ant import scene
from sb3_sbd.envs.ant.scene import AntHandle
from sb3_sbd.envs.base import MultiAgentMujocoEnv

#: per ant: ``UPRIGHT_WEIGHT * cos(torso up, world z) - HEIGHT_WEIGHT * |torso z - TARGET_HEIGHT|``
UPRIGHT_WEIGHT = 0.5
HEIGHT_WEIGHT = 0.5
TARGET_HEIGHT = 0.6
#: paid on the step an ant's torso height leaves ``healthy_z_range`` (the episode then ends)
FALL_PENALTY = 10.0


class AntEnv(MultiAgentMujocoEnv):
    """
    Base of the Ant tasks (scene: :mod:`sb3_sbd.envs.ant.scene`; stepping, reward bookkeeping and episode end:
    :class:`~sb3_sbd.envs.base.MultiAgentMujocoEnv`). It finds the ants and the box in the compiled model, keeps
    frames up to date after each step, and gives the tasks the reference's shared pieces: the posture terms, the
    fall test and penalty, the box features an ant observes, and the start noise.

    :param n_ants: number of ants in the scene
    :param n_box_parts: number of parts of the box (1: AntMove's block, 2: AntPush's box)
    :param with_goal: whether the scene has a goal marker
    :param agents: the agent layout
    :param observation_dim: size of the observation vector
    :param success_reward: the bonus paid once on success
    :param ctrl_cost_weight: weight of the control cost on the action clipped to [-1, 1]
    :param healthy_z_range: an ant whose torso height leaves this range has fallen: ``-FALL_PENALTY`` and the
        episode ends
    :param reset_noise_scale: half-width of the uniform noise on the start positions and velocities
    :param frame_skip: physics steps (0.01 s each) per env step
    :param kwargs: rendering arguments of ``MujocoEnv`` (``render_mode``, ``width``, ``height``,
        ``default_camera_config`` ...)
    """

    def __init__(
        self,
        n_ants: int,
        n_box_parts: int,
        with_goal: bool,
        agents: Sequence[AgentLayout],
        observation_dim: int,
        success_reward: float,
        ctrl_cost_weight: float,
        healthy_z_range: tuple[float, float],
        reset_noise_scale: float,
        frame_skip: int = scene.FRAME_SKIP,
        **kwargs: Any,
    ) -> None:
        low, high = healthy_z_range
        if not (is_real(low) and is_real(high) and low < high):  # NaN compares False
            raise ValueError(f"healthy_z_range must be (low, high) with low < high, got {healthy_z_range}")
        check_real(reset_noise_scale, "reset_noise_scale", f"{type(self).__name__}: ", minimum=0.0)
        self._healthy_z_range = (float(low), float(high))
        self._reset_noise_scale = float(reset_noise_scale)
        model = scene.build_scene(n_ants, n_box_parts, with_goal).compile()
        super().__init__(model, agents, observation_dim, frame_skip, success_reward, ctrl_cost_weight, **kwargs)
        self.ants = tuple(AntHandle.find(self.model, i) for i in range(n_ants))
        for agent, ant in zip(self.agents, self.ants, strict=True):
            if not np.array_equal(agent.action_indices, ant.actuators):
                raise ValueError(f"Agent {agent.name!r} must act with its ant's actuators {ant.actuators.tolist()}")
        self._part_geoms = tuple(self.model.geom(f"box_part{k}").id for k in range(n_box_parts))
        #: qpos indices of the box's free joint: centre (x, y, z), then orientation quaternion
        self.box_qpos = self.model.joint("box_root").qposadr[0] + np.arange(7)
        self._box_body = self.model.body("box").id

    def _update_task(self) -> None:
        # mj_step leaves body and geom frames one physics step behind qpos: bring them up to date, so that rewards and
        # observations are those of the state reached (cheap: kinematics only, no dynamics)
        mujoco.mj_kinematics(self.model, self.data)

    # ----------------------------------------------------------------------------------------- the ants
    def is_healthy(self) -> bool:
        """Whether every ant's torso height is inside ``healthy_z_range``."""
        low, high = self._healthy_z_range
        return all(low <= ant.height(self.data) <= high for ant in self.ants)

    def fall_penalty(self) -> float:
        """The fall term: ``-FALL_PENALTY`` when an ant has fallen (:meth:`is_healthy` is False), else 0."""
        return 0.0 if self.is_healthy() else -FALL_PENALTY

    def posture(self, ant: AntHandle) -> tuple[float, float]:
        """The upright and height terms of one ant."""
        return UPRIGHT_WEIGHT * ant.upright(self.data), -HEIGHT_WEIGHT * abs(ant.height(self.data) - TARGET_HEIGHT)

    def _is_failure(self) -> bool:
        return not self.is_healthy()

    # ------------------------------------------------------------------------------------------ the box
    def box_position(self) -> np.ndarray:
        """Centre (x, y, z) of the whole box."""
        return self.data.xpos[self._box_body].copy()

    def box_forward(self) -> np.ndarray:
        """
        The reference's "forward vector" of the box: the second row of its rotation matrix, ``(sin yaw, cos yaw, 0)``
        for a box turned by ``yaw`` about the vertical.
        """
        return self.data.xmat[self._box_body].reshape(3, 3)[1].copy()

    def part_position(self, part: int) -> np.ndarray:
        """Centre (x, y, z) of one part of the box."""
        return self.data.geom_xpos[self._part_geoms[part]].copy()

    def part_features(self, part: int, ant: AntHandle) -> np.ndarray:
        """What an ant observes of its box part: the part's centre minus the torso centre, and the box's forward vector."""
        d = self.data
        # views rather than the copies the getters hand out: this runs at every step (the box forward vector is row 1
        # of the box's rotation matrix, entries 3-5 of xmat)
        return np.concatenate([d.geom_xpos[self._part_geoms[part]] - d.xpos[ant.torso], d.xmat[self._box_body, 3:6]])

    # --------------------------------------------------------------------------------------- start state
    def start_noise(self, size: int) -> np.ndarray:
        """Uniform noise of half-width ``reset_noise_scale``, as the reference adds to every start coordinate."""
        return self.np_random.uniform(-self._reset_noise_scale, self._reset_noise_scale, size=size)

    def set_box_pose(self, qpos: np.ndarray, xy: np.ndarray, yaw: float, z: float = scene.BOX_START_Z) -> None:
        """Write a box pose into ``qpos`` (a full-state vector, changed in place)."""
        qpos[self.box_qpos] = [*xy, z, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
