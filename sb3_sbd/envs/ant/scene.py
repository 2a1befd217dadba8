"""
The Ant scene, built in ``mujoco.MjSpec`` from the numbers of the reference implementation
(``clvrai/coordination``, ``env/assets/xml/ant_forward.xml`` and ``ant_push.xml``): one or two of gym's
four-legged ants at density 50 (9.11 kg each, gear 150), a free box of one or two 5 kg parts, and an
optional goal marker of the box's shape.

Every geom keeps MuJoCo's default collision masks (``contype = conaffinity = 1``), as the reference's do:
ants touch the floor, the box, each other and (away from their own hips) themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

TIMESTEP = 0.01
#: physics steps per env step: 0.05 s, 20 Hz
FRAME_SKIP = 5

ANT_DENSITY = 50.0
GEAR = 150.0
TORSO_RADIUS = 0.25
LEG_RADIUS = 0.08
#: length (floor plane, along the leg's diagonal) of the torso-to-hip, hip-to-ankle and ankle-to-foot segments
LEG_SEGMENTS = (0.2, 0.2, 0.4)
HIP_RANGE = np.deg2rad((-30.0, 30.0))
JOINT_ARMATURE = 1.0
JOINT_DAMPING = 1.0
GEOM_FRICTION = (1.0, 0.5, 0.5)
GEOM_MARGIN = 0.01

#: The four legs in model order: (index, diagonal in the floor plane, ankle axis, ankle range in degrees). The
#: axes and signs are the reference's, so that joint angles and actions mean what they mean there.
LEGS = (
    (1, (1.0, 1.0), (-1.0, 1.0, 0.0), (30.0, 70.0)),
    (2, (-1.0, 1.0), (1.0, 1.0, 0.0), (-70.0, -30.0)),
    (3, (-1.0, -1.0), (-1.0, 1.0, 0.0), (-70.0, -30.0)),
    (4, (1.0, -1.0), (1.0, 1.0, 0.0), (30.0, 70.0)),
)
#: motor order (the reference's, gym's): back right leg first
ACTUATED_JOINTS = ("hip_4", "ankle_4", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3")
#: hinge angles of the standing pose, in model order (hip_1, ankle_1, ..., hip_4, ankle_4)
STANDING_HINGES = (0.0, 1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0)
#: torso height at reset (the reference sets it after adding the start noise)
START_HEIGHT = 0.58

#: half-sizes (x, y, z) of one part of the box; two parts side by side along y make the 1.6 x 8.0 x 1.6 m box
BOX_PART_HALF_SIZE = (0.8, 2.0, 0.8)
BOX_PART_MASS = 5.0
#: the box parts' friction; MuJoCo takes the larger of two geoms' frictions, so against the floor (1) and the
#: ants (1) it is 1 in effect, in the reference as here
BOX_FRICTION = (0.2, 0.5, 0.5)
#: height of the box centre at reset (the reference's; at rest it settles about 1 cm higher, on the contact margin)
BOX_START_Z = 0.8
#: half-sizes of one part of the goal marker (the reference's: 5 cm lower than the box part)
GOAL_PART_HALF_SIZE = (0.8, 2.0, 0.75)

FLOOR_HALF_SIZE = 20.0


def ant_prefix(index: int) -> str:
    """Name prefix of the elements of ant ``index`` in the compiled model."""
    return f"ant{index}_"


def part_offsets(n_parts: int) -> np.ndarray:
    """Offsets (box frame) of the part centres: part 0 on the +y side, side by side along y."""
    width = 2 * BOX_PART_HALF_SIZE[1]
    return np.array([[0.0, ((n_parts - 1) / 2 - k) * width, 0.0] for k in range(n_parts)])


def build_scene(n_ants: int, n_box_parts: int, with_goal: bool) -> mujoco.MjSpec:
    """
    The scene as an uncompiled ``MjSpec``: floor, lights and options once, ``n_ants`` ants (prefixes ``ant0_``,
    ``ant1_`` ...), a free body ``"box"`` made of ``n_box_parts`` geoms ``"box_part<k>"``, and with ``with_goal`` a
    mocap body ``"goal"`` of geoms ``"goal_part<k>"`` that collide with nothing.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "ant_scene"
    spec.compiler.degree = False
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    geom = spec.default.geom
    geom.condim = 3
    geom.density = ANT_DENSITY
    geom.friction = GEOM_FRICTION
    geom.margin = GEOM_MARGIN
    _add_looks(spec)

    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[FLOOR_HALF_SIZE, FLOOR_HALF_SIZE, 1.0], material="grid"
    )
    for pos in ((2.16, 2.0, 8.0), (-4.84, -6.0, 8.0)):
        spec.worldbody.add_light(pos=pos, dir=[0.0, -0.14834, -0.988936], castshadow=False, diffuse=[0.9, 0.9, 0.9])
    for i in range(n_ants):
        _add_ant(spec, ant_prefix(i), y=(n_ants - 1) / 2 * 4.0 - 4.0 * i)

    box = spec.worldbody.add_body(name="box", pos=[0.0, 0.0, BOX_START_Z])
    box.add_freejoint(name="box_root")
    for k, offset in enumerate(part_offsets(n_box_parts)):
        box.add_geom(
            name=f"box_part{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(BOX_PART_HALF_SIZE),
            pos=offset.tolist(),
            mass=BOX_PART_MASS,
            friction=list(BOX_FRICTION),
            rgba=[0.8, 0.2, 0.2, 1.0],
        )
    if with_goal:
        goal = spec.worldbody.add_body(name="goal", pos=[0.0, 0.0, BOX_START_Z], mocap=True)
        for k, offset in enumerate(part_offsets(n_box_parts)):
            goal.add_geom(
                name=f"goal_part{k}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(GOAL_PART_HALF_SIZE),
                pos=offset.tolist(),
                rgba=[0.2, 0.8, 0.2, 0.5],
                contype=0,
                conaffinity=0,
                group=1,
            )
    return spec


def _add_looks(spec: mujoco.MjSpec) -> None:
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.5, 0.5, 0.5],
        rgb2=[0.7, 0.7, 0.7],
        width=300,
        height=300,
    )
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.556, 0.705, 0.960],
        rgb2=[0.556, 0.705, 0.960],
        width=64,
        height=64,
    )
    grid = spec.add_material(name="grid", texrepeat=[10.0, 10.0], reflectance=0.1)
    grid.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.add_material(name="ant", rgba=[0.7, 0.5, 0.3, 1.0])
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.headlight.diffuse = [0.8, 0.8, 0.8]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]


def _capsule(body: mujoco.MjsBody, name: str, length: np.ndarray) -> None:
    """A leg capsule from the body's origin along ``length`` (x, y)."""
    body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[LEG_RADIUS, 0, 0], fromto=[0, 0, 0, *length, 0], material="ant"
    )


def _add_segment(
    parent: mujoco.MjsBody, name: str, pos: np.ndarray, joint: str, axis: list[float], joint_range: np.ndarray
) -> mujoco.MjsBody:
    """A leg body at ``pos`` (x, y) of its parent, on a hinge with the ant's armature and damping."""
    body = parent.add_body(name=name, pos=[*pos, 0.0])
    body.add_joint(
        name=joint,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=axis,
        range=joint_range,
        armature=JOINT_ARMATURE,
        damping=JOINT_DAMPING,
    )
    return body


def _add_ant(spec: mujoco.MjSpec, prefix: str, y: float) -> None:
    """One ant: a torso sphere on a free joint, four legs of three capsules with a hip and an ankle hinge, 8 motors."""
    torso = spec.worldbody.add_body(name=f"{prefix}torso", pos=[0.0, y, START_HEIGHT])
    torso.add_freejoint(name=f"{prefix}root")
    torso.add_geom(name=f"{prefix}torso_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[TORSO_RADIUS, 0, 0], material="ant")
    for index, diagonal, ankle_axis, ankle_range in LEGS:
        hip_len, thigh_len, shin_len = (np.array(diagonal) * length for length in LEG_SEGMENTS)
        # the torso-to-hip capsule is rigidly part of the torso (the reference puts it in a body without joints)
        _capsule(torso, f"{prefix}aux_{index}_geom", hip_len)
        thigh = _add_segment(torso, f"{prefix}leg_{index}", hip_len, f"{prefix}hip_{index}", [0, 0, 1], HIP_RANGE)
        _capsule(thigh, f"{prefix}leg_{index}_geom", thigh_len)
        shin = _add_segment(
            thigh, f"{prefix}shin_{index}", thigh_len, f"{prefix}ankle_{index}", list(ankle_axis), np.deg2rad(ankle_range)
        )
        _capsule(shin, f"{prefix}ankle_{index}_geom", shin_len)
    for joint in ACTUATED_JOINTS:
        spec.add_actuator(
            name=f"{prefix}{joint}",
            target=f"{prefix}{joint}",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gear=[GEAR, 0, 0, 0, 0, 0],
            ctrlrange=[-1.0, 1.0],
            ctrllimited=True,
        )


@dataclass(frozen=True)
class AntHandle:
    """
    Where one ant lives in the compiled model.

    :param qpos: the ant's 15 ``qpos`` indices (torso x, y, z, quaternion w, x, y, z, 8 hinge angles)
    :param dof: the ant's 14 ``qvel`` / ``qacc`` indices
    :param actuators: the ant's 8 actuator indices, in ``ACTUATED_JOINTS`` order
    :param torso: body id of the torso
    """

    qpos: np.ndarray
    dof: np.ndarray
    actuators: np.ndarray
    torso: int

    @classmethod
    def find(cls, model: mujoco.MjModel, index: int) -> AntHandle:
        """The handle of ant ``index``; its joints are contiguous, the free root joint first."""
        prefix = ant_prefix(index)
        root = model.joint(prefix + "root")
        qpos = np.arange(root.qposadr[0], root.qposadr[0] + 15)
        dof = np.arange(root.dofadr[0], root.dofadr[0] + 14)
        actuators = np.array([model.actuator(prefix + joint).id for joint in ACTUATED_JOINTS])
        return cls(qpos, dof, actuators, model.body(prefix + "torso").id)

    def position(self, data: mujoco.MjData) -> np.ndarray:
        """Torso centre (x, y, z)."""
        return data.xpos[self.torso].copy()

    def height(self, data: mujoco.MjData) -> float:
        return float(data.qpos[self.qpos[2]])

    def upright(self, data: mujoco.MjData) -> float:
        """Cosine between the torso's up axis and the world's z axis."""
        return float(data.xmat[self.torso][8])

    def features(self, data: mujoco.MjData) -> np.ndarray:
        """The reference's 41 features: ``qpos[2:15]``, ``qvel[:14]``, ``qacc[:14]`` of this ant."""
        return np.concatenate([data.qpos[self.qpos[2:]], data.qvel[self.dof], data.qacc[self.dof]])

    def write_start(self, qpos: np.ndarray, xy: np.ndarray, noise: np.ndarray) -> None:
        """
        Write the reference's start pose of this ant into a full ``qpos`` (changed in place): the standing pose at
        ``xy`` plus ``noise`` (15 values) on its other coordinates, the quaternion then normalised, and the torso
        height set to ``START_HEIGHT`` after the noise.
        """
        pose = np.concatenate([[0.0, 0.0, START_HEIGHT, 1.0, 0.0, 0.0, 0.0], STANDING_HINGES]) + noise
        pose[:3] = *xy, START_HEIGHT
        pose[3:7] /= np.linalg.norm(pose[3:7])
        qpos[self.qpos] = pose
