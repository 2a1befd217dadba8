"""The shared base of the Jaco tasks: spaces, agent layout, stepping, bad-input and blow-up handling."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.spaces import Box

from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.jaco import scene

DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "distance": 2.2,
    "azimuth": 180.0,
    "elevation": -30.0,
    "lookat": np.array([0.1, 0.04, 1.0]),
}

_INSTABILITY_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)


def check_arm(arm: str) -> str:
    """Return ``arm`` if it names one of the two arms, else raise ``ValueError``."""
    if arm not in scene.ARMS:
        raise ValueError(f"Unknown arm {arm!r}: expected one of {scene.ARMS}")
    return arm


def yaw_quat(yaw: float) -> np.ndarray:
    """The quaternion (w, x, y, z) of a rotation by ``yaw`` about the vertical."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quat_distance(quat: np.ndarray, reference: np.ndarray) -> float:
    """``|dquat|``: the norm of the difference of two unit quaternions, sign-aligned (q and -q agree)."""
    # |q - r|^2 = 2 - 2 q.r for unit quaternions; plain floats are faster than numpy on 4 numbers.
    dot = abs(float(quat @ reference))
    return math.sqrt(max(0.0, 2.0 - 2.0 * dot))


class JacoEnv(MujocoEnv, utils.EzPickle):
    """
    Base of the Jaco tasks: two Kinova Jaco arms over a table (see :mod:`sb3_sbd.envs.jaco.scene`).

    A task gives its objects, its agents (which arm observes which object) and contact counters, and
    implements :meth:`_reset_task` (the start state), :meth:`_potentials` (the distance-like reward terms
    Phi, paid as their change Phi(s') - Phi(s) each step, as the paper's reference implementation does)
    and :meth:`_evaluate` (per-step terms such as hold and success bonuses, failure, success). An
    agent's observation has 44 entries (arm 18, hand 13, object 13) and its action 9; a task's observation
    and action are its agents' concatenated, in the order of :attr:`agents`. Arms that no agent drives
    get zero torque (gravity compensation holds them).

    :param objects: object name -> nominal position
    :param agents: ``(arm, observed object site)`` per agent, right before left
    :param contacts: contact counters, see :func:`sb3_sbd.envs.jaco.scene.build_scene`
    :param frame_skip: physics steps (0.002 s) per env step
    :param ctrl_cost_weight: weight of the control penalty ``-w ||a||^2``
    :param joint_noise: half-width of the uniform noise added to the arm joints at reset (rad)
    :param object_noise: half-width of the uniform noise added to object positions in x and y (m)
    :param yaw_noise: half-width of the uniform noise added to object yaw (rad)
    :param render_mode: ``"human"``, ``"rgb_array"`` or ``"depth_array"``
    :param width: render width in pixels
    :param height: render height in pixels
    :param camera_name: a model camera to render from (``"front"``) instead of the default free camera
    :param default_camera_config: the free camera's settings
    :param pickle_kwargs: the subclass's constructor arguments, for pickling (``EzPickle``)
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 100}

    def __init__(
        self,
        objects: Mapping[str, Sequence[float]],
        agents: Sequence[tuple[str, str]],
        contacts: Mapping[str, tuple[str, str, str, str]] | None = None,
        frame_skip: int = 5,
        ctrl_cost_weight: float = 1e-4,
        joint_noise: float = 0.02,
        object_noise: float = 0.02,
        yaw_noise: float = 0.1,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str | None = None,
        default_camera_config: dict[str, Any] | None = None,
        pickle_kwargs: dict[str, Any] | None = None,
    ) -> None:
        utils.EzPickle.__init__(self, **(pickle_kwargs or {}))
        arms = [arm for arm, _ in agents]
        if arms not in (["right"], ["left"], ["right", "left"]):
            raise ValueError(f"Agents must be one arm or ('right', 'left') in that order, got {arms}")
        self._objects = dict(objects)
        self._agent_specs = tuple(agents)
        self._contact_specs = dict(contacts or {})
        self._ctrl_cost_weight = ctrl_cost_weight
        self._joint_noise = joint_noise
        self._object_noise = object_noise
        self._yaw_noise = yaw_noise

        n = len(agents)
        obs_dim = scene.AGENT_OBS_DIM * n
        observation_space = Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float64)
        super().__init__(
            str(scene.ARM_XML),  # only checked for existence: the model is built by _initialize_simulation
            frame_skip,
            observation_space=observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            default_camera_config=DEFAULT_CAMERA_CONFIG if default_camera_config is None else default_camera_config,
        )
        self.agents: tuple[AgentLayout, ...] = tuple(
            AgentLayout.contiguous(
                arm, i * scene.AGENT_OBS_DIM, scene.AGENT_OBS_DIM, i * scene.AGENT_ACTION_DIM, scene.AGENT_ACTION_DIM
            )
            for i, arm in enumerate(arms)
        )
        self.init_qpos = self.model.key_qpos[0].copy()
        self._obs_dim = obs_dim
        self._action_shape = (scene.AGENT_ACTION_DIM * n,)
        first = scene.ARMS.index(arms[0]) * scene.AGENT_ACTION_DIM
        self._ctrl = self.data.ctrl[first : first + self._action_shape[0]]  # a view: no copy per step
        self._contact_adr = {
            name: int(self.model.sensor_adr[self.model.sensor(name).id]) for name in ("arm_contact", *self._contact_specs)
        }
        self._warnings = [self.data.warning[int(w)] for w in _INSTABILITY_WARNINGS]
        self._robot_qpos = {
            arm: np.array([self.model.joint(f"{arm}_{j}").qposadr[0] for j in scene.ROBOT_JOINTS]) for arm in scene.ARMS
        }
        self._free_qpos = {name: int(self.model.joint(name).qposadr[0]) for name in self._objects}
        self._free_qvel = {name: int(self.model.joint(name).dofadr[0]) for name in self._objects}
        self._step_count = 0

    def _set_action_space(self) -> Box:
        n = len(self._agent_specs) * scene.AGENT_ACTION_DIM
        self.action_space = Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        return self.action_space

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = scene.build_scene(self._objects, self._agent_specs, self._contact_specs, self.width, self.height)
        return model, mujoco.MjData(model)

    # ----- state helpers for tasks -----
    def contacts(self, name: str) -> int:
        """The number of contacts a contact counter of the task (or ``"arm_contact"``) sees now."""
        return int(self.data.sensordata[self._contact_adr[name]])

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Views of an object's position and quaternion in ``qpos`` (writable before :meth:`set_state`)."""
        adr = self._free_qpos[name]
        return self.data.qpos[adr : adr + 3], self.data.qpos[adr + 3 : adr + 7]

    def _place_object(self, qpos: np.ndarray, name: str, xy_noise: float, yaw_noise: float) -> None:
        adr = self._free_qpos[name]
        qpos[adr : adr + 2] += self.np_random.uniform(-xy_noise, xy_noise, size=2)
        qpos[adr + 3 : adr + 7] = yaw_quat(self.np_random.uniform(-yaw_noise, yaw_noise))

    # ----- gymnasium API -----
    def reset_model(self) -> np.ndarray:
        qpos = self.init_qpos.copy()
        noise = self._joint_noise
        # Driven arms first, so that JacoPick(arm="left") and (arm="right") draw the same start.
        driven = [agent.name for agent in self.agents]
        for arm in driven + [arm for arm in scene.ARMS if arm not in driven]:
            qpos[self._robot_qpos[arm][:6]] += self.np_random.uniform(-noise, noise, size=6)
        for name in self._objects:
            self._place_object(qpos, name, self._object_noise, self._yaw_noise)
        self._step_count = 0
        self.set_state(qpos, np.zeros(self.model.nv))
        self._reset_task()
        self._last_potentials = self._potentials()
        return self._get_obs()

    def _get_obs(self) -> np.ndarray:
        return self.data.sensordata[: self._obs_dim].copy()

    def check_action(self, action: Any) -> tuple[np.ndarray, float]:
        """
        The action as a float64 array and its squared norm.

        :raises ValueError: for a wrong shape or a NaN/inf entry (which must never reach the simulator)
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self._action_shape:
            raise ValueError(f"{type(self).__name__}: action must have shape {self._action_shape}, got {a.shape}")
        squared_norm = float(a @ a)
        # One dot product catches NaN and inf; the full check runs only when it is not finite.
        if not math.isfinite(squared_norm) and not np.isfinite(a).all():
            raise ValueError(f"{type(self).__name__}: action contains NaN or infinite values: {a}")
        return a, squared_norm

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:  # type: ignore[override]
        a, squared_norm = self.check_action(action)
        self._ctrl[:] = a
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._step_count += 1
        # MuJoCo warns (and resets the data) when the state diverges: end the episode, don't crash.
        if any(w.number for w in self._warnings):
            obs = np.nan_to_num(self._get_obs())
            return obs, 0.0, False, True, {"is_success": False, "physics_unstable": True, "arm_contact": False}
        obs = self._get_obs()
        # Potential terms are paid as their change: the return of an episode that ends early (a failure
        # terminates) is not raised by ending it, as it would be with per-step distance penalties.
        potentials = self._potentials()
        terms = {key: value - self._last_potentials[key] for key, value in potentials.items()}
        self._last_potentials = potentials
        events, terminated, success = self._evaluate()
        terms.update(events)
        terms["reward_ctrl"] = -self._ctrl_cost_weight * squared_norm
        reward = sum(terms.values())
        info: dict[str, Any] = {
            **terms,
            "is_success": success,
            "arm_contact": bool(self.data.sensordata[self._contact_adr["arm_contact"]] > 0),
            "physics_unstable": False,
        }
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def _get_reset_info(self) -> dict[str, Any]:
        return {"is_success": False}

    # ----- task interface -----
    def _reset_task(self) -> None:
        """Adjust the start state after the standard reset (e.g. put the block in the hand)."""

    def _potentials(self) -> dict[str, float]:
        """The potential reward terms Phi of the current state (no side effects); the reward pays their change."""
        return {}

    def _evaluate(self) -> tuple[dict[str, float], bool, bool]:
        """Per-step reward terms (without the control penalty), whether the episode failed, whether it succeeded."""
        raise NotImplementedError
