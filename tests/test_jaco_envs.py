"""Tests of the Jaco task suite: spaces, agent contract, rewards, starts, bad input and solvability."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.agents import check_layout, get_agents
from sb3_sbd.envs.jaco import scene
from sb3_sbd.envs.jaco.place import held_state, save_start_states
from sb3_sbd.envs.jaco.scripted import ScriptedPick, ScriptedPlace, ScriptedPush

JACO_IDS = {
    "JacoPick-v0": (44, 9, 100),
    "JacoPlaceCenter-v0": (44, 9, 100),
    "JacoPlaceTowardsArm-v0": (44, 9, 100),
    "JacoPush-v0": (44, 9, 100),
    "JacoPickPushPlace-v0": (88, 18, 150),
    "JacoBarMoving-v0": (88, 18, 100),
}


def run_episode(env: gym.Env, policy, seed: int) -> dict:
    obs, _ = env.reset(seed=seed)
    policy.reset()
    info: dict = {}
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
    return info


def copy_physical_state(src: gym.Env, dst: gym.Env) -> None:
    """Copy the joints that ``dst`` shares with ``src`` (by name), then recompute ``dst``'s sensors."""
    sm, sd, dm, dd = src.unwrapped.model, src.unwrapped.data, dst.unwrapped.model, dst.unwrapped.data
    for j in range(dm.njnt):
        joint = dm.joint(j)
        source = sm.joint(joint.name)
        width = {0: 7, 1: 4}.get(int(joint.type[0]), 1)
        dof_width = {0: 6, 1: 3}.get(int(joint.type[0]), 1)
        dd.qpos[joint.qposadr[0] : joint.qposadr[0] + width] = sd.qpos[source.qposadr[0] : source.qposadr[0] + width]
        dd.qvel[joint.dofadr[0] : joint.dofadr[0] + dof_width] = sd.qvel[source.dofadr[0] : source.dofadr[0] + dof_width]
    mujoco.mj_forward(dm, dd)


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.parametrize("env_id", list(JACO_IDS))
def test_spaces_agents_and_check_env(env_id):
    obs_dim, act_dim, steps = JACO_IDS[env_id]
    env = gym.make(env_id)
    assert env.observation_space.shape == (obs_dim,)
    assert env.action_space.shape == (act_dim,)
    assert env.spec.max_episode_steps == steps
    agents = get_agents(env)
    check_layout(agents, obs_dim, act_dim)
    assert sum(agent.obs_dim for agent in agents) == obs_dim
    assert all(agent.obs_dim == 44 and agent.action_dim == 9 for agent in agents)
    check_env(env.unwrapped, skip_render_check=True)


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


def test_left_arm_sees_the_same_observation_as_the_right_arm():
    right, left = gym.make("JacoPick-v0", arm="right"), gym.make("JacoPick-v0", arm="left")
    obs_r, _ = right.reset(seed=3)
    obs_l, _ = left.reset(seed=3)
    np.testing.assert_allclose(obs_r, obs_l, atol=1e-9)
    for _ in range(10):
        action = np.full(9, 0.3)
        obs_r, *_ = right.step(action)
        obs_l, *_ = left.step(action)
    np.testing.assert_allclose(obs_r, obs_l, atol=1e-9)


@pytest.mark.parametrize("env_id", list(JACO_IDS))
def test_reward_terms_sum_to_reward_and_truncation(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    closed_hands = np.tile(np.r_[np.zeros(6), np.ones(3)], len(get_agents(env)))  # the place envs keep the block
    steps = 0
    while True:
        _, reward, terminated, truncated, info = env.step(closed_hands)
        steps += 1
        terms = [value for key, value in info.items() if key.startswith("reward_")]
        assert reward == pytest.approx(sum(terms))
        assert {"is_success", "arm_contact", "physics_unstable"} <= set(info)
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert steps == env.spec.max_episode_steps


@pytest.mark.parametrize("env_id", ["JacoPick-v0", "JacoPlaceCenter-v0", "JacoPickPushPlace-v0"])
def test_seeding_is_deterministic(env_id):
    trajectories = []
    for _ in range(2):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=42)
        env.action_space.seed(7)
        rollout = [obs]
        for _ in range(15):
            rollout.append(env.step(env.action_space.sample())[0])
        trajectories.append(np.array(rollout))
    np.testing.assert_array_equal(trajectories[0], trajectories[1])
    other = gym.make(env_id).reset(seed=43)[0]
    assert not np.allclose(other, trajectories[0][0])


@pytest.mark.parametrize("env_id", ["JacoPlaceCenter-v0", "JacoPlaceTowardsArm-v0"])
def test_place_starts_held_and_stays_held(env_id):
    env = gym.make(env_id)
    block = env.unwrapped.model.body("block").id
    for seed in range(3):
        env.reset(seed=seed)
        assert env.unwrapped.data.xpos[block][2] > 0.94
        assert env.unwrapped._held()
        for _ in range(100):
            _, _, terminated, _, _ = env.step(np.r_[np.zeros(6), np.ones(3)])
            assert not terminated
        assert env.unwrapped.data.xpos[block][2] > 0.94
        assert env.unwrapped._held()


def test_place_start_states_file(tmp_path):
    pick = gym.make("JacoPick-v0")
    policy = ScriptedPick(pick)
    assert run_episode(pick, policy, seed=0)["is_success"]
    path = tmp_path / "starts.npz"
    save_start_states(path, pick, [held_state(pick)])
    env = gym.make("JacoPlaceCenter-v0", start_states=str(path))
    env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.data.qpos, pick.unwrapped.data.qpos)

    model = pick.unwrapped.model
    state = held_state(pick)
    np.savez(tmp_path / "shape.npz", qpos=state[None, :5], qvel=state[None, model.nq :], model="x")
    with pytest.raises(ValueError, match="another model"):
        gym.make("JacoPlaceCenter-v0", start_states=str(tmp_path / "shape.npz"))
    save_start_states(tmp_path / "dropped.npz", pick, [np.r_[pick.unwrapped.init_qpos, np.zeros(model.nv)]])
    with pytest.raises(ValueError, match="above"):
        gym.make("JacoPlaceCenter-v0", start_states=str(tmp_path / "dropped.npz"))
    other = gym.make("JacoPush-v0").unwrapped
    save_start_states(tmp_path / "model.npz", other, [np.r_[other.data.qpos, other.data.qvel]])
    with pytest.raises(ValueError, match="another model"):
        gym.make("JacoPlaceCenter-v0", start_states=str(tmp_path / "model.npz"))


def test_bad_input():
    with pytest.raises(ValueError, match="Unknown arm"):
        gym.make("JacoPick-v0", arm="middle")
    with pytest.raises(ValueError, match="Unknown arm"):
        gym.make("JacoPush-v0", arm="up")
    env = gym.make("JacoPick-v0").unwrapped
    env.reset(seed=0)
    qpos = env.data.qpos.copy()
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.r_[np.zeros(8), np.nan])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(18))
    np.testing.assert_array_equal(env.data.qpos, qpos)  # nothing reached the simulator
    assert np.all(env.data.ctrl == 0)


def test_physics_blow_up_truncates_with_flag():
    env = gym.make("JacoPick-v0")
    env.reset(seed=0)
    env.unwrapped.data.qvel[0] = np.inf
    obs, reward, terminated, truncated, info = env.step(np.zeros(9))
    assert truncated and not terminated and info["physics_unstable"]
    assert np.all(np.isfinite(obs)) and reward == 0.0
    obs, _ = env.reset(seed=0)
    assert not env.step(np.zeros(9))[4]["physics_unstable"]


@pytest.mark.parametrize(("arm", "seeds"), [("right", (0, 1)), ("left", (2,))])
def test_scripted_pick_succeeds(arm, seeds):
    env = gym.make("JacoPick-v0", arm=arm)
    policy = ScriptedPick(env)
    for seed in seeds:
        assert run_episode(env, policy, seed)["is_success"]


@pytest.mark.parametrize("env_id", ["JacoPlaceCenter-v0", "JacoPlaceTowardsArm-v0"])
def test_scripted_place_succeeds(env_id):
    env = gym.make(env_id)
    policy = ScriptedPlace(env)
    for seed in (0, 1):
        assert run_episode(env, policy, seed)["is_success"]


def test_scripted_push_succeeds():
    env = gym.make("JacoPush-v0")
    policy = ScriptedPush(env)
    for seed in (0, 2):
        assert run_episode(env, policy, seed)["is_success"]


def _set_object(env: gym.Env, name: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    u = env.unwrapped
    position, orientation = u.object_pose(name)
    position[:] = pos
    orientation[:] = quat
    u.data.qvel[:] = 0.0
    mujoco.mj_forward(u.model, u.data)


def test_pick_push_place_success_and_near_miss():
    env = gym.make("JacoPickPushPlace-v0")
    u = env.unwrapped
    env.reset(seed=0)
    dest = u.destination
    _set_object(env, "container", dest)
    floor_top = dest[2] - scene.CONTAINER_HEIGHT / 2 + scene.CONTAINER_WALL
    _set_object(env, "block", (dest[0], dest[1], floor_top + scene.BLOCK_HALF_SIZE - 1e-4))
    assert u.is_success()
    _set_object(env, "block", (dest[0], dest[1], floor_top + scene.BLOCK_HALF_SIZE + 0.01))  # hovering
    assert not u.is_success()
    _set_object(env, "block", (dest[0], dest[1], floor_top + scene.BLOCK_HALF_SIZE - 1e-4))
    _set_object(env, "container", dest, quat=(0.7071, 0.7071, 0.0, 0.0))  # on its side
    assert not u.is_success()


def test_bar_moving_success_and_near_miss():
    env = gym.make("JacoBarMoving-v0")
    u = env.unwrapped
    env.reset(seed=0)
    target = u.target
    _set_object(env, "bar", target)
    assert not u.is_success()  # never lifted
    _set_object(env, "bar", target + np.array([0.0, 0.0, 0.08]))
    env.step(np.zeros(18))  # records the lift
    _set_object(env, "bar", target)
    assert u.is_success()
    _set_object(env, "bar", target + np.array([0.05, 0.0, 0.0]))  # 5 cm short of the target
    assert not u.is_success()


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
def test_render(mode):
    env = gym.make("JacoPickPushPlace-v0", render_mode=mode, width=96, height=64)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape[:2] == (64, 96)
    assert np.ptp(frame) > 0
    env.close()


@pytest.mark.parametrize(
    "env_id", ["JacoPick-v0", "JacoPlaceCenter-v0", "JacoPush-v0", "JacoPickPushPlace-v0", "JacoBarMoving-v0"]
)
def test_potential_terms_telescope(env_id):
    """Distance-like terms are paid as the change of a potential: over an episode they sum to Phi(end) - Phi(start)."""
    env = gym.make(env_id)
    env.reset(seed=3)
    core = env.unwrapped
    start = core._potentials()
    assert start, "every task has potential terms"
    totals = dict.fromkeys(start, 0.0)
    env.action_space.seed(3)
    for _ in range(30):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        for key in totals:
            totals[key] += info[key]
        if terminated or truncated:
            break
    end = core._potentials()
    for key, total in totals.items():
        assert total == pytest.approx(end[key] - start[key], abs=1e-6), key
