"""What every Ant task shares: the compiled scene, checked actions, the posture reward and blow-up detection."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.spaces import Box

from sb3_sbd.envs.ant.scene import ANT_XML, BOX_REST_Z, AntHandle, build_scene, standing_pose

#: per ant: ``UPRIGHT_WEIGHT * cos(torso up, world z) - HEIGHT_WEIGHT * |TARGET_HEIGHT - torso z|``
UPRIGHT_WEIGHT = 0.5
HEIGHT_WEIGHT = 0.5
TARGET_HEIGHT = 0.6

_INSTABILITY_WARNINGS = np.array(
    [mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC], dtype=int
)


class AntSceneEnv(MujocoEnv):
    """
    Base of the Ant tasks. A task builds its observation, reward terms and success test from the measurements
    it takes before and after each step; this class checks actions, steps the physics and ends an episode that
    blew up.

    :param n_ants: number of ants in the scene
    :param n_box_parts: number of parts of the box (1: AntMove's block, 2: AntPush's box)
    :param with_goal: whether the scene shows a goal marker
    :param obs_dim: size of the observation vector
    :param ctrl_cost_weight: weight of the control penalty ``-ctrl_cost_weight * ||a||^2``
    :param healthy_z_range: an ant whose torso height leaves this range has fallen, which ends the episode
    :param reset_noise_scale: scale of the start-state noise (uniform on positions, normal on velocities)
    :param frame_skip: physics steps (0.01 s each) per env step
    :param kwargs: rendering arguments of ``MujocoEnv`` (``render_mode``, ``width``, ``height``,
        ``default_camera_config`` ...)
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 20}
    #: names of the reward terms a step reports in ``info``; they sum to the reward
    reward_terms: tuple[str, ...] = ()

    def __init__(
        self,
        n_ants: int,
        n_box_parts: int,
        with_goal: bool,
        obs_dim: int,
        ctrl_cost_weight: float,
        healthy_z_range: tuple[float, float],
        reset_noise_scale: float,
        frame_skip: int = 5,
        **kwargs: Any,
    ) -> None:
        self._spec = build_scene(n_ants, n_box_parts, with_goal)
        self._ctrl_cost_weight = ctrl_cost_weight
        self._healthy_z_range = healthy_z_range
        self._reset_noise_scale = reset_noise_scale
        observation_space = Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float64)
        super().__init__(str(ANT_XML), frame_skip, observation_space, **kwargs)
        self.ants = tuple(AntHandle.find(self.model, i) for i in range(n_ants))
        self._part_geoms = tuple(self.model.geom(f"box_part{k}").id for k in range(n_box_parts))
        #: qpos indices of the box's free joint: centre (x, y, z), then orientation quaternion
        self.box_qpos = self.model.joint("box_root").qposadr[0] + np.arange(7)
        self._box_body = self.model.body("box").id

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = self._spec.compile()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _step_mujoco_simulation(self, ctrl: np.ndarray, n_frames: int) -> None:
        # mj_forward after the last physics step makes positions, frames and accelerations those of the final
        # state, so that observations and rewards are functions of the state (and the applied action) alone.
        self.data.ctrl[:] = ctrl
        mujoco.mj_step(self.model, self.data, nstep=n_frames)
        mujoco.mj_forward(self.model, self.data)

    # ----------------------------------------------------------------------------------------------- stepping
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:  # type: ignore[override]
        action = self._checked_action(action)
        before = self._measure()
        warnings_before = self._instability_warnings()
        self.do_simulation(action, self.frame_skip)
        if self._instability_warnings() > warnings_before or not self._state_is_finite():
            # the physics diverged (MuJoCo then resets the data itself): end the episode as truncated, no reward
            info = {**dict.fromkeys(self.reward_terms, 0.0), "is_success": False, "physics_unstable": True}
            return np.nan_to_num(self._get_obs(), nan=0.0, posinf=0.0, neginf=0.0), 0.0, False, True, info
        after = self._measure()
        terms = self._reward(before, after, action)
        info = {**terms, **self._diagnostics(after), "is_success": self._is_success(after), "physics_unstable": False}
        if self.render_mode == "human":
            self.render()
        # the step limit is gymnasium's TimeLimit wrapper's (max_episode_steps of the registration)
        return self._get_obs(), float(sum(terms.values())), not self.is_healthy, False, info

    def _checked_action(self, action: np.ndarray) -> np.ndarray:
        """The action as float64, clipped to [-1, 1] like MuJoCo's ctrlrange; ``ValueError`` if it is malformed."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"{type(self).__name__}: expected an action of shape {self.action_space.shape}, got {action.shape}"
            )
        if not np.isfinite(action).all():
            raise ValueError(f"{type(self).__name__}: the action contains NaN or infinite values: {action}")
        return np.clip(action, -1.0, 1.0)  # the action space and every actuator's ctrlrange

    def _instability_warnings(self) -> int:
        return int(self.data.warning.number[_INSTABILITY_WARNINGS].sum())

    def _state_is_finite(self) -> bool:
        return bool(np.isfinite(self.state_vector()).all() and np.isfinite(self.data.qacc).all())

    def _get_reset_info(self) -> dict[str, Any]:
        measured = self._measure()
        return {**self._diagnostics(measured), "is_success": self._is_success(measured)}

    # ------------------------------------------------------------------------------------- shared measurements
    @property
    def is_healthy(self) -> bool:
        """Whether the state is finite and every ant's torso height is inside ``healthy_z_range``."""
        low, high = self._healthy_z_range
        heights = [ant.height(self.data) for ant in self.ants]
        return self._state_is_finite() and all(low <= z <= high for z in heights)

    def control_cost(self, action: np.ndarray) -> float:
        return self._ctrl_cost_weight * float(np.sum(np.square(action)))

    def posture(self, ant: AntHandle) -> tuple[float, float]:
        """The upright and height reward terms of one ant."""
        upright = UPRIGHT_WEIGHT * ant.upright(self.data)
        height = -HEIGHT_WEIGHT * abs(TARGET_HEIGHT - ant.height(self.data))
        return upright, height

    def box_position(self) -> np.ndarray:
        """Centre (x, y, z) of the whole box."""
        return self.data.qpos[self.box_qpos[:3]].copy()

    def box_heading(self) -> np.ndarray:
        """The box's forward (x) axis in world coordinates."""
        return self.data.xmat[self._box_body].reshape(3, 3)[:, 0].copy()

    def part_position(self, part: int) -> np.ndarray:
        """Centre (x, y, z) of one part of the box."""
        return self.data.geom_xpos[self._part_geoms[part]].copy()

    def part_features(self, part: int, ant: AntHandle) -> np.ndarray:
        """The 6 features an ant sees of its part of the box: its centre relative to the torso, its forward axis."""
        return np.concatenate([self.part_position(part) - ant.position(self.data), self.box_heading()])

    def place_ant(self, qpos: np.ndarray, qvel: np.ndarray, ant: AntHandle, xy: np.ndarray) -> None:
        """
        Write a standing ant at ``xy`` into full-state vectors (changed in place): gymnasium's standing pose, facing
        +x, hinge angles plus uniform noise and velocities plus normal noise of scale ``reset_noise_scale``.
        """
        noise = self._reset_noise_scale
        qpos[ant.qpos] = standing_pose()
        qpos[ant.qpos[:2]] = xy
        qpos[ant.qpos[7:]] += self.np_random.uniform(-noise, noise, size=8)
        qvel[ant.dof] = noise * self.np_random.standard_normal(14)

    def set_box_pose(self, qpos: np.ndarray, xy: np.ndarray, yaw: float) -> None:
        """Write a box pose resting on the floor into ``qpos`` (a full-state vector, changed in place)."""
        qpos[self.box_qpos] = [*xy, BOX_REST_Z, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]

    # ------------------------------------------------------------------------------------------ task interface
    def _measure(self) -> dict[str, np.ndarray]:
        """Positions the task's reward compares before and after a step."""
        raise NotImplementedError

    def _reward(self, before: dict[str, np.ndarray], after: dict[str, np.ndarray], action: np.ndarray) -> dict[str, float]:
        """The reward terms, named as in ``reward_terms``."""
        raise NotImplementedError

    def _diagnostics(self, measured: dict[str, np.ndarray]) -> dict[str, Any]:
        """Extra ``info`` entries (distances, positions) that are not reward terms."""
        raise NotImplementedError

    def _is_success(self, measured: dict[str, np.ndarray]) -> bool:
        raise NotImplementedError

    def _get_obs(self) -> np.ndarray:
        raise NotImplementedError
