"""The Ant task suite: the reference's scene, start states, reward terms, episode ends, agent layout."""

import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_sbd  # noqa: F401  (registers the ids)
from sb3_sbd.envs.agents import check_layout, get_agents, get_meta_obs_indices
from sb3_sbd.envs.ant import scene
from sb3_sbd.envs.ant.move import DIRECTIONS
from sb3_sbd.envs.ant.scripted import ScriptedPush, Trot

MOVE_IDS = ["AntMove-v0", "AntMoveUp-v0", "AntMoveDown-v0", "AntMoveLeft-v0", "AntMoveRight-v0"]
ALL_IDS = [*MOVE_IDS, "AntPush-v0"]


def make_core(env_id: str, **kwargs):
    core = gym.make(env_id, **kwargs).unwrapped
    core.reset(seed=0)
    return core


def place(core, ant: int = 0, xy=None, z=None, quat=None, box_xy=None, box_yaw: float = 0.0) -> None:
    """Set parts of the state by hand (velocities zero), keeping the rest; frames are updated by ``set_state``."""
    qpos = core.data.qpos.copy()
    handle = core.ants[ant]
    if xy is not None:
        qpos[handle.qpos[:2]] = xy
    if z is not None:
        qpos[handle.qpos[2]] = z
    if quat is not None:
        qpos[handle.qpos[3:7]] = quat
    if box_xy is not None:
        core.set_box_pose(qpos, np.asarray(box_xy), box_yaw)
    core.set_state(qpos, np.zeros(core.model.nv))


def tilt_about_x(angle: float) -> list[float]:
    return [np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0]


# ------------------------------------------------------------------------------------------------ scene
def test_scene_has_the_reference_numbers():
    core = make_core("AntPush-v0")
    model = core.model
    assert model.opt.timestep == 0.01 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert core.frame_skip == 5 and core.dt == pytest.approx(0.05)
    for k, ant in enumerate(core.ants):
        assert model.body_subtreemass[ant.torso] == pytest.approx(9.1088, abs=1e-3)  # density 50
        hinges = ant.dof[6:]
        np.testing.assert_array_equal(model.dof_armature[hinges], 1.0)
        np.testing.assert_array_equal(model.dof_damping[hinges], 1.0)
        np.testing.assert_array_equal(model.dof_armature[ant.dof[:6]], 0.0)
        for leg, _, _, ankle_range in scene.LEGS:
            np.testing.assert_allclose(model.joint(f"ant{k}_hip_{leg}").range, np.deg2rad([-30, 30]))
            np.testing.assert_allclose(model.joint(f"ant{k}_ankle_{leg}").range, np.deg2rad(ankle_range))
        np.testing.assert_array_equal(model.actuator_gear[ant.actuators, 0], 150.0)
        np.testing.assert_array_equal(model.actuator_ctrlrange[ant.actuators], [[-1.0, 1.0]] * 8)
    for k in range(2):
        part = model.geom(f"box_part{k}")
        np.testing.assert_array_equal(part.size, [0.8, 2.0, 0.8])
        np.testing.assert_array_equal(part.friction, [0.2, 0.5, 0.5])
    assert model.body("box").mass[0] == pytest.approx(10.0)
    colliding = [g for g in range(model.ngeom) if not model.geom(g).name.startswith("goal")]
    np.testing.assert_array_equal(model.geom_contype[colliding], 1)  # MuJoCo's defaults, as the reference's
    np.testing.assert_array_equal(model.geom_conaffinity[colliding], 1)
    np.testing.assert_array_equal(model.geom_margin, 0.01)
    goal = [model.geom(f"goal_part{k}").id for k in range(2)]
    assert not model.geom_contype[goal].any() and not model.geom_conaffinity[goal].any()


def test_move_block_is_one_half_of_the_push_box():
    move, push = make_core("AntMove-v0"), make_core("AntPush-v0")
    np.testing.assert_array_equal(move.model.geom("box_part0").size, push.model.geom("box_part0").size)
    assert move.model.body("box").mass[0] == pytest.approx(5.0)
    np.testing.assert_allclose(push.model.geom("box_part0").pos - push.model.geom("box_part1").pos, [0.0, 4.0, 0.0])


def test_ants_collide_with_each_other_and_the_box():
    core = make_core("AntPush-v0")
    place(core, 0, xy=[-0.8 - 0.62, 2.0])  # front feet at the box's rear face
    place(core, 1, xy=[-0.8 - 0.62, 1.0])  # legs crossing ant0's
    owner = {g: core.model.geom(g).name.split("_")[0] for g in range(core.model.ngeom)}
    pairs = {frozenset((owner[c.geom1], owner[c.geom2])) for c in core.data.contact[: core.data.ncon]}
    assert {frozenset(("ant0", "ant1")), frozenset(("ant0", "box")), frozenset(("floor", "box"))} <= pairs


# ------------------------------------------------------------------------------------------ gym contract
@pytest.mark.filterwarnings("ignore:.*Box observation space m")  # unbounded, as in gymnasium's MuJoCo envs
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()


@pytest.mark.parametrize(
    ("env_id", "obs_dim", "action_dim", "n_agents"), [("AntMove-v0", 47, 8, 1), ("AntPush-v0", 100, 16, 2)]
)
def test_dimensions_and_layout(env_id, obs_dim, action_dim, n_agents):
    env = gym.make(env_id)
    assert env.observation_space.shape == (obs_dim,) and env.action_space.shape == (action_dim,)
    assert env.spec.max_episode_steps == 200
    agents = get_agents(env)
    assert len(agents) == n_agents
    check_layout(agents, obs_dim, action_dim)
    for agent, ant in zip(agents, env.unwrapped.ants, strict=True):
        assert (agent.obs_dim, agent.action_dim) == (47, 8)
        np.testing.assert_array_equal(agent.action_indices, ant.actuators)


def test_push_agents_cover_robot_and_box_features_and_the_meta_input_leaves_out_the_goal():
    core = make_core("AntPush-v0")
    used = np.sort(np.concatenate([agent.obs_indices for agent in core.agents]))
    np.testing.assert_array_equal(used, np.arange(94))
    np.testing.assert_array_equal(get_meta_obs_indices(gym.make("AntPush-v0")), np.arange(94))
    np.testing.assert_array_equal(get_meta_obs_indices(gym.make("AntMove-v0")), np.arange(47))  # not defined: all
    obs = core._get_obs()
    goal_features = np.concatenate([core._goal_position(k) - core.part_position(k) for k in range(2)])
    np.testing.assert_allclose(obs[94:], goal_features)


def test_directions_of_the_registered_primitives():
    for env_id, direction in zip(MOVE_IDS[1:], ["up", "down", "left", "right"], strict=True):
        assert gym.make(env_id).unwrapped.direction == direction
    assert gym.make("AntMove-v0", direction="left").unwrapped.direction == "left"


def test_agent_contract_push_ant_sees_what_move_sees():
    """Same physical state of an ant and its box part: AntPush's agent sub-observation equals AntMove's observation."""
    push, move = make_core("AntPush-v0"), make_core("AntMove-v0", action_noise=False)
    rng = np.random.default_rng(0)
    for _ in range(5):
        push.step(rng.uniform(-1, 1, 16))
    for k, (agent, ant) in enumerate(zip(push.agents, push.ants, strict=True)):
        qpos, qvel = move.data.qpos.copy(), np.zeros(move.model.nv)
        qpos[move.ants[0].qpos] = push.data.qpos[ant.qpos]
        qvel[move.ants[0].dof] = push.data.qvel[ant.dof]
        qpos[move.box_qpos] = [*push.part_position(k), *push.data.qpos[push.box_qpos[3:]]]
        move.set_state(qpos, qvel)
        move.data.qacc[move.ants[0].dof] = push.data.qacc[ant.dof]  # accelerations are not part of the state
        np.testing.assert_allclose(agent.observation(push._get_obs()), move._get_obs(), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_determinism_under_seeds(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        observations = [env.reset(seed=seed)[0]]
        env.action_space.seed(seed)
        rewards = []
        for _ in range(30):
            obs, reward, *_ = env.step(env.action_space.sample())
            observations.append(obs)
            rewards.append(reward)
        return np.array(observations), rewards

    obs_a, rew_a = rollout(7)
    obs_b, rew_b = rollout(7)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert rew_a == rew_b
    assert not np.array_equal(obs_a[0], rollout(8)[0][0])


# ------------------------------------------------------------------------------------------ start states
@pytest.mark.parametrize("direction", sorted(DIRECTIONS))
def test_move_start_states_are_the_references(direction):
    core = gym.make("AntMove-v0", direction=direction).unwrapped
    unit = np.array(DIRECTIONS[direction])
    yaws = []
    for seed in range(60):
        core.reset(seed=seed)
        ant = core.ants[0]
        xy = core.data.qpos[ant.qpos[:2]]
        behind, sideways = -(xy @ unit), xy @ np.abs(unit[::-1])
        assert 3.0 <= behind <= 5.0 and -5.0 <= sideways <= 5.0
        assert core.data.qpos[ant.qpos[2]] == scene.START_HEIGHT
        np.testing.assert_allclose(core.data.qpos[ant.qpos[7:]], scene.STANDING_HINGES, atol=0.05)
        assert np.abs(core.data.qvel).max() <= 0.05
        np.testing.assert_array_equal(core.data.qpos[core.box_qpos[:3]], [0.0, 0.0, 0.8])
        yaws.append(np.arctan2(*core.box_forward()[:2]))
    assert np.ptp(yaws) > 5.0  # headings all around


def test_push_start_state_is_the_references():
    core = gym.make("AntPush-v0").unwrapped
    for seed in range(20):
        core.reset(seed=seed)
        for ant, start in zip(core.ants, [(-2.0, 2.0), (-2.0, -2.0)], strict=True):
            np.testing.assert_allclose(core.data.qpos[ant.qpos[:2]], start, atol=0.01)
            assert core.data.qpos[ant.qpos[2]] == 0.58
            np.testing.assert_allclose(core.data.qpos[ant.qpos[7:]], scene.STANDING_HINGES, atol=0.01)
        np.testing.assert_allclose(core.data.mocap_pos[0], [3.0, 0.0, 0.8], atol=0.01)
        np.testing.assert_array_equal(core.data.qpos[core.box_qpos], [0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0])
        assert np.abs(core.data.qvel).max() <= 0.01


# ------------------------------------------------------------------------------------------ move rewards
def test_move_forward_and_block_potentials_by_hand():
    core = make_core("AntMoveUp-v0", block_weight=20.0)
    place(core, xy=[1.2, -0.4], box_xy=[0.3, 0.25])
    potentials = core._potentials()
    assert potentials["reward_forward"] == pytest.approx(50.0 * -0.4)
    assert potentials["reward_block"] == pytest.approx(20.0 * 0.25)


@pytest.mark.parametrize("direction", sorted(DIRECTIONS))
def test_move_forward_reward_is_the_displacement_along_the_direction(direction):
    core = make_core("AntMove-v0", direction=direction, action_noise=False)
    before = core.ants[0].position(core.data)[:2]
    info = core.step(np.full(8, 0.3))[4]
    moved = core.ants[0].position(core.data)[:2] - before
    assert info["reward_forward"] == pytest.approx(50.0 * moved @ np.array(DIRECTIONS[direction]), abs=1e-12)
    assert info["reward_block"] == 0.0  # the reference computes it and does not pay it


@pytest.mark.parametrize(("sideways", "expected"), [(0.0, 1.0), (0.3, 0.7), (-1.5, -0.5), (2.5, -1.0)])
def test_move_offset_term_by_hand(sideways, expected):
    core = make_core("AntMoveUp-v0")
    start = core.data.qpos[core.ants[0].qpos[:2]].copy()
    place(core, xy=start + np.array([sideways, 1.7]))  # 1.7 m along +y does not count
    assert core._step_rewards()["reward_offset"] == pytest.approx(expected)


def test_move_posture_terms_by_hand():
    core = make_core("AntMove-v0")
    place(core, z=0.7, quat=tilt_about_x(np.pi / 3))
    terms = core._step_rewards()
    assert terms["reward_upright"] == pytest.approx(0.5 * 0.5)
    assert terms["reward_height"] == pytest.approx(-0.5 * 0.1)
    assert terms["reward_fall"] == 0.0


@pytest.mark.parametrize(("height", "fallen"), [(0.6, False), (0.36, False), (0.3, True), (0.95, True)])
def test_fall_penalty_and_termination(height, fallen):
    core = make_core("AntMove-v0")
    place(core, z=height)
    assert core._step_rewards()["reward_fall"] == (-10.0 if fallen else 0.0)
    assert core._is_failure() == fallen


def test_fall_during_a_step_pays_once_and_terminates():
    env = gym.make("AntMove-v0")
    env.reset(seed=0)
    place(env.unwrapped, z=1.5)
    _, _, terminated, truncated, info = env.step(np.zeros(8))
    assert terminated and not truncated and info["reward_fall"] == -10.0


@pytest.mark.parametrize(("xy", "ends"), [([5.6, 0.0], True), ([0.0, -5.6], True), ([5.4, 5.4], False)])
def test_move_episode_ends_beyond_5_5_m_from_the_block_without_penalty(xy, ends):
    core = make_core("AntMove-v0")
    place(core, xy=xy, box_xy=[0.0, 0.0])
    assert core._is_failure() == ends
    assert core._step_rewards()["reward_fall"] == 0.0


@pytest.mark.parametrize(("action", "expected"), [(0.5, -1e-3 * 8 * 0.25), (3.0, -1e-3 * 8), (-1e6, -1e-3 * 8)])
def test_move_control_cost_on_the_clipped_action(action, expected):
    core = make_core("AntMove-v0", action_noise=False)
    assert core.step(np.full(8, action))[4]["reward_ctrl"] == pytest.approx(expected)


def test_move_action_noise_is_the_references():
    core = make_core("AntMove-v0")
    action = np.full(8, 0.5)
    differences = []
    for _ in range(2000):
        core.step(action)
        differences.append(np.abs(core.data.ctrl - action).max())
    differences = np.array(differences)
    assert differences.max() <= 0.01
    assert 0.07 < np.mean(differences > 0) < 0.13  # perturbed with probability 0.1


def test_move_success_is_a_diagnostic_that_neither_pays_nor_ends():
    env = gym.make("AntMoveRight-v0")
    env.reset(seed=0)
    core = env.unwrapped
    start = core.data.qpos[core.ants[0].qpos[:2]].copy()
    place(core, xy=start + np.array([2.1, 0.0]))
    _, _, terminated, _, info = env.step(np.zeros(8))
    assert info["is_success"] and not terminated and info["reward_success"] == 0.0
    place(core, xy=start)
    assert env.step(np.zeros(8))[4]["is_success"]  # reached within the episode


# ------------------------------------------------------------------------------------------ push rewards
def test_push_approach_is_latched_off_below_2_m():
    core = make_core("AntPush-v0")
    part0 = core.part_position(0)[:2]
    place(core, 0, xy=part0 - [4.0, 0.0])
    place(core, 1, xy=core.part_position(1)[:2] - [3.0, 0.0])
    core._approached[:] = False
    core._update_task()
    potentials = core._potentials()
    assert potentials["reward_approach_ant0"] == pytest.approx(-50.0 * 4.0)
    assert potentials["reward_approach_ant1"] == pytest.approx(-50.0 * 3.0)
    place(core, 0, xy=part0 - [1.9, 0.0])  # within 2 m: this step already pays nothing
    core._update_task()
    assert core._potentials()["reward_approach_ant0"] == pytest.approx(-50.0 * 4.0)
    place(core, 0, xy=part0 - [4.0, 0.0])  # latched for the rest of the episode
    core._update_task()
    assert core._potentials()["reward_approach_ant0"] == pytest.approx(-50.0 * 4.0)
    assert list(core._diagnostics()["approached"]) == [True, False]


def test_push_goal_and_heading_terms_by_hand():
    core = make_core("AntPush-v0")
    core.data.mocap_pos[0] = [3.0, 0.0, 0.8]
    place(core, box_xy=[1.0, 0.0], box_yaw=0.5)
    assert core._potentials()["reward_goal"] == pytest.approx(-200.0 * 2.0)
    terms = core._step_rewards()
    assert terms["reward_heading"] == pytest.approx(-10.0 * (1.0 - np.cos(0.5)))
    assert terms["reward_part0_at_goal"] == terms["reward_part1_at_goal"] == 0.0


def test_push_goal_reward_is_the_decrease_of_the_box_goal_distance():
    core = make_core("AntPush-v0")
    core.data.mocap_pos[0] = [3.0, 0.0, 0.8]
    place(core, box_xy=[0.0, 0.0])
    distance = core._box_goal_distance()
    core.data.qvel[core.model.joint("box_root").dofadr[0]] = 2.0  # slide the box towards the goal
    core._last_potentials = core._potentials()
    info = core.step(np.zeros(16))[4]
    assert info["reward_goal"] == pytest.approx(200.0 * (distance - info["box_goal_distance"]))
    assert info["reward_goal"] > 1.0


def test_push_one_part_at_goal_pays_its_term_without_success():
    core = make_core("AntPush-v0")
    goal = core.data.mocap_pos[0, :2].copy()
    # turn the box by 0.3 rad about part 0's centre, with part 0 on its goal: part 1 is 4 x 2 sin(0.15) = 1.19 m off
    yaw = 0.3
    centre = goal + np.array([0.0, 2.0]) - 2.0 * np.array([-np.sin(yaw), np.cos(yaw)])
    place(core, box_xy=centre, box_yaw=yaw)
    terms = core._step_rewards()
    assert (terms["reward_part0_at_goal"], terms["reward_part1_at_goal"]) == (2.0, 0.0)
    assert core._part_goal_distances()[1] == pytest.approx(2 * 4.0 * np.sin(0.15), abs=0.02)
    assert not core._is_success()


def test_push_posture_terms_per_ant_and_one_fall_penalty():
    core = make_core("AntPush-v0")
    place(core, 1, z=0.7, quat=tilt_about_x(np.pi / 3))
    terms = core._step_rewards()
    assert terms["reward_upright_ant1"] == pytest.approx(0.25) and terms["reward_height_ant1"] == pytest.approx(-0.05)
    assert terms["reward_upright_ant0"] == pytest.approx(0.5, abs=0.01)
    place(core, 0, z=0.2)
    place(core, 1, z=1.0)
    assert core._step_rewards()["reward_fall"] == -10.0 and core._is_failure()


def test_push_control_cost_covers_both_ants():
    core = make_core("AntPush-v0")
    assert core.step(np.full(16, 0.5))[4]["reward_ctrl"] == pytest.approx(-1e-3 * 16 * 0.25)


def test_push_success_ends_the_episode_and_is_paid_once():
    env = gym.make("AntPush-v0")
    env.reset(seed=3)
    core = env.unwrapped
    goal = core.data.mocap_pos[0, :2].copy()
    place(core, box_xy=goal + np.array([0.3, 0.0]))
    _, reward, terminated, truncated, info = env.step(np.zeros(16))
    assert terminated and not truncated and info["is_success"]
    assert info["reward_success"] == 500.0
    assert info["reward_part0_at_goal"] == info["reward_part1_at_goal"] == 2.0
    assert reward > 500.0
    info = core.step(np.zeros(16))[4]  # stepped on past the end: reported, not paid again
    assert info["is_success"] and info["reward_success"] == 0.0


@pytest.mark.parametrize(
    ("offset", "success"), [([0.45, 0.0], True), ([0.55, 0.0], False), ([0.0, -0.55], False), ([-0.3, 0.3], True)]
)
def test_push_success_distance(offset, success):
    core = make_core("AntPush-v0")
    goal = core.data.mocap_pos[0, :2].copy()
    place(core, box_xy=goal + offset)
    assert core._is_success() == success


def test_turned_box_at_goal_is_not_success():
    core = make_core("AntPush-v0", success_distance=3.0)  # distances alone would pass
    place(core, box_xy=core.data.mocap_pos[0, :2], box_yaw=0.5)  # cos(0.5) = 0.88 < 0.9
    assert core._heading_cos() == pytest.approx(np.cos(0.5)) and not core._is_success()
    place(core, box_xy=core.data.mocap_pos[0, :2], box_yaw=0.4)  # cos(0.4) = 0.92
    assert core._is_success()


# ------------------------------------------------------------------------------------------ bookkeeping
@pytest.mark.parametrize("env_id", ["AntMoveDown-v0", "AntPush-v0"])
def test_reward_terms_sum_to_reward_and_info_keys_are_stable(env_id):
    env = gym.make(env_id)
    terms = env.unwrapped.reward_terms
    _, reset_info = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(60):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert set(info) == set(reset_info)
        assert reward == pytest.approx(sum(info[name] for name in terms), abs=1e-9)
        if terminated or truncated:
            env.reset()


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_physics_blow_up_truncates_with_every_reward_key_twice(env_id):
    env = gym.make(env_id).unwrapped
    _, reset_info = env.reset(seed=0)
    env.data.qvel[:] = 1e12
    for _ in range(2):
        obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        assert truncated and not terminated and info["physics_unstable"] and reward == 0.0
        assert np.isfinite(obs).all() and set(info) == set(reset_info)


@pytest.mark.parametrize("env_id", ["AntMoveUp-v0", "AntPush-v0"])
def test_truncation_at_200_steps(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    for step in range(1, 201):
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
        assert not terminated and truncated == (step == 200)


@pytest.mark.parametrize("bad", [np.full(8, np.nan), np.array([0.0] * 7 + [np.inf]), np.zeros(9), np.zeros((2, 8))])
def test_bad_actions_raise(bad):
    core = make_core("AntMove-v0")
    time = core.data.time
    with pytest.raises(ValueError, match="action"):
        core.step(bad)
    assert core.data.time == time  # nothing reached the simulator


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError, match="direction 'north'"):
        gym.make("AntMove-v0", direction="north")
    with pytest.raises(ValueError, match="healthy_z_range"):
        gym.make("AntPush-v0", healthy_z_range=(0.9, 0.35))
    with pytest.raises(ValueError, match="reset_noise_scale"):
        gym.make("AntPush-v0", reset_noise_scale=-0.1)


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_render_modes_and_frame_skip(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48, frame_skip=10)
    assert env.unwrapped.metadata["render_fps"] == 10 and env.unwrapped.dt == pytest.approx(0.1)
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (48, 64, 3) and image.std() > 0
    env.close()
    env = gym.make(env_id, render_mode="depth_array", width=64, height=48)
    env.reset(seed=0)
    assert env.render().shape == (48, 64)
    env.close()


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_short_random_rollouts_stay_stable(env_id):
    env = gym.make(env_id)
    env.action_space.seed(0)
    for episode in range(3):
        env.reset(seed=episode)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(env.action_space.sample())
            assert np.isfinite(obs).all() and not info["physics_unstable"]
            done = terminated or truncated
        assert env.unwrapped.data.warning.number.sum() == 0


def test_pickle_keeps_constructor_arguments():
    env = pickle.loads(pickle.dumps(gym.make("AntPush-v0", success_distance=0.3).unwrapped))
    assert env.success_distance == 0.3 and [a.name for a in env.agents] == ["ant0", "ant1"]
    move = pickle.loads(pickle.dumps(gym.make("AntMoveDown-v0", action_noise=False).unwrapped))
    assert move.direction == "down" and not move._action_noise


# ------------------------------------------------------------------------------------------ solvability
@pytest.mark.parametrize(("balance", "seed"), [(0.0, 1), (0.0, 2), (2.0, 4)])
def test_scripted_push_brings_the_box_to_the_goal(balance, seed):
    env = gym.make("AntPush-v0")
    env.reset(seed=seed)
    controller = ScriptedPush(balance)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(controller(env.unwrapped))
    assert terminated and info["is_success"] and info["reward_fall"] == 0.0
    assert info["box_displacement"][0] > 2.4


def test_trot_targets_stay_inside_the_joint_ranges_and_drive_the_right_motors():
    trot = Trot()
    core = make_core("AntMove-v0")
    ranges = core.model.jnt_range[1:9]
    for time in np.linspace(0.0, 2.0, 50):
        targets = trot.targets(time)
        assert np.all(targets >= ranges[:, 0] - 1e-12) and np.all(targets <= ranges[:, 1] + 1e-12)
    ant = core.ants[0]
    place(core)  # at rest
    goal = core.data.qpos[ant.qpos[7:]].copy()
    goal[1] += 0.1  # ankle_1 only: only its motor (actuator 3) acts, towards the target
    np.testing.assert_allclose(trot.action(core.data, ant, goal), np.eye(8)[3] * trot.kp * 0.1, atol=1e-12)
