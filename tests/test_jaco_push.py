"""JacoPush-v0: the tray, the reference's orientation measure, reward terms by hand, hold success and early stop."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from jaco_helpers import freeze, move_object

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.jaco.push import reference_quat_distance

DESTINATION = np.array([0.3, -0.03, 0.86])


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("arm", ["left", "right"])
def test_spaces_start_and_check_env(arm):
    env = gym.make("JacoPush-v0", arm=arm)
    assert env.observation_space.shape == (44,) and env.action_space.shape == (9,)
    _, info = env.reset(seed=0)
    core = env.unwrapped
    tray = core.data.body("container").xpos
    assert np.linalg.norm(tray[:2] - [0.3, 0.2 if arm == "left" else -0.2]) <= 0.01 and tray[2] == pytest.approx(0.86)
    np.testing.assert_allclose(core.destination, DESTINATION)
    assert info["destination_distance"] == pytest.approx(np.linalg.norm(tray - DESTINATION))
    check_env(core, skip_render_check=True)


def test_tray_is_the_references():
    model = gym.make("JacoPush-v0").unwrapped.model
    assert model.body("container").mass[0] == pytest.approx(1.0)
    outside = [model.geom(f"container_{side}") for side in ("front", "back", "left", "right")]
    assert max(abs(g.pos[0]) + g.size[0] for g in outside) == pytest.approx(0.13)
    assert all(g.size[2] == pytest.approx(0.03) and g.friction[0] == pytest.approx(0.05) for g in outside)
    centre = model.geom("container_centre")
    assert centre.contype[0] == 1 and centre.conaffinity[0] == 0


def test_reference_orientation_measure():
    level = np.array([1.0, 0.0, 0.0, 0.0])
    assert reference_quat_distance(level, level) == 0.0
    for yaw in (0.1, 0.5, 1.0):
        turned = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        assert reference_quat_distance(turned, level) == pytest.approx(math.sin(yaw / 2) / 2)


def test_reward_terms_by_hand_hold_and_success():
    env = gym.make("JacoPush-v0")
    env.reset(seed=0)
    core = env.unwrapped
    freeze(env)
    grip = core.data.site("left_grip").xpos.copy()
    tray = core.data.body("container").xpos.copy()
    start_reach, start_distance = np.linalg.norm(grip - tray), np.linalg.norm(tray - DESTINATION)
    assert start_reach > 0.1
    inside = DESTINATION + np.array([0.01, 0, 0])
    move_object(env, "container", inside)
    _, reward, terminated, _, info = env.step(np.zeros(9))
    assert info["reward_distance"] == pytest.approx(-500 * 0.01 + 500 * start_distance)
    reach = np.linalg.norm(grip - inside)  # still more than 0.1 m from the grip: not reached
    assert info["reward_reach"] == pytest.approx(-100 * reach + 100 * start_reach)
    assert info["reward_rotation"] == pytest.approx(0.0, abs=1e-9) and info["hold_steps"] == 1 and not terminated
    for step in range(2, 12):  # held inside the zone: more than 10 steps succeed, and the bonus is paid once
        _, reward, terminated, _, info = env.step(np.zeros(9))
        assert info["hold_steps"] == step and terminated == (step == 11)
        assert reward == pytest.approx(1000.0 if step == 11 else 0.0)
    assert info["is_success"]


def test_reach_term_turns_constant_near_the_tray():
    env = gym.make("JacoPush-v0")
    env.reset(seed=0)
    core = env.unwrapped
    freeze(env)
    tray = core.data.body("container").xpos.copy()
    start_reach = np.linalg.norm(core.data.site("left_grip").xpos - tray)
    move_object(env, "container", core.data.site("left_grip").xpos + np.array([0, 0, -0.05]))
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_reach"] == pytest.approx(-5.0 + 100 * start_reach)
    move_object(env, "container", tray)
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_reach"] == 0.0, "latched: -5 from then on"


def test_leaving_the_zone_after_entering_it_ends_the_episode():
    env = gym.make("JacoPush-v0")
    env.reset(seed=0)
    freeze(env)
    move_object(env, "container", DESTINATION)
    assert not env.step(np.zeros(9))[2]
    move_object(env, "container", DESTINATION + np.array([0, 0.03, 0]))
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert terminated and not info["is_success"] and info["reward_success"] == 0.0


def test_rotation_term():
    env = gym.make("JacoPush-v0")
    env.reset(seed=0)
    freeze(env)
    core = env.unwrapped
    start = core.data.body("container").xquat.copy()
    turned = np.array([math.cos(0.2), 0.0, 0.0, math.sin(0.2)])  # 0.4 rad about z
    move_object(env, "container", quat=turned)
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_rotation"] == pytest.approx(-30 * reference_quat_distance(turned, start))
