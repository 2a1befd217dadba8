"""The Jaco scene against the reference's published robot: kinematic chain, dynamics, contacts, table, objects."""

from __future__ import annotations

import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.jaco import scene

# The reference's arm (clvrai/coordination, env/assets/xml/common/jaco_r.xml), written down here on its own so
# that the scene is checked against the published numbers, not against itself: per body its position and
# quaternion in the parent frame, the hinge axis and the joint reference.
REFERENCE_CHAIN = [
    ("link_1", "base", (0, 0, 0.1535), (0, 0, 1, 0), (0, 0, -1), 0.0),
    ("link_2", "link_1", (0, 0, -0.1185), (0, 0, 0.707107, 0.707107), (0, 0, 1), 0.0),
    ("link_3", "link_2", (0.41, 0, 0), (0, 0.707107, 0.707107, 0), (0, 0, -1), 0.0),
    ("link_4", "link_3", (0.207, 0, -0.01125), (0, 0.707107, 0, -0.707107), (0, 0, -1), 0.0),
    ("link_5", "link_4", (0.0343, 0, -0.06588), (0.887011, 0, -0.461749, 0), (0, 0, -1), -2.8),
    ("hand", "link_5", (0.0343, 0, -0.06588), (0.627211, -0.326506, -0.326506, 0.627211), (0, 0, -1), 0.0),
    ("finger_1", "hand", (-0.03978, 0, -0.10071), (-0.414818, -0.329751, -0.663854, 0.52772), (0, 0, 1), 0.0),
    ("finger_2", "hand", (0.03569, -0.0216, -0.10071), (0.625248, -0.567602, 0.434845, 0.312735), (0, 0, 1), 0.0),
    ("finger_3", "hand", (0.03569, 0.0216, -0.10071), (0.561254, -0.620653, 0.321748, 0.443014), (0, 0, 1), 0.0),
]
REFERENCE_MOUNTS = {"right": (-0.16, -0.16, 1.2), "left": (-0.16, 0.24, 1.2)}
REFERENCE_RANGES = [(-0.5, 0.5), (-1.5, 0.7)] + [(-0.698132, 0.698132)] * 4 + [(0.0, 0.698132)] * 3
REFERENCE_MASSES = {"base": 0.787504, "link_1": 0.613151, "link_2": 1.85031, "link_3": 0.70372, "link_4": 0.227408,
                    "link_5": 0.227408, "hand": 0.58074, "finger_1": 0.0379077}  # fmt: skip


def rotation(quat) -> np.ndarray:
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def axis_angle(axis, angle: float) -> np.ndarray:
    k = np.asarray(axis, dtype=float)
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * skew @ skew


def reference_grip(mount, qpos) -> np.ndarray:
    """Forward kinematics of the reference chain, then the reference's grip centre from finger and hand positions."""
    frames = {"base": (np.eye(3), np.asarray(mount, dtype=float))}
    for (name, parent, pos, quat, axis, ref), q in zip(REFERENCE_CHAIN, qpos, strict=True):
        parent_rot, parent_pos = frames[parent]
        rot = parent_rot @ rotation(quat)
        frames[name] = (rot @ axis_angle(axis, q - ref), parent_pos + parent_rot @ np.asarray(pos, dtype=float))
    fingers = [frames[f"finger_{i}"][1] for i in (1, 2, 3)]
    base = 0.5 * fingers[0] + 0.25 * fingers[1] + 0.25 * fingers[2]
    return base - 0.75 * (frames["hand"][1] - base)


@pytest.mark.parametrize("arm", ["right", "left"])
def test_grip_centre_matches_the_reference_chain_at_random_configurations(arm):
    model = scene.build_scene({})
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    site = model.site(f"{arm}_grip").id
    adr = model.joint(f"{arm}_joint_1").qposadr[0]
    for _ in range(50):
        qpos = np.array([rng.uniform(low, high) for low, high in REFERENCE_RANGES])
        data.qpos[adr : adr + 9] = qpos
        mujoco.mj_kinematics(model, data)
        error = np.linalg.norm(data.site_xpos[site] - reference_grip(REFERENCE_MOUNTS[arm], qpos))
        assert error < 0.01, (qpos, error)
    # the start posture puts the grip centre 0.109 m from the block's nominal centre, as in the reference
    data.qpos[adr : adr + 9] = scene.START_POSTURE
    mujoco.mj_kinematics(model, data)
    nominal = np.array([*scene.OBJECT_XY[arm], scene.OBJECT_Z])
    assert np.linalg.norm(data.site_xpos[site] - nominal) == pytest.approx(0.1086, abs=5e-4)


def test_joints_actuators_and_inertials_are_the_references():
    model = scene.build_scene({})
    for arm in scene.ARMS:
        for joint, (low, high) in zip(scene.ROBOT_JOINTS, REFERENCE_RANGES, strict=True):
            j = model.joint(f"{arm}_{joint}")
            np.testing.assert_allclose(j.range, [low, high])
            assert j.limited[0] and j.damping[0] == 0.5 and j.armature[0] == 0.01
        assert model.joint(f"{arm}_joint_5").qpos0[0] == pytest.approx(-2.8)
        gears = [model.actuator(f"{arm}_{joint}").gear[0] for joint in scene.ROBOT_JOINTS]
        assert gears == [15, 15, 10, 10, 10, 2, 10, 10, 10]
        for name, mass in REFERENCE_MASSES.items():
            assert model.body(f"{arm}_{name}").mass[0] == pytest.approx(mass)
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-1, 1]] * 18)
    assert not model.body_gravcomp.any(), "no gravity compensation"
    assert model.opt.timestep == 0.002 and model.opt.impratio == 20
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -9.8])


def test_contact_classes_table_and_block():
    model = scene.build_scene({"block": (0.3, -0.2, 0.86)})
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.startswith(("right_", "left_")):
            assert model.geom_contype[g] == 1 and model.geom_margin[g] == 0.001, name
            assert model.geom_conaffinity[g] == (1 if "finger" in name else 0), name
    table = model.geom("table")
    np.testing.assert_allclose(table.pos, [0.16, 0, 0.4])
    np.testing.assert_allclose(table.size, [0.8, 0.8, 0.4])
    assert table.conaffinity[0] == 1
    block = model.geom("block")
    np.testing.assert_allclose(block.size, [0.02, 0.06, 0.06])
    assert model.body("block").mass[0] == pytest.approx(0.216) and block.friction[0] == 1.0
    assert block.conaffinity[0] == 1


def test_no_robot_geoms_touch_at_the_start_posture_with_fingers_open_or_closed():
    model = scene.build_scene({})
    data = mujoco.MjData(model)
    for fingers in (0.0, 0.698):
        data.qpos[:] = model.key_qpos[0]
        for arm in scene.ARMS:
            adr = model.joint(f"{arm}_finger_1").qposadr[0]
            data.qpos[adr : adr + 3] = fingers
        mujoco.mj_forward(model, data)
        touching = {(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact[: data.ncon]}
        assert not touching, touching


def test_zero_torque_arm_sags_onto_the_block():
    """Without gravity compensation the reference's arm sags and its grip centre comes near the block."""
    env = gym.make("JacoPick-v0")
    closest = []
    for seed in range(4):
        env.reset(seed=seed)
        distances = [env.step(np.zeros(9))[4]["grip_distance"] for _ in range(60)]
        closest.append(min(distances))
    assert np.mean(closest) < 0.06 and min(closest) < 0.045, closest


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [("JacoPick-v0", {"arm": "left"}), ("JacoPlaceCenter-v0", {"arm": "left"}), ("JacoPlaceTowardsArm-v0", {}),
     ("JacoPush-v0", {"arm": "right"}), ("JacoPickPushPlace-v0", {}), ("JacoBarMoving-v0", {"frame_skip": 4})],
)  # fmt: skip
def test_every_jaco_env_pickles_with_its_arguments_and_reset_info_has_the_step_keys(env_id, kwargs):
    env = gym.make(env_id, **kwargs).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert type(clone) is type(env) and clone.frame_skip == env.frame_skip and clone.agents[0].name == env.agents[0].name
    obs, reset_info = clone.reset(seed=3)
    np.testing.assert_array_equal(obs, env.reset(seed=3)[0])
    _, _, _, _, step_info = clone.step(np.zeros(clone.action_space.shape))
    assert set(reset_info) == set(step_info) and "arm_contact" in step_info
