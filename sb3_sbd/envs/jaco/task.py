"""What every Jaco task shares: the scene, the agents and their observations, the start state, the idle arm."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.base import MultiAgentMujocoEnv
from sb3_sbd.envs.jaco import scene

DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "distance": 2.0,
    "azimuth": 180.0,
    "elevation": -25.0,
    "lookat": np.array([0.15, 0.02, 0.95]),
}
#: uniform start noise on every joint position and velocity (the reference's ``init_randomness``)
JOINT_NOISE = 0.005
#: where an agent's observation holds the hand's and the object's positions (from the arm's base): its layout's parts
HAND_POSITION, OBJECT_POSITION = slice(18, 21), slice(31, 34)


def check_arm(arm: str) -> str:
    """Return ``arm`` if it names one of the two arms, else raise ``ValueError``."""
    if arm not in scene.ARMS:
        raise ValueError(f"Unknown arm {arm!r}: expected one of {scene.ARMS}")
    return arm


class Observed(NamedTuple):
    """
    The object an agent observes: position from a body's (or one of its geoms') frame, orientation and
    velocity from the object's free joint.

    :param joint: the object's free joint (and body) name
    :param geom: a geom of the object whose centre is the observed position (``None``: the body's origin)
    """

    joint: str
    geom: str | None = None


class JacoTaskEnv(MultiAgentMujocoEnv):
    """
    Base of the Jaco tasks: two arms over a table (:mod:`sb3_sbd.envs.jaco.scene`), one agent per driven arm.

    An agent's observation (44, the reference's ``{arm, hand, object}``): 9 joint positions (6 arm joints,
    3 fingers), 9 joint velocities clipped to +-30, the hand's position relative to the arm's base,
    quaternion, linear and angular velocity (world frame, clipped), the object's position relative to
    the arm's base, quaternion and free-joint velocity (clipped). Action: 9 motor commands per agent in
    [-1, 1] (gears 15, 15, 10, 10, 10, 2 N m on the arm joints, 10 on the fingers). An arm no agent
    drives gets ``-0.5`` on joint 2 and zero elsewhere, as the reference's idle arm.

    Start state: both arms in the reference's posture, uniform noise ``+-0.005`` on every joint position
    and velocity, each object at its nominal position plus a uniform draw in a disk of
    ``object_radius`` and a yaw in ``+-object_yaw``.

    :param arms: the driven arms, right before left (one agent each, in this order)
    :param objects: object name (``"block"``, ``"container"``, ``"bar"``) -> nominal position
    :param observed: what each driven arm observes
    :param contacts: the task's contact counters (see :func:`~sb3_sbd.envs.jaco.scene.build_scene`)
    :param success_reward: the success bonus, paid once
    :param ctrl_cost_weight: weight of ``-w ||a||^2``
    :param object_radius: radius (m) of the disk the objects' start positions are drawn in
    :param object_yaw: half-width (rad) of the objects' start yaw
    :param frame_skip: physics steps (0.002 s) per env step
    :param kwargs: rendering arguments of :class:`~sb3_sbd.envs.base.MultiAgentMujocoEnv`
    """

    def __init__(
        self,
        arms: Sequence[str],
        objects: Mapping[str, Sequence[float]],
        observed: Mapping[str, Observed],
        contacts: Mapping[str, scene.ContactPair] | None,
        success_reward: float,
        ctrl_cost_weight: float,
        object_radius: float,
        object_yaw: float,
        frame_skip: int = 5,
        **kwargs: Any,
    ) -> None:
        if list(arms) not in (["right"], ["left"], ["right", "left"]):
            raise ValueError(f"Driven arms must be one arm or ('right', 'left') in that order, got {arms}")
        self._objects = dict(objects)
        self._object_radius = object_radius
        self._object_yaw = object_yaw
        model = scene.build_scene(objects, contacts)
        d = scene.AGENT_OBS_DIM
        parts = {"hand": HAND_POSITION, "object": OBJECT_POSITION}
        agents = tuple(
            AgentLayout.contiguous(arm, i * d, d, i * scene.AGENT_ACTION_DIM, scene.AGENT_ACTION_DIM, parts)
            for i, arm in enumerate(arms)
        )
        kwargs.setdefault("default_camera_config", DEFAULT_CAMERA_CONFIG)
        super().__init__(model, agents, d * len(agents), frame_skip, success_reward, ctrl_cost_weight, **kwargs)
        m = self.model
        self.init_qpos = m.key_qpos[0].copy()
        self._driven = tuple(arms)
        self._idle = tuple(arm for arm in scene.ARMS if arm not in arms)
        first = m.actuator(f"{arms[0]}_joint_1").id
        self._ctrl = self.data.ctrl[first : first + scene.AGENT_ACTION_DIM * len(arms)]  # a view: no copy per step
        self._robot_qpos = {arm: int(m.joint(f"{arm}_joint_1").qposadr[0]) for arm in scene.ARMS}
        self._robot_dof = {arm: int(m.joint(f"{arm}_joint_1").dofadr[0]) for arm in scene.ARMS}
        self._free_qpos = {name: int(m.joint(name).qposadr[0]) for name in objects}
        self._sensor_adr = {name: int(m.sensor_adr[m.sensor(name).id]) for name in ("arm_contact", *(contacts or {}))}
        self._arm_contact = self.data.sensordata[self._sensor_adr["arm_contact"] :]  # a view
        self._obs_parts = [view for arm in arms for view in self._observation_plan(arm, observed[arm])]
        # The observation is concatenated from views; subtracting this puts positions relative to the arm base.
        self._obs_offset = np.zeros(d * len(arms))
        for i, arm in enumerate(arms):
            agent_offset = self._obs_offset[d * i : d * (i + 1)]  # a view
            agent_offset[HAND_POSITION] = scene.MOUNTS[arm]
            agent_offset[OBJECT_POSITION] = scene.MOUNTS[arm]

    def _observation_plan(self, arm: str, observed: Observed) -> list[np.ndarray]:
        """Views of ``MjData`` whose concatenation is one agent's observation (before the base offset)."""
        m, d = self.model, self.data
        q, v = self._robot_qpos[arm], self._robot_dof[arm]
        hand = m.body(f"{arm}_hand").id
        velocity = 6 * scene.ARMS.index(arm)  # the hand's velocity sensors come first, per arm
        joint = m.joint(observed.joint)
        oq, ov = int(joint.qposadr[0]), int(joint.dofadr[0])
        # the object's position and quaternion: one view of its free joint, or a geom's centre and the joint's quaternion
        free = [d.qpos[oq : oq + 7]]
        pose = free if observed.geom is None else [d.geom_xpos[m.geom(observed.geom).id], d.qpos[oq + 3 : oq + 7]]
        return [
            d.qpos[q : q + 9], d.qvel[v : v + 9], d.xpos[hand], d.xquat[hand], d.sensordata[velocity : velocity + 6],
            *pose, d.qvel[ov : ov + 6],
        ]  # fmt: skip

    # ----------------------------------------------------------------------------------- state helpers
    def contacts(self, name: str) -> int:
        """The number of contacts a contact counter of the task (or ``"arm_contact"``) sees now."""
        return int(self.data.sensordata[self._sensor_adr[name]])

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Views of an object's position and quaternion in ``qpos``."""
        adr = self._free_qpos[name]
        return self.data.qpos[adr : adr + 3], self.data.qpos[adr + 3 : adr + 7]

    # ---------------------------------------------------------------------------------------- MujocoEnv
    def _apply_action(self, action: np.ndarray) -> None:
        self._ctrl[:] = action

    def _reset_task(self) -> None:
        qpos, qvel = self._sample_start()
        self.set_state(qpos, qvel)
        for arm in self._idle:
            self.data.ctrl[self.model.actuator(f"{arm}_joint_2").id] = scene.IDLE_JOINT_2_CTRL
        self._start_task()

    def _sample_start(self) -> tuple[np.ndarray, np.ndarray]:
        """The start state: the posture with joint noise, objects in their start disks."""
        rng, m = self.np_random, self.model
        qpos, qvel = self.init_qpos.copy(), np.zeros(m.nv)
        # Driven arms draw first, so that JacoPick(arm="left") and (arm="right") start alike.
        for arm in (*self._driven, *self._idle):
            q, v = self._robot_qpos[arm], self._robot_dof[arm]
            qpos[q : q + 9] += rng.uniform(-JOINT_NOISE, JOINT_NOISE, size=9)
            qvel[v : v + 9] = rng.uniform(-JOINT_NOISE, JOINT_NOISE, size=9)
        for name, nominal in self._objects.items():
            q, v = self._free_qpos[name], int(m.joint(name).dofadr[0])
            r, angle = self._object_radius * math.sqrt(rng.random()), 2.0 * math.pi * rng.random()
            yaw = rng.uniform(-self._object_yaw, self._object_yaw)
            qpos[q : q + 7] = [nominal[0] + r * math.cos(angle), nominal[1] + r * math.sin(angle), nominal[2],
                               math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]  # fmt: skip
            qvel[v : v + 6] = rng.uniform(-JOINT_NOISE, JOINT_NOISE, size=6)
        return qpos, qvel

    def _velocity_noise(self) -> np.ndarray:
        """Uniform joint-velocity noise, drawn per arm (driven arms first), then per object."""
        rng, m = self.np_random, self.model
        qvel = np.zeros(m.nv)
        for arm in (*self._driven, *self._idle):
            v = self._robot_dof[arm]
            qvel[v : v + 9] = rng.uniform(-JOINT_NOISE, JOINT_NOISE, size=9)
        for name in self._objects:
            v = int(m.joint(name).dofadr[0])
            qvel[v : v + 6] = rng.uniform(-JOINT_NOISE, JOINT_NOISE, size=6)
        return qvel

    def _start_task(self) -> None:
        """Reset the task's counters and record its start measurements (the start state is set)."""

    def _get_obs(self) -> np.ndarray:
        obs = np.concatenate(self._obs_parts)
        obs -= self._obs_offset
        # only velocities can reach the clip; positions, angles and quaternions stay far inside it
        np.minimum(obs, scene.VELOCITY_CLIP, out=obs)
        return np.maximum(obs, -scene.VELOCITY_CLIP, out=obs)

    def _diagnostics(self) -> dict[str, Any]:
        return {"arm_contact": self.arm_contact()}

    def arm_contact(self) -> bool:
        """Whether the two robots touch each other now."""
        return bool(self._arm_contact[0] > 0)


def grip_position(env: JacoTaskEnv, arm: str) -> np.ndarray:
    """A view of ``arm``'s grip-centre position (world frame)."""
    return env.data.site_xpos[env.model.site(f"{arm}_grip").id]
