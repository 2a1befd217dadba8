"""
The two-arm Jaco scene: two of dm_control's Kinova Jaco arms (with the three-finger hand) hanging over a
table, plus the task's objects, built with ``mujoco.MjSpec``.

dm_control's model files are read from the installed package at run time (they are not copied). The
arms get what dm_control's model lacks for torque control: motors with the real Jaco's torque limits,
gravity compensation, a grip-centre site, and sensors laid out exactly like an agent's observation, so
that the observation is one slice of ``MjData.sensordata``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import dm_control
import mujoco
import numpy as np

KINOVA_DIR = Path(dm_control.__file__).parent / "third_party" / "kinova"
ARM_XML = KINOVA_DIR / "jaco_arm.xml"
HAND_XML = KINOVA_DIR / "jaco_hand.xml"

ARMS = ("right", "left")
ARM_BASES = {"right": (-0.16, -0.16, 1.2), "left": (-0.16, 0.24, 1.2)}
TABLE_TOP_Z = 0.82
TABLE_HALF_SIZE = 0.8

ARM_JOINTS = tuple(f"joint_{i}" for i in range(1, 7))
FINGER_JOINTS = tuple(f"hand_finger_{i}" for i in range(1, 4))
ROBOT_JOINTS = ARM_JOINTS + FINGER_JOINTS
# Peak torques of the real Jaco (N m): big joints, wrist joints, fingers. The actuator gear is the
# limit, so an action in [-1, 1] is a fraction of the peak torque.
TORQUE_LIMITS = (30.5, 30.5, 30.5, 6.8, 6.8, 6.8, 5.0, 5.0, 5.0)

# Rotor inertia of the arm joints (kg m^2). dm_control's 4 and 2 cap the hand's acceleration so low
# that no controller within the torque limits can pick the block within the 1 s episode.
ARMATURE = (1.0, 1.0, 1.0, 0.5, 0.5, 0.5)

BLOCK_HALF_SIZE = 0.025
CONTAINER_INNER_HALF = 0.06
CONTAINER_WALL = 0.01
CONTAINER_HEIGHT = 0.05
BAR_HALF_SIZE = (0.022, 0.25, 0.022)
# The bar is observed by each arm at a point 0.2 m from its centre, where that arm grasps it: the same
# place, relative to the arm base, as the block of JacoPick.
BAR_GRASP_OFFSET = 0.2

# Where an arm's object starts, relative to that arm's base (the paper's (0.3, -+0.2) on the table):
# both arms see their objects at the same relative place, so a primitive fits either arm.
OBJECT_OFFSET_XY = (0.46, -0.04)
REST_HEIGHT = {
    "block": TABLE_TOP_Z + BLOCK_HALF_SIZE,
    "container": TABLE_TOP_Z + CONTAINER_HEIGHT / 2,
    "bar": TABLE_TOP_Z + BAR_HALF_SIZE[2],
}
# Arm posture (joints 1-6) with the grip centre 0.1 m above the object start, the hand pointing down
# and the fingers closing along x; found by IK on this model, away from the wrist singularity
# (smallest Jacobian singular value 0.11 against 0.001 at dm_control's ready pose).
START_POSTURE = (0.2295, 1.5864, 4.5383, 0.0549, -0.2191, -1.2864)
FINGER_OPEN = 0.15  # the finger joints' lower limit

AGENT_OBS_DIM = 44  # arm 18 (9 positions, 9 velocities), hand 13, object 13
AGENT_ACTION_DIM = 9
VELOCITY_SLICE = slice(9, 18)  # joint velocities inside an agent's observation, clipped to +-30
VELOCITY_CLIP = 30.0


def _load(path: Path) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(path))
    # attach() drops the child's mesh directory, so the mesh files must be absolute paths.
    for mesh in spec.meshes:
        mesh.file = str(path.parent / spec.meshdir / mesh.file)
    spec.meshdir = ""
    return spec


def _robot() -> mujoco.MjSpec:
    """One Jaco arm with the hand attached at the wrist, motors, gravity compensation and a grip site."""
    arm = _load(ARM_XML)
    hand = _load(HAND_XML)
    arm.attach(hand, prefix="hand_", site=arm.site("wristsite"))
    for body in arm.bodies:
        if body.name != "world":
            # A real Jaco's controller compensates gravity; so does MuJoCo's gravcomp (a passive force
            # that does not count against the torque limits).
            body.gravcomp = 1.0
    for name, armature in zip(ARM_JOINTS, ARMATURE, strict=True):
        arm.joint(name).armature = armature
    for name, limit in zip(ROBOT_JOINTS, TORQUE_LIMITS, strict=True):
        arm.add_actuator(
            name=name,
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gear=[limit, 0, 0, 0, 0, 0],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[-1.0, 1.0],
        )
    # The paper's gripper centre, base - 0.75 (h - base) with base = 0.5 f1 + 0.25 f2 + 0.25 f3 (finger
    # and hand body positions), is a fixed point of the hand frame: place a site there.
    fingers = [np.array(arm.body(f"hand_b_finger_{i}").pos) for i in (1, 2, 3)]
    base = 0.5 * fingers[0] + 0.25 * fingers[1] + 0.25 * fingers[2]
    hand_body = arm.body("hand_hand")
    hand_body.add_site(name="grip", pos=base - 0.75 * (0.0 - base), group=4)
    hand_body.add_site(name="hand_site", group=4)
    return arm


def object_start(name: str, arm: str) -> tuple[float, float, float]:
    """The nominal start position of an object that sits in front of ``arm``."""
    base = ARM_BASES[arm]
    return (base[0] + OBJECT_OFFSET_XY[0], base[1] + OBJECT_OFFSET_XY[1], REST_HEIGHT[name])


def _add_block(world: mujoco.MjsBody, pos: Sequence[float]) -> None:
    body = world.add_body(name="block", pos=pos)
    body.add_freejoint(name="block")
    body.add_geom(name="block", type=mujoco.mjtGeom.mjGEOM_BOX, size=[BLOCK_HALF_SIZE] * 3, mass=0.1, rgba=[0.8, 0.2, 0.2, 1])
    body.add_site(name="block", group=4)


def _add_container(world: mujoco.MjsBody, pos: Sequence[float]) -> None:
    body = world.add_body(name="container", pos=pos)
    body.add_freejoint(name="container")
    outer = CONTAINER_INNER_HALF + CONTAINER_WALL
    half_h = CONTAINER_HEIGHT / 2
    box = mujoco.mjtGeom.mjGEOM_BOX
    rgba = [0.2, 0.4, 0.8, 1]
    floor_half = CONTAINER_WALL / 2
    body.add_geom(
        name="container_floor", type=box, size=[outer, outer, floor_half], pos=[0, 0, floor_half - half_h], mass=0.1, rgba=rgba
    )
    for i, (x, y) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        centre = CONTAINER_INNER_HALF + CONTAINER_WALL / 2
        size = [CONTAINER_WALL / 2, outer, half_h] if x else [outer, CONTAINER_WALL / 2, half_h]
        body.add_geom(name=f"container_wall_{i}", type=box, size=size, pos=[x * centre, y * centre, 0], mass=0.05, rgba=rgba)
    body.add_site(name="container", group=4)


def _add_bar(world: mujoco.MjsBody, pos: Sequence[float]) -> None:
    body = world.add_body(name="bar", pos=pos)
    body.add_freejoint(name="bar")
    body.add_geom(name="bar", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(BAR_HALF_SIZE), mass=0.3, rgba=[0.8, 0.6, 0.2, 1])
    body.add_site(name="bar", group=4)
    body.add_site(name="bar_right", pos=[0, -BAR_GRASP_OFFSET, 0], group=4)
    body.add_site(name="bar_left", pos=[0, BAR_GRASP_OFFSET, 0], group=4)


_OBJECTS = {"block": _add_block, "container": _add_container, "bar": _add_bar}


def _add_agent_sensors(spec: mujoco.MjSpec, arm: str, object_site: str) -> None:
    """44 sensor values in the order of an agent's observation: arm 18, hand 13, object 13."""
    sensor = mujoco.mjtSensor
    obj = mujoco.mjtObj
    for kind, cutoff in ((sensor.mjSENS_JOINTPOS, 0.0), (sensor.mjSENS_JOINTVEL, VELOCITY_CLIP)):
        for joint in ROBOT_JOINTS:
            # A sensor cutoff clips the value, so the observation needs no clipping in Python.
            spec.add_sensor(type=kind, objtype=obj.mjOBJ_JOINT, objname=f"{arm}_{joint}", cutoff=cutoff)
    for site in (f"{arm}_hand_site", object_site):
        # Position relative to the (world-aligned) arm-base site; orientation and velocities in world.
        spec.add_sensor(
            type=sensor.mjSENS_FRAMEPOS, objtype=obj.mjOBJ_SITE, objname=site, reftype=obj.mjOBJ_SITE, refname=f"{arm}_base"
        )
        for kind in (sensor.mjSENS_FRAMEQUAT, sensor.mjSENS_FRAMELINVEL, sensor.mjSENS_FRAMEANGVEL):
            spec.add_sensor(type=kind, objtype=obj.mjOBJ_SITE, objname=site)


_CONTACT_OBJ = {"subtree": mujoco.mjtObj.mjOBJ_XBODY, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}


def _add_contact_sensor(spec: mujoco.MjSpec, name: str, pair: tuple[str, str, str, str]) -> None:
    kind1, name1, kind2, name2 = pair
    spec.add_sensor(
        name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=_CONTACT_OBJ[kind1], objname=name1,
        reftype=_CONTACT_OBJ[kind2], refname=name2,
        # data "found" (bit 0), reduce "netforce" (3), one slot: the value is the number of contacts.
        intprm=[1, 3, 1],
    )  # fmt: skip


def build_scene(
    objects: Mapping[str, Sequence[float]],
    agents: Sequence[tuple[str, str]],
    contacts: Mapping[str, tuple[str, str, str, str]] | None = None,
    width: int = 480,
    height: int = 480,
) -> mujoco.MjModel:
    """
    Compile the two-arm scene.

    :param objects: the task's objects (``"block"``, ``"container"``, ``"bar"``) and their positions
    :param agents: ``(arm, object site)`` per agent, in observation order; the sensors of agent ``i``
        fill ``sensordata[44 i: 44 (i + 1)]``
    :param contacts: contact counters after the agents' sensors, ``name -> (kind1, name1, kind2,
        name2)`` with kinds ``"subtree"``, ``"body"`` or ``"geom"``; ``"arm_contact"`` (any contact
        between the two robots) is always the first
    :param width: offscreen render width (the framebuffer is grown to it)
    :param height: offscreen render height
    :return: the compiled model
    """
    spec = mujoco.MjSpec()
    spec.modelname = "jaco_two_arms"
    spec.option.timestep = 0.002
    # Pyramidal cones let a held block slide out of the hand within seconds; elliptic cones with a
    # high impedance ratio hold it.
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth = max(640, width)
    spec.visual.global_.offheight = max(480, height)
    spec.visual.global_.azimuth = 150
    spec.visual.global_.elevation = -25
    spec.stat.center = [0.15, 0.04, 0.95]
    spec.stat.extent = 1.0

    spec.add_texture(
        name="skybox", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.6, 0.7, 0.8], rgb2=[0.1, 0.1, 0.15], width=256, height=256,
    )  # fmt: skip
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.25, 0.25, 0.28], rgb2=[0.3, 0.3, 0.33], width=256, height=256,
    )  # fmt: skip
    grid = spec.add_material(name="grid", texrepeat=[8, 8])
    grid.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"

    world = spec.worldbody
    world.add_light(pos=[0, 0, 3], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7])
    world.add_light(pos=[1.5, 0, 2.5], dir=[-0.5, 0, -1], diffuse=[0.3, 0.3, 0.3])
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], material="grid")
    world.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[TABLE_HALF_SIZE, TABLE_HALF_SIZE, 0.02],
        pos=[0, 0, TABLE_TOP_Z - 0.02], rgba=[0.55, 0.45, 0.35, 1],
    )  # fmt: skip
    world.add_camera(name="front", pos=[1.6, 0.04, 1.55], xyaxes=[0, 1, 0, -0.45, 0, 0.9])

    for arm in ARMS:
        world.add_site(name=f"{arm}_base", pos=ARM_BASES[arm], group=4)
        # Upright on a pedestal: hanging upside down from its base, dm_control's Jaco cannot point its
        # hand down at the objects (its shoulder would have to rise above the base).
        base = ARM_BASES[arm]
        world.add_geom(
            name=f"{arm}_pedestal", type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=[base[0], base[1], TABLE_TOP_Z, *base],
            size=[0.045, 0, 0], contype=0, conaffinity=0, rgba=[0.3, 0.3, 0.3, 1],
        )  # fmt: skip
        frame = world.add_frame(pos=ARM_BASES[arm])
        robot = _robot()
        spec.attach(robot, prefix=f"{arm}_", frame=frame)
    spec.add_key(name="home")
    for name, pos in objects.items():
        _OBJECTS[name](world, pos)
    for arm, site in agents:
        _add_agent_sensors(spec, arm, site)
    _add_contact_sensor(spec, "arm_contact", ("subtree", "right_b_base", "subtree", "left_b_base"))
    for name, pair in (contacts or {}).items():
        _add_contact_sensor(spec, name, pair)
    model = spec.compile()
    home = model.qpos0.copy()
    for arm in ARMS:
        for joint, value in zip(ROBOT_JOINTS, START_POSTURE + (FINGER_OPEN,) * 3, strict=True):
            home[model.joint(f"{arm}_{joint}").qposadr[0]] = value
    # The home keyframe: both arms in the start posture, fingers open, objects at their positions.
    model.key_qpos[0] = home
    return model


def off_table(pos: np.ndarray) -> bool:
    """Whether a position has left the table (beyond its edge or below its top)."""
    return bool(abs(pos[0]) > TABLE_HALF_SIZE or abs(pos[1]) > TABLE_HALF_SIZE or pos[2] < TABLE_TOP_Z - 0.05)
