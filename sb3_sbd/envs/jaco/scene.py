"""
The two-arm Jaco scene of the paper's reference implementation, built with ``mujoco.MjSpec``.

Two 6-DoF Kinova Jaco arms (the 55-degree wrist) with three single-link fingers hang from mounts above a
table. The kinematic chain, inertials, joint axes, ranges and references, the actuator gears, the joint
damping and armature, the geom margin, the contact classes, the solver options, the table and the
objects are the reference's published numbers (``clvrai/coordination``: ``env/assets/xml/common/
jaco_r.xml``, ``two_jaco_macros.xml``, ``two_jaco_actuator.xml``, ``two_jaco_arena.xml`` and the task
files ``two_jaco_*.xml``). The link shapes are boxes and capsules sized to the convex hulls of the
reference's link meshes (MuJoCo collides a mesh through its convex hull); the meshes themselves are
not used (docs/envs_jaco.md says why dm_control's Jaco meshes do not fit this chain).

Names: bodies ``{arm}_base``, ``{arm}_link_1`` ... ``{arm}_link_5``, ``{arm}_hand``, ``{arm}_finger_1..3``;
joints and their motors ``{arm}_joint_1..6``, ``{arm}_finger_1..3``; the grip-centre site ``{arm}_grip``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

ARMS = ("right", "left")
#: where each arm's base hangs (the reference's ``jaco_r`` / ``jaco_l`` bodies); observations are relative to it
MOUNTS = {"right": (-0.16, -0.16, 1.2), "left": (-0.16, 0.24, 1.2)}
ARM_JOINTS = tuple(f"joint_{i}" for i in range(1, 7))
FINGER_JOINTS = tuple(f"finger_{i}" for i in (1, 2, 3))
ROBOT_JOINTS = ARM_JOINTS + FINGER_JOINTS
#: motor gears (N m at ctrl 1): the six arm joints, then the three fingers
GEARS = (15.0, 15.0, 10.0, 10.0, 10.0, 2.0, 10.0, 10.0, 10.0)
#: the reference's start posture (its joint convention, joint 5 about its reference -2.8)
START_POSTURE = (-0.11, 0.03, 0.15, 0.38, -0.12, 0.0, 0.0, 0.0, 0.0)
#: index of joint 2 in an arm's actuators; an idle arm gets ``IDLE_JOINT_2_CTRL`` on it, as in the reference
IDLE_JOINT_2 = 1
IDLE_JOINT_2_CTRL = -0.5

TIMESTEP = 0.002
TABLE_CENTER = (0.16, 0.0, 0.4)
TABLE_HALF_SIZE = (0.8, 0.8, 0.4)
TABLE_TOP_Z = TABLE_CENTER[2] + TABLE_HALF_SIZE[2]
#: the nominal object centre height of every task (the reference's ``init_pos_*[-1]``)
OBJECT_Z = 0.86
#: each object's start height (all at the reference's 0.86)
REST_HEIGHT = dict.fromkeys(("block", "container", "bar"), OBJECT_Z)
#: nominal object positions in front of each arm (the reference's ``init_pos_r`` / ``init_pos_l``)
OBJECT_XY = {"right": (0.3, -0.2), "left": (0.3, 0.2)}
BAR_XY = (0.3, 0.0)

BLOCK_HALF_SIZE = (0.02, 0.06, 0.06)
BLOCK_MASS = 0.216
OBJECT_INERTIA = (0.0001296, 0.0001296, 0.0001296)  # the reference's, for every object
BAR_MASS = 0.432
BAR_END_OFFSET = 0.195  # the bar's end pieces (``bar_left`` / ``bar_right``) from its centre
BAR_CENTRE_HALF_SIZE = (0.02, 0.135, 0.06)
CONTAINER_MASS = 1.0
CONTAINER_HALF_WIDTH = 0.13  # outside
CONTAINER_FRICTION = (0.05, 0.005, 0.0001)
OBJECT_FRICTION = (1.0, 1.0, 0.0001)

AGENT_OBS_DIM = 44  # arm 18 (9 positions, 9 velocities), hand 13, object 13
AGENT_ACTION_DIM = 9
VELOCITY_CLIP = 30.0


class Link(NamedTuple):
    """One body of the arm chain, in its parent's frame (the reference's numbers)."""

    name: str
    parent: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    axis: tuple[float, float, float]
    range: tuple[float, float]
    ref: float
    inertial: tuple[tuple[float, float, float], tuple[float, float, float, float], float, tuple[float, float, float]]


_WRIST = ((0.00914824, 4.53141e-08, -0.0370941), (0.971237, -1.92989e-05, -0.238115, 3.23646e-05), 0.227408,
          (0.000176463, 0.00017225, 0.000108303))  # fmt: skip
_FINGER = ((0.0485761, -0.000715511, 2.09499e-08), (0.507589, 0.507348, 0.492543, 0.492294), 0.0379077,
           (4.00709e-05, 4.00528e-05, 2.156e-06))  # fmt: skip
_LIMIT = 0.698132
#: the base's inertial (the base is fixed to its mount)
BASE_INERTIAL = ((-3.14012e-08, 0.000451919, 0.0770704), (1.0, -0.000920048, 6.51183e-06, 5.62643e-05), 0.787504,
                 (0.00187445, 0.00186316, 0.000676952))  # fmt: skip
#: the chain below the base: joints 1-6 then the three fingers (all hinges)
CHAIN = (
    Link("link_1", "base", (0, 0, 0.1535), (0, 0, 1, 0), (0, 0, -1), (-0.5, 0.5), 0.0,
         ((-1.14317e-06, 0.0102141, -0.0637045), (0.702792, 0.0778988, -0.0778994, 0.702813), 0.613151,
          (0.00149348, 0.00144012, 0.000401632))),
    Link("link_2", "link_1", (0, 0, -0.1185), (0, 0, 0.707107, 0.707107), (0, 0, 1), (-1.5, 0.7), 0.0,
         ((0.206657, -1.55187e-07, -0.030675), (8.97411e-06, 0.707331, 5.06696e-06, 0.706883), 1.85031,
          (0.0402753, 0.0398125, 0.00121953))),
    Link("link_3", "link_2", (0.41, 0, 0), (0, 0.707107, 0.707107, 0), (0, 0, -1), (-_LIMIT, _LIMIT), 0.0,
         ((0.0847979, -1.18469e-07, -0.020283), (2.33799e-05, 0.694869, 1.96996e-05, 0.719136), 0.70372,
          (0.00386732, 0.00373181, 0.000358773))),
    Link("link_4", "link_3", (0.207, 0, -0.01125), (0, 0.707107, 0, -0.707107), (0, 0, -1), (-_LIMIT, _LIMIT), 0.0,
         _WRIST),
    Link("link_5", "link_4", (0.0343, 0, -0.06588), (0.887011, 0, -0.461749, 0), (0, 0, -1), (-_LIMIT, _LIMIT), -2.8,
         _WRIST),
    Link("hand", "link_5", (0.0343, 0, -0.06588), (0.627211, -0.326506, -0.326506, 0.627211), (0, 0, -1),
         (-_LIMIT, _LIMIT), 0.0,
         ((0.0036132, -6.2241e-05, -0.0583749), (0.669114, -0.237618, -0.23799, 0.66271), 0.58074,
          (0.000817146, 0.000671192, 0.000606807))),
    Link("finger_1", "hand", (-0.03978, 0, -0.10071), (-0.414818, -0.329751, -0.663854, 0.52772), (0, 0, 1),
         (0.0, _LIMIT), 0.0, _FINGER),
    Link("finger_2", "hand", (0.03569, -0.0216, -0.10071), (0.625248, -0.567602, 0.434845, 0.312735), (0, 0, 1),
         (0.0, _LIMIT), 0.0, _FINGER),
    Link("finger_3", "hand", (0.03569, 0.0216, -0.10071), (0.561254, -0.620653, 0.321748, 0.443014), (0, 0, 1),
         (0.0, _LIMIT), 0.0, _FINGER),
)  # fmt: skip
JOINT_OF = dict(zip((link.name for link in CHAIN), ROBOT_JOINTS, strict=True))


def grip_offset() -> np.ndarray:
    """
    The grip centre in the hand frame: the reference's ``base - 0.75 (h - base)`` with ``base = 0.5 f1 +
    0.25 f2 + 0.25 f3`` (finger and hand body positions). The fingers turn about their own origins, so
    this is a fixed point of the hand.
    """
    fingers = [np.array(link.pos) for link in CHAIN if link.name.startswith("finger")]
    base = 0.5 * fingers[0] + 0.25 * fingers[1] + 0.25 * fingers[2]
    return base - 0.75 * (np.zeros(3) - base)


_BOX = mujoco.mjtGeom.mjGEOM_BOX
_CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
# Collision shapes: boxes and capsules sized to the convex hulls of the reference's link meshes (body frames).
_LINK_GEOMS: dict[str, tuple[dict, ...]] = {
    "base": ({"type": _CAPSULE, "fromto": [0, 0, -0.25, 0, 0, 0], "size": [0.045, 0, 0]},
             {"type": _CAPSULE, "fromto": [0, 0, 0.042, 0, 0, 0.112], "size": [0.042, 0, 0]}),
    "link_1": ({"type": _CAPSULE, "fromto": [0, 0, -0.042, 0, 0, -0.116], "size": [0.042, 0, 0]},),
    "link_2": ({"type": _BOX, "pos": [0.205, 0, -0.0276], "size": [0.246, 0.0413, 0.0276]},),
    "link_3": ({"type": _BOX, "pos": [0.083, 0, -0.0128], "size": [0.124, 0.0413, 0.0328]},),
    "link_4": ({"type": _CAPSULE, "fromto": [0, 0, -0.0315, 0.0274, 0, -0.0602], "size": [0.0315, 0, 0]},),
    "link_5": ({"type": _CAPSULE, "fromto": [0, 0, -0.0315, 0.0274, 0, -0.0602], "size": [0.0315, 0, 0]},),
    "hand": ({"type": _BOX, "pos": [0, 0, -0.0735], "size": [0.052, 0.042, 0.0375]},
             {"type": _CAPSULE, "fromto": [0, 0, -0.0315, 0, 0, -0.045], "size": [0.0315, 0, 0]}),
    # A finger is a straight bar along its x axis, its inner (+y) face receding over the last 4 cm.
    "finger": ({"type": _BOX, "pos": [0.035, -0.0002, 0], "size": [0.04, 0.0108, 0.0095]},
               {"type": _BOX, "pos": [0.0944, -0.0035, 0], "size": [0.0194, 0.0075, 0.0095]}),
}  # fmt: skip
_ARM_RGBA = {"right": (0.2, 0.2, 0.2, 1.0), "left": (0.8, 0.8, 0.8, 1.0)}
_FINGER_RGBA = (0.55, 0.55, 0.6, 1.0)


def _set_inertial(body: mujoco.MjsBody, inertial: tuple) -> None:
    pos, quat, mass, diag = inertial
    body.explicitinertial = True
    body.ipos, body.iquat, body.mass, body.inertia = list(pos), list(quat), mass, list(diag)


def _add_geoms(body: mujoco.MjsBody, shapes: tuple[dict, ...], name: str, finger: bool, rgba: Sequence[float]) -> None:
    for i, shape in enumerate(shapes):
        # Arm links: contype 1 / conaffinity 0 (they touch fingers, table and objects, never each other);
        # fingers: conaffinity 1 as well (the reference's contact classes).
        body.add_geom(name=f"{name}_{i}", contype=1, conaffinity=1 if finger else 0, margin=0.001, rgba=list(rgba), **shape)


def add_arm(spec: mujoco.MjSpec, arm: str) -> None:
    """Add one arm (bodies, joints, motors, grip site) hanging from its mount."""
    world = spec.worldbody
    bodies = {"base": world.add_body(name=f"{arm}_base", pos=list(MOUNTS[arm]))}
    _set_inertial(bodies["base"], BASE_INERTIAL)
    _add_geoms(bodies["base"], _LINK_GEOMS["base"], f"{arm}_base", False, _ARM_RGBA[arm])
    for link in CHAIN:
        body = bodies[link.parent].add_body(name=f"{arm}_{link.name}", pos=list(link.pos), quat=list(link.quat))
        bodies[link.name] = body
        _set_inertial(body, link.inertial)
        body.add_joint(
            name=f"{arm}_{JOINT_OF[link.name]}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(link.axis),
            range=list(link.range), limited=mujoco.mjtLimited.mjLIMITED_TRUE, ref=link.ref, damping=0.5,
            armature=0.01,
        )  # fmt: skip
        finger = link.name.startswith("finger")
        shapes = _LINK_GEOMS["finger" if finger else link.name]
        _add_geoms(body, shapes, f"{arm}_{link.name}", finger, _FINGER_RGBA if finger else _ARM_RGBA[arm])
    bodies["hand"].add_site(name=f"{arm}_grip", pos=grip_offset().tolist(), size=[0.008, 0, 0], group=4)
    for joint, gear in zip(ROBOT_JOINTS, GEARS, strict=True):
        spec.add_actuator(
            name=f"{arm}_{joint}", target=f"{arm}_{joint}", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[gear, 0, 0, 0, 0, 0],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE, ctrlrange=[-1.0, 1.0],
        )  # fmt: skip


def _object_body(world: mujoco.MjsBody, name: str, pos: Sequence[float], mass: float) -> mujoco.MjsBody:
    body = world.add_body(name=name, pos=list(pos))
    body.add_freejoint(name=name)
    _set_inertial(body, ((0, 0, 0), (1, 0, 0, 0), mass, OBJECT_INERTIA))
    return body


def add_block(world: mujoco.MjsBody, pos: Sequence[float]) -> None:
    """The pick object: a 4 x 12 x 12 cm box of 0.216 kg, friction 1 (its thin side along x)."""
    body = _object_body(world, "block", pos, BLOCK_MASS)
    body.add_geom(name="block", type=_BOX, size=list(BLOCK_HALF_SIZE), friction=list(OBJECT_FRICTION),
                  margin=0.001, rgba=[0.85, 0.7, 0.45, 1])  # fmt: skip


def add_container(world: mujoco.MjsBody, pos: Sequence[float]) -> None:
    """
    The push tray: a 22 x 22 cm floor (two 1 cm plates) inside 6 cm walls, 0.26 m outside, 1 kg,
    friction 0.05, and the reference's hidden 4 cm collision cube at its centre (``container_centre``).
    The body origin is 6 cm above the tray's bottom (the walls' top).
    """
    body = _object_body(world, "container", pos, CONTAINER_MASS)
    rgba = [0.45, 0.3, 0.2, 1]
    plates = (("container_inside", [0.11, 0.11, 0.005], [0, 0, -0.045]),
              ("container_base", [0.11, 0.11, 0.005], [0, 0, -0.055]),
              ("container_front", [0.01, 0.13, 0.03], [0.12, 0, -0.03]),
              ("container_back", [0.01, 0.13, 0.03], [-0.12, 0, -0.03]),
              ("container_left", [0.11, 0.01, 0.03], [0, 0.12, -0.03]),
              ("container_right", [0.11, 0.01, 0.03], [0, -0.12, -0.03]))  # fmt: skip
    for name, size, offset in plates:
        body.add_geom(name=name, type=_BOX, size=size, pos=offset, friction=list(CONTAINER_FRICTION), margin=0.001, rgba=rgba)
    body.add_geom(name="container_centre", type=_BOX, size=[0.02, 0.02, 0.02], contype=1, conaffinity=0,
                  friction=list(CONTAINER_FRICTION), margin=0.001, rgba=[0, 0, 0, 0], group=3)  # fmt: skip


def add_bar(world: mujoco.MjsBody, pos: Sequence[float]) -> None:
    """The bar of Bar-Moving: a 4 x 51 x 12 cm slab of 0.432 kg, its end pieces ``bar_right`` / ``bar_left``."""
    body = _object_body(world, "bar", pos, BAR_MASS)
    pieces = (("bar_right", list(BLOCK_HALF_SIZE), [0, -BAR_END_OFFSET, 0], [0.45, 0.3, 0.2, 1]),
              ("bar", list(BAR_CENTRE_HALF_SIZE), [0, 0, 0], [0.85, 0.7, 0.45, 1]),
              ("bar_left", list(BLOCK_HALF_SIZE), [0, BAR_END_OFFSET, 0], [0.45, 0.3, 0.2, 1]))  # fmt: skip
    for name, size, offset, rgba in pieces:
        body.add_geom(name=name, type=_BOX, size=size, pos=offset, friction=list(OBJECT_FRICTION), margin=0.001, rgba=rgba)


_OBJECTS = {"block": add_block, "container": add_container, "bar": add_bar}
_CONTACT_OBJ = {"subtree": mujoco.mjtObj.mjOBJ_XBODY, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}
#: (kind1, name1, kind2, name2) of a contact counter; kinds "subtree", "body" or "geom"
ContactPair = tuple[str, str, str, str]


def _add_contact_sensor(spec: mujoco.MjSpec, name: str, pair: ContactPair) -> None:
    kind1, name1, kind2, name2 = pair
    spec.add_sensor(
        name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=_CONTACT_OBJ[kind1], objname=name1,
        reftype=_CONTACT_OBJ[kind2], refname=name2,
        # data "found" (bit 0), reduce "netforce" (3), one slot: the value is the number of contacts.
        intprm=[1, 3, 1],
    )  # fmt: skip


def build_scene(objects: Mapping[str, Sequence[float]], contacts: Mapping[str, ContactPair] | None = None) -> mujoco.MjModel:
    """
    Compile the two-arm scene with the task's objects.

    Sensors, in this order: per arm the hand's linear and angular velocity (world frame; 6 values from
    ``sensordata[6 i]``, right arm first), then ``arm_contact`` (contacts between the two robots' moving
    bodies), then the task's contact counters in the given order.

    :param objects: ``"block"``, ``"container"`` and/or ``"bar"``, each with its start position
    :param contacts: contact counters, ``name -> (kind1, name1, kind2, name2)``
    :return: the compiled model; its home keyframe holds both arms in :data:`START_POSTURE`
    """
    spec = mujoco.MjSpec()
    spec.modelname = "two_jaco"
    spec.compiler.degree = False  # ranges and references in radians, as the reference's files
    spec.option.timestep = TIMESTEP
    spec.option.gravity = [0.0, 0.0, -9.8]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 20.0
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.stat.center = [0.15, 0.04, 1.0]
    spec.stat.extent = 1.2
    spec.add_texture(
        name="skybox", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.56, 0.7, 0.96], rgb2=[0.3, 0.4, 0.6], width=256, height=256,
    )  # fmt: skip
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.95, 0.95, 0.95], rgb2=[0.85, 0.85, 0.85], width=300, height=300,
    )  # fmt: skip
    grid = spec.add_material(name="table", texrepeat=[8, 8])
    grid.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"

    world = spec.worldbody
    world.add_light(pos=[0, 0, 5], dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8], castshadow=False)
    world.add_light(pos=[1.5, 0, 2.5], dir=[-0.5, 0, -1], diffuse=[0.3, 0.3, 0.3])
    world.add_camera(name="front", pos=[1.5, 0, 1.45], quat=[0.56, 0.43, 0.43, 0.56])
    world.add_geom(name="table", type=_BOX, size=list(TABLE_HALF_SIZE), pos=list(TABLE_CENTER), margin=0.001,
                   material="table")  # fmt: skip
    for arm in ARMS:
        add_arm(spec, arm)
    for name, pos in objects.items():
        _OBJECTS[name](world, pos)
    for arm in ARMS:
        for kind in (mujoco.mjtSensor.mjSENS_FRAMELINVEL, mujoco.mjtSensor.mjSENS_FRAMEANGVEL):
            spec.add_sensor(type=kind, objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=f"{arm}_hand")
    _add_contact_sensor(spec, "arm_contact", ("subtree", "right_link_1", "subtree", "left_link_1"))
    for name, pair in (contacts or {}).items():
        _add_contact_sensor(spec, name, pair)
    spec.add_key(name="home")
    model = spec.compile()
    home = model.qpos0.copy()
    for arm in ARMS:
        for joint, value in zip(ROBOT_JOINTS, START_POSTURE, strict=True):
            home[model.joint(f"{arm}_{joint}").qposadr[0]] = value
    model.key_qpos[0] = home
    return model


def finger_contacts(arm: str, geom: str) -> dict[str, ContactPair]:
    """Contact counters ``finger_1..3`` between each finger of ``arm`` and an object geom."""
    return {f"finger_{i}": ("subtree", f"{arm}_finger_{i}", "geom", geom) for i in (1, 2, 3)}
