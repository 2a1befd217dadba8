"""JacoPickPushPlace-v0 and JacoBarMoving-v0: agents, staged rewards by hand, success."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from jaco_helpers import freeze, move_object

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.agents import check_layout, get_agents

COMPOSITE = {"JacoPickPushPlace-v0": 150, "JacoBarMoving-v0": 100}


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("env_id", list(COMPOSITE))
def test_spaces_agents_and_check_env(env_id):
    env = gym.make(env_id)
    assert env.observation_space.shape == (88,) and env.action_space.shape == (18,)
    assert env.spec.max_episode_steps == COMPOSITE[env_id]
    agents = get_agents(env)
    check_layout(agents, 88, 18)
    assert [a.name for a in agents] == ["right", "left"] and all(a.obs_dim == 44 and a.action_dim == 9 for a in agents)
    check_env(env.unwrapped, skip_render_check=True)


def copy_physical_state(src: gym.Env, dst: gym.Env) -> None:
    """Copy the joints that ``dst`` shares with ``src`` (by name), then recompute ``dst``'s kinematics."""
    sm, sd, dm, dd = src.unwrapped.model, src.unwrapped.data, dst.unwrapped.model, dst.unwrapped.data
    for j in range(dm.njnt):
        joint, source = dm.joint(j), sm.joint(dm.joint(j).name)
        width, dofs = (7, 6) if joint.type[0] == mujoco.mjtJoint.mjJNT_FREE else (1, 1)
        dd.qpos[joint.qposadr[0] : joint.qposadr[0] + width] = sd.qpos[source.qposadr[0] : source.qposadr[0] + width]
        dd.qvel[joint.dofadr[0] : joint.dofadr[0] + dofs] = sd.qvel[source.dofadr[0] : source.dofadr[0] + dofs]
    mujoco.mj_forward(dm, dd)


def test_composite_agent_observation_equals_primitive_observation():
    ppp = gym.make("JacoPickPushPlace-v0")
    ppp.reset(seed=1)
    for _ in range(5):
        ppp.step(ppp.action_space.sample())
    mujoco.mj_forward(ppp.unwrapped.model, ppp.unwrapped.data)
    full = ppp.unwrapped._get_obs()
    for env_id, arm in (("JacoPick-v0", "right"), ("JacoPush-v0", "left")):
        single = gym.make(env_id, arm=arm)
        single.reset(seed=0)
        copy_physical_state(ppp, single)
        agent = next(a for a in get_agents(ppp) if a.name == arm)
        np.testing.assert_allclose(agent.observation(full), single.unwrapped._get_obs(), atol=1e-12)


def mean_cosine(block, fingers) -> float:
    rays = [(f - block) / np.linalg.norm(f - block) for f in fingers]
    return float(np.mean([rays[0] @ rays[1], rays[1] @ rays[2], rays[2] @ rays[0]]))


def test_pick_push_place_stages_by_hand_on_a_still_state():
    env = gym.make("JacoPickPushPlace-v0")
    _, info = env.reset(seed=0)
    core = env.unwrapped
    freeze(env)
    d = core.data
    block, tray = d.body("block").xpos.copy(), d.body("container").xpos.copy()
    grip = d.site("right_grip").xpos.copy()
    fingers = [d.body(f"right_finger_{i}").xpos.copy() for i in (1, 2, 3)]
    d0 = np.linalg.norm(grip - block)
    gripper = -100 * mean_cosine(block, fingers)
    assert info["stage_reach"] == pytest.approx(0.0) and info["stage_push"] == pytest.approx(0.0)
    assert info["stage_gripper"] == pytest.approx(gripper) and info["stage_pick"] == pytest.approx(0.0)
    previous = min(gripper, 0.0)
    for t in range(1, 81):
        _, reward, terminated, _, info = env.step(np.zeros(18))
        reach = -10 * abs(d0 - max(0.0, 1 - t / 25) * d0)
        pick_t = min(t, 74)  # frozen once the pick target has risen 0.12 m (t = 75)
        pick = -10 * abs(block[2] - (block[2] + 0.12 * min(1.0, max(0.0, (pick_t - 25) / 50))))
        place = -10.0 if t >= 75 else 0.0
        p = min(1.0, max(0.0, (t - 25) / 75))
        push = -30 * np.linalg.norm(tray[:2] - (block[:2] * p + tray[:2] * (1 - p)))
        assert info["stage_reach"] == pytest.approx(reach) and info["stage_pick"] == pytest.approx(pick)
        assert info["stage_place"] == place and info["stage_push"] == pytest.approx(push)
        staged = min(reach + gripper + pick + place, push)
        assert reward == pytest.approx(staged - previous) and info["reward_staged"] == pytest.approx(staged - previous)
        assert info["reward_ctrl"] == 0.0 and not terminated
        previous = staged


def test_pick_push_place_success_is_the_block_on_the_tray_floor():
    env = gym.make("JacoPickPushPlace-v0")
    env.reset(seed=0)
    tray = env.unwrapped.data.body("container").xpos.copy()
    # the block standing on the tray's floor beside its hidden centre cube
    move_object(env, "block", tray + np.array([0.06, 0.0, -0.04 + 0.06]))
    _, _, terminated, _, info = env.step(np.zeros(18))
    assert terminated and info["is_success"] and info["reward_success"] == 50.0
    env.reset(seed=0)
    move_object(env, "block", tray + np.array([0.0, 0.0, 0.08]))  # on the centre cube: not on the floor
    _, _, terminated, _, info = env.step(np.zeros(18))
    assert not terminated and not info["is_success"]


def test_bar_moving_stages_by_hand():
    env = gym.make("JacoBarMoving-v0")
    _, info = env.reset(seed=0)
    core = env.unwrapped
    freeze(env)
    d = core.data
    bar = d.body("bar").xpos.copy()
    ends = [d.geom(f"bar_{arm}").xpos.copy() for arm in ("right", "left")]
    grips = [d.site(f"{arm}_grip").xpos.copy() for arm in ("right", "left")]
    potentials = core._potentials()
    reach = -10 * max(np.linalg.norm(g - e) for g, e in zip(grips, ends, strict=True))
    assert potentials["reward_reach"] == pytest.approx(reach)
    assert potentials["reward_pick"] == pytest.approx(-30 * 0.07)
    assert potentials["reward_move"] == -50.0 and potentials["reward_place"] == -50.0 and not info["picked"]
    move_object(env, "bar", bar + np.array([0, 0, 0.06]))  # both ends within 0.02 of the 7 cm lift: picked
    _, _, terminated, _, info = env.step(np.zeros(18))
    targets = [e[:2] + np.array([0.15 * np.cos(3.14), 0.15 * np.sin(3.14)]) for e in ends]
    move = -100 * max(np.linalg.norm(e[:2] - t) for e, t in zip(ends, targets, strict=True))
    assert info["picked"] and not terminated
    assert info["reward_pick"] == pytest.approx(-30 * 0.01 + 30 * 0.07)
    assert info["reward_move"] == pytest.approx(move + 50) and info["reward_place"] == pytest.approx(-100 * 0.06 + 50)
    move_object(env, "bar", bar + np.array([0, 0, 0.07]))  # the pick term is frozen after the pick stage
    assert env.step(np.zeros(18))[4]["reward_pick"] == 0.0
    # carried to the targets and put down: success, paid once
    move_object(env, "bar", bar + np.array([0.15 * np.cos(3.14), 0.15 * np.sin(3.14), 0.01]))
    _, _, terminated, _, info = env.step(np.zeros(18))
    assert terminated and info["is_success"] and info["reward_success"] == 100.0
    assert info["reward_move"] == pytest.approx(-move) and info["reward_place"] == pytest.approx(-100 * 0.01 + 100 * 0.07)


def test_bar_moving_success_needs_the_pick_stage():
    env = gym.make("JacoBarMoving-v0")
    env.reset(seed=0)
    freeze(env)
    bar = env.unwrapped.data.body("bar").xpos.copy()
    move_object(env, "bar", bar + np.array([0.15 * np.cos(3.14), 0.15 * np.sin(3.14), 0.0]))  # slid there, never lifted
    _, _, terminated, _, info = env.step(np.zeros(18))
    assert not terminated and not info["is_success"] and not info["picked"]


@pytest.mark.parametrize("degrees", [20.0, 40.0])
def test_bar_moving_max_rotation_fails_a_bar_put_down_rotated(degrees):
    """Rolled about its long axis the bar's ends stay on their targets: the reference's test passes, max_rotation not."""
    results = []
    for max_rotation in (None, np.radians(30)):
        env = gym.make("JacoBarMoving-v0", max_rotation=max_rotation)
        env.reset(seed=0)
        freeze(env)
        d = env.unwrapped.data
        bar, quat = d.body("bar").xpos.copy(), d.body("bar").xquat.copy()
        axis = d.geom("bar_right").xpos - d.geom("bar_left").xpos
        move_object(env, "bar", bar + np.array([0, 0, 0.06]))
        assert env.step(np.zeros(18))[4]["picked"]
        roll, rolled = np.zeros(4), np.zeros(4)
        mujoco.mju_axisAngle2Quat(roll, axis / np.linalg.norm(axis), np.radians(degrees))
        mujoco.mju_mulQuat(rolled, roll, quat)
        move_object(env, "bar", bar + np.array([0.15 * np.cos(3.14), 0.15 * np.sin(3.14), 0.01]), rolled)
        _, _, terminated, _, info = env.step(np.zeros(18))
        assert info["bar_rotation"] == pytest.approx(np.radians(degrees), abs=1e-6)
        results.append(bool(info["is_success"]) and terminated)
    assert results == [True, degrees < 30]


def test_bar_moving_max_rotation_is_checked():
    with pytest.raises(ValueError, match=r"max_rotation must be in \(0, pi\] radians"):
        gym.make("JacoBarMoving-v0", max_rotation=45)
