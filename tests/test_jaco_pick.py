"""JacoPick-v0: spaces, start state, every reward term on a hand-computed case, success and failures."""

from __future__ import annotations

import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from jaco_helpers import assert_potentials_telescope

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.agents import get_agents
from sb3_sbd.envs.jaco import scene

PICK_TERMS = ("reward_reach", "reward_pick", "reward_orientation", "reward_hold", "reward_in_hand", "reward_gripper",
              "reward_stability_xy", "reward_stability_rotation", "reward_success", "reward_ctrl")  # fmt: skip


def grip_from_bodies(core, arm: str = "right") -> np.ndarray:
    """The reference's grip centre, from the finger and hand body positions."""
    f1, f2, f3 = (core.data.body(f"{arm}_finger_{i}").xpos for i in (1, 2, 3))
    base = 0.5 * f1 + 0.25 * f2 + 0.25 * f3
    return base - 0.75 * (core.data.body(f"{arm}_hand").xpos - base)


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("arm", ["right", "left"])
def test_spaces_agents_and_check_env(arm):
    env = gym.make("JacoPick-v0", arm=arm)
    assert env.observation_space.shape == (44,) and env.action_space.shape == (9,)
    assert env.spec.max_episode_steps == 100
    (agent,) = get_agents(env)
    assert agent.name == arm and agent.obs_dim == 44 and agent.action_dim == 9
    check_env(env.unwrapped, skip_render_check=True)


def test_frame_skip_sets_dt_and_render_fps():
    env = gym.make("JacoPick-v0", frame_skip=10)
    assert env.unwrapped.dt == pytest.approx(0.02) and env.unwrapped.metadata["render_fps"] == 50
    env.reset(seed=0)
    env.step(env.action_space.sample())


def test_left_arm_sees_the_same_observation_as_the_right_arm():
    right, left = gym.make("JacoPick-v0", arm="right"), gym.make("JacoPick-v0", arm="left")
    obs_r, _ = right.reset(seed=3)
    obs_l, _ = left.reset(seed=3)
    np.testing.assert_allclose(obs_r, obs_l, atol=1e-12)
    action = np.random.default_rng(0).uniform(-1, 1, size=(5, 9))
    for a in action:
        obs_r, *_ = right.step(a)
        obs_l, *_ = left.step(a)
    np.testing.assert_allclose(obs_r, obs_l, atol=1e-6)


def test_start_state_observation_and_idle_arm():
    env = gym.make("JacoPick-v0")
    obs, info = env.reset(seed=0)
    core = env.unwrapped
    np.testing.assert_allclose(obs[:9], scene.START_POSTURE, atol=0.005)
    assert np.all(np.abs(obs[9:18]) <= 0.005)
    block = core.data.body("block").xpos
    np.testing.assert_allclose(obs[31:34], block - np.array(scene.MOUNTS["right"]))
    assert np.linalg.norm(block[:2] - np.array([0.3, -0.2])) <= 0.015 and block[2] == pytest.approx(0.86)
    np.testing.assert_allclose(obs[18:21], core.data.body("right_hand").xpos - np.array(scene.MOUNTS["right"]))
    assert info["grip_distance"] == pytest.approx(np.linalg.norm(grip_from_bodies(core) - block))
    idle = core.data.ctrl[9:18]
    np.testing.assert_array_equal(idle, [0, -0.5, 0, 0, 0, 0, 0, 0, 0])
    env.step(np.ones(9))
    np.testing.assert_array_equal(core.data.ctrl[9:18], idle)
    np.testing.assert_array_equal(core.data.ctrl[:9], np.ones(9))


def test_reset_info_has_the_step_info_keys_and_terms_sum_to_the_reward():
    env = gym.make("JacoPick-v0")
    _, reset_info = env.reset(seed=1)
    env.action_space.seed(1)
    for _ in range(20):
        _, reward, _, _, info = env.step(env.action_space.sample())
        assert set(info) == set(reset_info)
        assert reward == pytest.approx(sum(info[name] for name in PICK_TERMS))
    assert env.unwrapped.reward_terms == PICK_TERMS


def frozen_pick(lift_offset: float):
    """A pick env whose state stays still (no gravity, no contacts, no velocity), the block near the grip centre."""
    env = gym.make("JacoPick-v0")
    env.reset(seed=0)
    core = env.unwrapped
    core.model.opt.gravity[:] = 0.0
    core.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    start = core.data.body("block").xpos.copy()
    qpos, qvel = core.data.qpos.copy(), np.zeros(core.model.nv)
    adr = core.model.joint("block").qposadr[0]
    qpos[adr : adr + 3] = grip_from_bodies(core) + np.array([0.0, 0.0, lift_offset])
    core.set_state(qpos, qvel)
    return env, core, start


def test_reward_terms_on_a_hand_computed_pick():
    env, core, start = frozen_pick(0.035)
    hand, grip = core.data.body("right_hand").xpos.copy(), grip_from_bodies(core)
    block = core.data.body("block").xpos.copy()
    lift = block[2] - 0.86
    assert 0.12 < lift < 0.2
    reach_before = -100 * np.linalg.norm(grip_from_bodies(core) - start)  # measured at reset, before the move
    cos_down = (hand[2] - grip[2]) / np.linalg.norm(grip - hand)
    _, reward, terminated, _, info = env.step(np.zeros(9))
    # first step: the reach term switches off (d = 0.035 < 0.04), the pick term turns on, one held step, the
    # block's xy jump is charged by the stability term (in hand, in air), no rotation
    assert info["reward_reach"] == pytest.approx(0.0 - reach_before, rel=1e-3)
    assert info["reward_pick"] == pytest.approx(500 * lift)
    assert info["reward_hold"] == pytest.approx(10.0)
    assert info["reward_stability_xy"] == pytest.approx(-1000 * np.linalg.norm(block[:2] - start[:2]))
    assert info["reward_stability_rotation"] == pytest.approx(0.0, abs=1e-9)
    assert info["reward_orientation"] == pytest.approx(0.0, abs=1e-9)
    assert info["reward_ctrl"] == 0.0 and info["hold_steps"] == 1 and not terminated
    assert 300 * cos_down == pytest.approx(core._potentials()["reward_orientation"])
    # then 18 more held steps pay 10 each; the 20th held step succeeds: +10 +100, terminated, paid once
    for step in range(2, 21):
        _, reward, terminated, _, info = env.step(np.zeros(9))
        assert info["hold_steps"] == step and info["reward_pick"] == pytest.approx(0.0, abs=1e-9)
        assert reward == pytest.approx(10.0 + (100.0 if step == 20 else 0.0))
        assert terminated == (step == 20) and info["is_success"] == (step == 20)


def test_below_the_hold_height_nothing_is_held_and_out_of_hand_nothing_is_paid():
    env, _, _ = frozen_pick(-0.02)  # lift 0.069: in the hand and in the air, but below 0.12
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["hold_steps"] == 0 and info["reward_pick"] > 0
    env, _, _ = frozen_pick(0.08)  # d = 0.08: in the air but out of the hand
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_pick"] == 0.0 and info["reward_stability_xy"] == 0.0 and info["hold_steps"] == 0


def test_stability_rotation_term():
    env, core, _ = frozen_pick(0.035)
    env.step(np.zeros(9))
    adr = core.model.joint("block").qposadr[0]
    qpos = core.data.qpos.copy()
    qpos[adr + 3 : adr + 7] = [np.cos(0.05), np.sin(0.05), 0, 0]  # 0.1 rad about x
    rot_before = core.data.body("block").xmat.reshape(3, 3).copy()
    core.set_state(qpos, np.zeros(core.model.nv))
    rot = core.data.body("block").xmat.reshape(3, 3)
    expected = 1000 * (rot[2] @ rot_before[2] + rot[1] @ rot_before[1] - 2)
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_stability_rotation"] == pytest.approx(expected) and expected < -4


@pytest.mark.parametrize("move", [(0.25, 0.0, 0.0), (0.0, 0.0, -0.1)])
def test_failures_terminate_without_success(move):
    env = gym.make("JacoPick-v0")
    env.reset(seed=0)
    core = env.unwrapped
    qpos = core.data.qpos.copy()
    adr = core.model.joint("block").qposadr[0]
    qpos[adr : adr + 3] += move  # 0.25 m away in xy, or below the table top (0.8 m)
    core.set_state(qpos, core.data.qvel.copy())
    _, _, terminated, truncated, info = env.step(np.zeros(9))
    assert terminated and not truncated and not info["is_success"] and info["reward_success"] == 0.0


def test_potential_terms_telescope_over_an_episode():
    assert_potentials_telescope("JacoPick-v0", seed=2)


def test_seeding_is_deterministic_and_pickling_keeps_the_arguments():
    env = gym.make("JacoPick-v0", arm="left", stability_xy_coef=10.0)
    obs_a, _ = env.reset(seed=5)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert clone.arm == "left" and clone._xy_coef == 10.0
    obs_b, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(obs_a, obs_b)
    action = np.full(9, 0.3)
    np.testing.assert_array_equal(env.step(action)[0], clone.step(action)[0])


def test_bad_arm_and_bad_actions():
    with pytest.raises(ValueError, match="Unknown arm 'middle'"):
        gym.make("JacoPick-v0", arm="middle")
    env = gym.make("JacoPick-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        env.step(np.zeros(18))
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(np.full(9, np.nan))


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
def test_render(mode):
    env = gym.make("JacoPick-v0", render_mode=mode, width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape[:2] == (48, 64) and np.ptp(frame) > 0
    env.close()


def test_model_timestep_and_frame_skip_give_100_hz():
    env = gym.make("JacoPick-v0")
    assert env.unwrapped.dt == pytest.approx(0.01) and env.unwrapped.model.opt.timestep == 0.002
    assert isinstance(env.unwrapped.model, mujoco.MjModel)


def test_in_hand_and_gripper_knobs_are_off_by_default_and_hand_computed_when_on():
    env, core, _ = frozen_pick(0.035)
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_in_hand"] == 0.0 and info["reward_gripper"] == 0.0  # the reference ships both at 0
    env = gym.make("JacoPick-v0", in_hand_coef=7.0, gripper_coef=3.0)
    env.reset(seed=0)
    core = env.unwrapped
    block = core.data.body("block").xpos.copy()
    rays = [core.data.body(f"right_finger_{k}").xpos - block for k in (1, 2, 3)]
    units = [ray / np.linalg.norm(ray) for ray in rays]
    spread = np.mean([units[i] @ units[(i + 1) % 3] for i in range(3)])
    terms = core._potentials()
    assert terms["reward_gripper"] == pytest.approx(-3.0 * spread)
    assert terms["reward_in_hand"] == (7.0 if core.grip_distance < 0.06 else 0.0)
    core.grip_distance, core._in_hand = 0.01, True  # in the hand: the potential is the coefficient
    assert core._potentials()["reward_in_hand"] == 7.0
