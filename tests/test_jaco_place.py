"""JacoPlaceCenter-v0 / JacoPlaceTowardsArm-v0: held starts, the start-state file, reward terms by hand, episode end."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from jaco_helpers import assert_potentials_telescope, freeze, move_object

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.jaco import place_starts
from sb3_sbd.envs.jaco.place import JacoPlaceCenterEnv
from sb3_sbd.experiments.place_starts import main as from_primitive
from sb3_sbd.experiments.place_starts import primitive_policy

PLACE_IDS = ("JacoPlaceCenter-v0", "JacoPlaceTowardsArm-v0")
GOALS = {("JacoPlaceCenter-v0", "right"): (0.3, -0.02), ("JacoPlaceTowardsArm-v0", "right"): (0.05, -0.2),
         ("JacoPlaceCenter-v0", "left"): (0.3, -0.02), ("JacoPlaceTowardsArm-v0", "left"): (0.05, 0.2)}  # fmt: skip


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("env_id", PLACE_IDS)
def test_spaces_and_check_env(env_id):
    env = gym.make(env_id)
    assert env.observation_space.shape == (44,) and env.action_space.shape == (9,)
    assert env.spec.max_episode_steps == 100
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("arm", ["right", "left"])
@pytest.mark.parametrize("env_id", PLACE_IDS)
def test_starts_hold_the_block_above_the_held_height(env_id, arm):
    env = gym.make(env_id, arm=arm)
    core = env.unwrapped
    np.testing.assert_allclose(core.goal, (*GOALS[env_id, arm], 0.86))
    for seed in range(3):
        _, info = env.reset(seed=seed)
        block = core.data.body("block").xpos
        assert block[2] > 0.94 and info["stage"] == "move"
        assert np.linalg.norm(block - core.data.site(f"{arm}_grip").xpos) < 0.08
        assert core._start_grasp >= 2, "at least two fingers touch the block"
        assert np.all(np.abs(core.data.qvel) <= 0.005)
        # zero action: the fingers let go and the block drops out of the hand (a failure), it does not fly off
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(np.zeros(9))
            done = terminated or truncated
        assert not info["is_success"]


def test_reward_terms_by_hand_move_stage_then_place_stage():
    env = gym.make("JacoPlaceCenter-v0")
    env.reset(seed=0)
    core = env.unwrapped
    start_z, start_grasp = core._start_z, core._start_grasp
    block = core.data.body("block").xpos.copy()
    goal = np.array([0.3, -0.02])
    assert core._potentials() == pytest.approx(
        {"reward_xy": -500 * np.linalg.norm(block[:2] - goal), "reward_z": 0.0, "reward_grasp": 0.0}
    )
    freeze(env)  # no contacts: the fingers no longer touch the block
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert info["reward_grasp"] == pytest.approx(-100 * start_grasp)
    assert info["reward_xy"] == pytest.approx(0.0, abs=1e-9) and info["reward_z"] == pytest.approx(0.0, abs=1e-9)
    assert not terminated and info["stage"] == "move"
    # 1 cm down while still carrying: the move stage charges the descent
    move_object(env, "block", block - [0, 0, 0.01])
    _, _, _, _, info = env.step(np.zeros(9))
    assert info["reward_z"] == pytest.approx(-500 * 0.01)
    # over the goal (within 0.06 m) above 0.94 m: the move stage ends, +50 once, the height term switches
    over = np.array([goal[0] + 0.03, goal[1], 0.97])
    move_object(env, "block", over)
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert info["stage"] == "place" and info["reward_move_done"] == 50.0
    assert info["reward_z"] == pytest.approx(-500 * abs(0.97 - 0.86) + 500 * (start_z - (block[2] - 0.01)))
    assert info["reward_xy"] == pytest.approx(-500 * 0.03 + 500 * np.linalg.norm(block[:2] - goal))
    assert terminated and not info["is_success"], "the block left the hand (> 0.08 m from the grip centre)"
    assert info["reward_success"] == 0.0


def test_success_needs_the_place_stage_the_goal_and_the_hand():
    env = gym.make("JacoPlaceCenter-v0")
    env.reset(seed=0)
    core = env.unwrapped
    freeze(env)
    grip = core.data.site("right_grip").xpos.copy()
    low = grip - [0, 0, 0.07]  # in the hand (< 0.08 m) but not above 0.94 m: the move stage cannot end
    assert low[2] < 0.94 < grip[2]
    core.goal[:] = low
    move_object(env, "block", low)
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert info["stage"] == "move" and not terminated, "at the goal, but the move stage has not ended"
    move_object(env, "block", grip)  # above 0.94 m over the goal: the stage ends; 0.07 m above the goal height
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert info["stage"] == "place" and not terminated and info["reward_move_done"] == 50.0
    core.goal[2] = grip[2] - 0.02  # within 0.03 m of the goal height, in the hand, over the goal
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert terminated and info["is_success"] and info["reward_success"] == 500.0
    assert info["reward_move_done"] == 0.0, "paid once"


def test_falling_below_the_table_ends_the_episode():
    env = gym.make("JacoPlaceCenter-v0")
    env.reset(seed=0)
    grip = env.unwrapped.data.site("right_grip").xpos.copy()
    move_object(env, "block", grip + np.array([0.1, 0, 0]))
    _, _, terminated, _, info = env.step(np.zeros(9))
    assert terminated and not info["is_success"]


def test_start_state_file_is_checked(tmp_path):
    model = JacoPlaceCenterEnv().model
    states = place_starts.load_start_states(place_starts.DEFAULT_PATH, model)
    assert states.shape[1] == model.nq and len(states) > 100
    low = states.copy()
    low[0, model.joint("block").qposadr[0] + 2] = 0.9
    cases = {
        "lacks": {"qpos": states},
        "another model": {"qpos": states, "model": "nq=3"},
        "above 0.94": {"qpos": low, "model": place_starts.model_signature(model)},
        "shape": {"qpos": states[:, :5], "model": place_starts.model_signature(model)},
    }
    for message, content in cases.items():
        path = tmp_path / "starts.npz"
        np.savez(path, **content)
        with pytest.raises(ValueError, match=message):
            gym.make("JacoPlaceCenter-v0", start_states=str(path))


def test_left_arm_starts_mirror_the_right_arm_starts():
    right, left = gym.make("JacoPlaceCenter-v0"), gym.make("JacoPlaceCenter-v0", arm="left")
    obs_r, _ = right.reset(seed=4)
    obs_l, _ = left.reset(seed=4)
    np.testing.assert_allclose(obs_r, obs_l, atol=1e-9)  # the arm, its hand, the block relative to its base


def test_potential_terms_telescope():
    assert_potentials_telescope("JacoPlaceTowardsArm-v0", seed=1)


def test_shipped_start_files_by_name():
    assert place_starts.start_state_path(None) == place_starts.DEFAULT_PATH
    assert place_starts.start_state_path("place_starts_jaco2.npz") == place_starts.SHIPPED_DIR / "place_starts_jaco2.npz"
    scripted, from_pick = (gym.make("JacoPlaceCenter-v0", start_states=name) for name in (None, "place_starts_jaco2.npz"))
    assert not np.array_equal(scripted.reset(seed=0)[0], from_pick.reset(seed=0)[0])
    with pytest.raises(FileNotFoundError, match=r"No start-state file 'place_starts_nothing\.npz'.*place_starts_jaco2\.npz"):
        gym.make("JacoPlaceCenter-v0", start_states="place_starts_nothing.npz")


def test_start_states_from_a_pick_primitive(tmp_path):
    policy = primitive_policy("jaco2/pick-right", seed=3)
    qpos, model, successes = place_starts.collect_start_states(2, seed=3, every=2, make_policy=policy)
    assert 1 <= successes <= 2 and len(qpos) > 0
    assert np.all(qpos[:, model.joint("block").qposadr[0] + 2] > place_starts.HELD_HEIGHT)
    out = tmp_path / "starts.npz"
    from_primitive(["--primitive", "jaco2/pick-right", "--episodes", "1", "--seed", "3", "--out", str(out)])
    env = gym.make("JacoPlaceCenter-v0", start_states=str(out))
    assert env.reset(seed=0)[0].shape == (44,)
    with pytest.raises(ValueError, match="observations of size"):
        place_starts.collect_start_states(1, seed=0, every=1, make_policy=primitive_policy("ant0/up", seed=0))
