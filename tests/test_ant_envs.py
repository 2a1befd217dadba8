"""The Ant task suite: AntMove primitives and AntPush."""

import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_sbd  # noqa: F401  (registers the ids)
from sb3_sbd.envs.agents import check_layout, get_agents
from sb3_sbd.envs.ant.move import DIRECTIONS

MOVE_IDS = ["AntMove-v0", "AntMoveUp-v0", "AntMoveDown-v0", "AntMoveLeft-v0", "AntMoveRight-v0"]
ALL_IDS = [*MOVE_IDS, "AntPush-v0"]


def rollout(env: gym.Env, n_steps: int, seed: int) -> tuple[list[np.ndarray], list[float]]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, rewards = [obs], []
    for _ in range(n_steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return observations, rewards


def set_box(env: gym.Env, xy: np.ndarray, yaw: float = 0.0) -> None:
    """Put the box of ``env`` at rest at ``xy`` with heading ``yaw``, keeping the ants where they are."""
    core = env.unwrapped
    qpos, qvel = core.data.qpos.copy(), core.data.qvel.copy()
    core.set_box_pose(qpos, xy, yaw)
    qvel[-6:] = 0.0
    core.set_state(qpos, qvel)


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
    assert env.observation_space.shape == (obs_dim,)
    assert env.action_space.shape == (action_dim,)
    assert env.spec.max_episode_steps == 200
    core = env.unwrapped
    assert core.dt == pytest.approx(0.05)
    assert core.model.opt.timestep == 0.01 and core.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    agents = get_agents(env)
    assert len(agents) == n_agents
    check_layout(agents, obs_dim, action_dim)
    for agent, ant in zip(agents, core.ants, strict=True):
        assert (agent.obs_dim, agent.action_dim) == (47, 8)
        np.testing.assert_array_equal(agent.action_indices, ant.actuators)
    env.close()


def test_push_agents_cover_robot_and_box_features():
    agents = get_agents(gym.make("AntPush-v0"))
    np.testing.assert_array_equal(np.sort(np.concatenate([a.obs_indices for a in agents])), np.arange(94))


def test_directions_of_the_registered_primitives():
    for env_id, direction in zip(MOVE_IDS[1:], ["up", "down", "left", "right"], strict=True):
        assert gym.make(env_id).unwrapped.direction == direction
    assert gym.make("AntMove-v0", direction="left").unwrapped.direction == "left"


def test_agent_contract_push_ant_sees_what_move_sees():
    """Same physical state of an ant and its box part: AntPush's agent sub-observation equals AntMove's observation."""
    push = gym.make("AntPush-v0").unwrapped
    move = gym.make("AntMove-v0").unwrapped
    push.reset(seed=1)
    move.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(5):
        push.step(rng.uniform(-1, 1, 16))
    for k, (agent, ant) in enumerate(zip(push.agents, push.ants, strict=True)):
        qpos, qvel = move.init_qpos.copy(), np.zeros(move.model.nv)
        qpos[move.ants[0].qpos] = push.data.qpos[ant.qpos]
        qvel[move.ants[0].dof] = push.data.qvel[ant.dof]
        qpos[move.box_qpos] = [*push.part_position(k), *push.data.qpos[push.box_qpos[3:]]]
        move.data.ctrl[:] = push.data.ctrl[agent.action_indices]
        move.set_state(qpos, qvel)
        np.testing.assert_allclose(agent.observation(push._get_obs()), move._get_obs(), rtol=1e-9, atol=1e-9)

        action = rng.uniform(-1, 1, 16)
        push_state = (push.data.qpos.copy(), push.data.qvel.copy(), push.data.ctrl.copy())
        push_obs = agent.observation(push.step(action)[0])
        move_obs = move.step(action[agent.action_indices])[0]
        # the ant evolves identically; the block is one half of a box, not the box, so it moves slightly differently
        np.testing.assert_allclose(push_obs[:41], move_obs[:41], rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(push_obs[41:], move_obs[41:], atol=1e-3)
        push.data.ctrl[:] = push_state[2]
        push.set_state(*push_state[:2])


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntMoveDown-v0", "AntPush-v0"])
def test_reward_terms_sum_to_reward(env_id):
    env = gym.make(env_id)
    terms = env.unwrapped.reward_terms
    env.reset(seed=0)
    for _ in range(60):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert set(terms) <= set(info)
        assert reward == pytest.approx(sum(info[name] for name in terms), abs=1e-9)
        assert isinstance(info["is_success"], bool) and info["physics_unstable"] is False
        if terminated or truncated:
            env.reset()


def test_move_forward_reward_follows_direction():
    for direction, unit in DIRECTIONS.items():
        env = gym.make("AntMove-v0", direction=direction)
        env.reset(seed=0)
        core = env.unwrapped
        before = core.ants[0].position(core.data)[:2]
        _, _, _, _, info = env.step(np.zeros(8))
        moved = core.ants[0].position(core.data)[:2] - before
        assert info["reward_forward"] == pytest.approx(50.0 * moved @ np.array(unit))


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_determinism_under_seeds(env_id):
    obs_a, rew_a = rollout(gym.make(env_id), 30, seed=7)
    obs_b, rew_b = rollout(gym.make(env_id), 30, seed=7)
    np.testing.assert_array_equal(np.array(obs_a), np.array(obs_b))
    assert rew_a == rew_b
    obs_c, _ = rollout(gym.make(env_id), 0, seed=8)
    assert not np.array_equal(obs_a[0], obs_c[0])


@pytest.mark.parametrize(("env_id", "ant"), [("AntMove-v0", 0), ("AntPush-v0", 0), ("AntPush-v0", 1)])
def test_fall_terminates(env_id, ant):
    env = gym.make(env_id)
    env.reset(seed=0)
    assert not env.step(np.zeros(env.action_space.shape))[2]
    core = env.unwrapped
    qpos = core.data.qpos.copy()
    qpos[core.ants[ant].qpos[2]] = 1.5  # torso far above the healthy range
    core.set_state(qpos, core.data.qvel.copy())
    terminated, truncated = env.step(np.zeros(env.action_space.shape))[2:4]
    assert terminated and not truncated


@pytest.mark.parametrize("env_id", ["AntMoveUp-v0", "AntPush-v0"])
def test_truncation_at_200_steps(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    for step in range(1, 201):
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
        assert not terminated
        assert truncated == (step == 200)


def test_box_driven_to_goal_is_success():
    env = gym.make("AntPush-v0")
    env.reset(seed=3)
    core = env.unwrapped
    goal = core.data.mocap_pos[0, :2].copy()
    for fraction in np.linspace(0.0, 1.0, 11):
        set_box(env, fraction * goal)
        _, _, _, _, info = env.step(np.zeros(16))
        remaining = (1.0 - fraction) * np.linalg.norm(goal)
        assert info["is_success"] == (remaining < 0.5), fraction
    assert info["part_goal_distances"].max() < 0.5
    assert info["box_heading_cos"] > 0.99


@pytest.mark.parametrize(
    ("kwargs", "offset"),
    [({}, 0.45), ({"goal_distance": 0.3, "success_distance": 0.05, "success_cos": -1.0}, 0.04)],
    ids=["reference", "paper"],
)
def test_success_threshold_and_near_miss(kwargs, offset):
    env = gym.make("AntPush-v0", **kwargs)
    env.reset(seed=0)
    goal = env.unwrapped.data.mocap_pos[0, :2].copy()
    near_miss = offset * 1.5
    set_box(env, goal + np.array([offset, 0.0]))
    assert env.step(np.zeros(16))[4]["is_success"]
    set_box(env, goal + np.array([near_miss, 0.0]))
    assert not env.step(np.zeros(16))[4]["is_success"]
    set_box(env, goal - np.array([0.0, near_miss]))
    assert not env.step(np.zeros(16))[4]["is_success"]


def test_turned_box_at_goal_is_not_success():
    env = gym.make("AntPush-v0", success_distance=3.0)  # distances alone would pass
    env.reset(seed=0)
    goal = env.unwrapped.data.mocap_pos[0, :2].copy()
    set_box(env, goal, yaw=0.5)  # cos(0.5) = 0.88 < 0.9
    info = env.step(np.zeros(16))[4]
    assert info["box_heading_cos"] < 0.9 and not info["is_success"]


def test_ants_collide_with_each_other_and_the_box_but_not_themselves():
    core = gym.make("AntPush-v0").unwrapped
    core.reset(seed=0)
    qpos = core.data.qpos.copy()
    qpos[core.ants[0].qpos[0]] = -0.8 - 0.62  # front feet touch the box's rear face
    qpos[core.ants[1].qpos[:2]] = qpos[core.ants[0].qpos[:2]] + [0.0, -1.0]  # legs cross ant0's
    core.set_state(qpos, np.zeros(core.model.nv))
    owners = {}
    for g in range(core.model.ngeom):
        name = core.model.geom(g).name
        owners[g] = name.split("_")[0] if name.startswith("ant") else ("box" if name.startswith("box") else name)
    pairs = {frozenset((owners[c.geom1], owners[c.geom2])) for c in core.data.contact[: core.data.ncon]}
    assert frozenset(("ant0", "ant1")) in pairs
    assert frozenset(("ant0", "box")) in pairs
    assert frozenset(("floor", "box")) in pairs
    assert not any(len(pair) == 1 for pair in pairs)  # no self-contact


def test_move_block_is_one_half_of_the_push_box():
    move, push = gym.make("AntMove-v0").unwrapped, gym.make("AntPush-v0").unwrapped
    block = move.model.geom("box_part0")
    parts = [push.model.geom(f"box_part{k}") for k in range(2)]
    for part in parts:
        np.testing.assert_array_equal(block.size, part.size)
        assert block.size[0] * 2 == pytest.approx(1.6)
    assert move.model.body("box").mass[0] == pytest.approx(push.model.body("box").mass[0] / 2)
    np.testing.assert_allclose(parts[0].pos - parts[1].pos, [0.0, 4.0, 0.0])  # 8 m long together


@pytest.mark.parametrize("bad", [np.full(8, np.nan), np.array([0.0] * 7 + [np.inf]), np.zeros(9), np.zeros((2, 8))])
def test_bad_actions_raise(bad):
    env = gym.make("AntMove-v0")
    env.reset(seed=0)
    time = env.unwrapped.data.time
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    assert env.unwrapped.data.time == time  # nothing reached the simulator


def test_unknown_direction_raises():
    with pytest.raises(ValueError, match="direction 'north'"):
        gym.make("AntMove-v0", direction="north")


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_physics_blow_up_truncates_with_flag(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    core = env.unwrapped
    core.data.qvel[:] = 1e12
    obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert truncated and not terminated and info["physics_unstable"]
    assert reward == 0.0 and np.isfinite(obs).all()


@pytest.mark.parametrize("env_id", ["AntMove-v0", "AntPush-v0"])
def test_render_modes(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48)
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
    for episode in range(5):
        env.reset(seed=episode)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(env.action_space.sample())
            assert np.isfinite(obs).all() and not info["physics_unstable"]
            done = terminated or truncated
        assert env.unwrapped.data.warning.number.sum() == 0


def test_pickle_keeps_constructor_arguments():
    env = pickle.loads(pickle.dumps(gym.make("AntPush-v0", goal_distance=0.3).unwrapped))
    assert env._goal_distance == 0.3 and [a.name for a in env.agents] == ["ant0", "ant1"]
    assert pickle.loads(pickle.dumps(gym.make("AntMoveDown-v0").unwrapped)).direction == "down"
