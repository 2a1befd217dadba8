"""
The Ant scene, built once for every Ant task: gymnasium's own ant attached once per agent, a box made of
one or two parts, and an optional goal marker showing where the box should end up.

Collision bits: floor and box use bit 1; ant ``i`` uses bit ``2 << i`` as its ``contype`` and collides with
bit 1 and every other ant. An ant therefore touches the floor, the box and the other ant, but never itself
(as in gymnasium, whose default geom has ``conaffinity=0``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from gymnasium.envs.mujoco import mujoco_env

ANT_XML = Path(mujoco_env.__file__).parent / "assets" / "ant.xml"
#: half-sizes (x, y, z) of one part of the composite box; two parts side by side make the 1.6 x 8.0 x 1.6 m box
BOX_PART_HALF_SIZE = (0.8, 2.0, 0.8)
#: mass of one box part, chosen so that box weight / ant weight matches the reference (see docs/envs_ant.md)
BOX_PART_MASS = 0.5
#: height of the box centre resting on the floor, measured (half height 0.8 m plus the contact margins)
BOX_REST_Z = 0.82

_WORLD_BIT = 1


def ant_prefix(index: int) -> str:
    """Name prefix of the elements of ant ``index`` in the compiled model."""
    return f"ant{index}_"


def part_offsets(n_parts: int) -> np.ndarray:
    """Offsets (box frame) of the part centres: part 0 on the +y side, side by side along y."""
    width = 2 * BOX_PART_HALF_SIZE[1]
    return np.array([[0.0, ((n_parts - 1) / 2 - k) * width, 0.0] for k in range(n_parts)])


def build_scene(n_ants: int, n_box_parts: int, with_goal: bool) -> mujoco.MjSpec:
    """
    The scene as an uncompiled ``MjSpec``: floor, light, options and assets of gymnasium's ``ant.xml`` once,
    its torso attached ``n_ants`` times (prefixes ``ant0_``, ``ant1_`` ...), a free box ``"box"`` made of
    ``n_box_parts`` geoms ``"box_part<k>"``, and with ``with_goal`` a mocap body ``"goal"`` of the same shape
    that collides with nothing.
    """
    world = mujoco.MjSpec.from_file(str(ANT_XML))
    world.delete(world.body("torso"))
    ant_bits = [2 << i for i in range(n_ants)]
    all_ants = sum(ant_bits)
    for i, bit in enumerate(ant_bits):
        torso = mujoco.MjSpec.from_file(str(ANT_XML)).body("torso")
        for geom in torso.find_all(mujoco.mjtObj.mjOBJ_GEOM):
            geom.contype = bit
            geom.conaffinity = _WORLD_BIT | (all_ants & ~bit)
        world.worldbody.add_frame().attach_body(torso, ant_prefix(i), "")
    for numeric in list(world.numerics):
        world.delete(numeric)

    box = world.worldbody.add_body(name="box", pos=[0.0, 0.0, BOX_REST_Z])
    box.add_freejoint(name="box_root")
    _add_parts(box, "box_part", n_box_parts, rgba=[0.8, 0.2, 0.2, 1.0], collides=True)
    if with_goal:
        goal = world.worldbody.add_body(name="goal", pos=[0.0, 0.0, BOX_REST_Z], mocap=True)
        _add_parts(goal, "goal_part", n_box_parts, rgba=[0.2, 0.8, 0.2, 0.3], collides=False)
    return world


def _add_parts(body: mujoco.MjsBody, name: str, n_parts: int, rgba: list[float], collides: bool) -> None:
    for k, offset in enumerate(part_offsets(n_parts)):
        body.add_geom(
            name=f"{name}{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(BOX_PART_HALF_SIZE),
            pos=offset.tolist(),
            mass=BOX_PART_MASS,
            rgba=rgba,
            contype=_WORLD_BIT if collides else 0,
            conaffinity=_WORLD_BIT if collides else 0,
            group=0 if collides else 1,
        )


@functools.cache
def standing_pose() -> np.ndarray:
    """The ant's standing ``qpos`` (15 values, read-only) stored in gymnasium's ``ant.xml`` as ``init_qpos``."""
    pose = np.array(mujoco.MjSpec.from_file(str(ANT_XML)).numeric("init_qpos").data, dtype=np.float64)
    pose.setflags(write=False)
    return pose


@dataclass(frozen=True)
class AntHandle:
    """
    Where one ant lives in the compiled model.

    :param qpos: the ant's 15 ``qpos`` indices (torso x, y, z, quaternion, 8 hinge angles)
    :param dof: the ant's 14 ``qvel`` / ``qacc`` indices
    :param actuators: the ant's 8 actuator indices, in gymnasium's order
    """

    qpos: np.ndarray
    dof: np.ndarray
    actuators: np.ndarray

    @classmethod
    def find(cls, model: mujoco.MjModel, index: int) -> AntHandle:
        """The handle of ant ``index``; its joints are contiguous, the free root joint first."""
        root = model.joint(ant_prefix(index) + "root")
        joints = np.arange(root.id, root.id + 9)
        qpos = np.arange(root.qposadr[0], root.qposadr[0] + 15)
        dof = np.arange(root.dofadr[0], root.dofadr[0] + 14)
        actuators = np.flatnonzero(np.isin(model.actuator_trnid[:, 0], joints))
        return cls(qpos, dof, actuators)

    def position(self, data: mujoco.MjData) -> np.ndarray:
        """Torso centre (x, y, z)."""
        return data.qpos[self.qpos[:3]].copy()

    def height(self, data: mujoco.MjData) -> float:
        return float(data.qpos[self.qpos[2]])

    def upright(self, data: mujoco.MjData) -> float:
        """Cosine between the torso's up axis and the world's z axis."""
        _, x, y, _ = data.qpos[self.qpos[3:7]]
        return float(1.0 - 2.0 * (x * x + y * y))

    def features(self, data: mujoco.MjData) -> np.ndarray:
        """The 41 proprioceptive features: z, quaternion, 8 joint angles, 14 velocities, 14 accelerations."""
        return np.concatenate([data.qpos[self.qpos[2:]], data.qvel[self.dof], data.qacc[self.dof]])
