"""experiments.pettingzoo: the PettingZoo views of the two-agent tasks and of the composed env, and the skrl example."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import parallel_api_test, parallel_seed_test
from test_examples import load_example

from sb3_sbd.envs import get_agents
from sb3_sbd.experiments.pettingzoo import ComposedParallelEnv, TaskParallelEnv, composed_parallel_env, parallel_env

TASKS = ("JacoPickPushPlace-v0", "JacoBarMoving-v0", "AntPush-v0")


def passes_pettingzoo_tests(make) -> None:
    """PettingZoo's own API and seeding tests, with any warning they raise turned into a failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the API test's signature probe, reset(options={"options": 1}): the views drop options with a warning
        warnings.filterwarnings("ignore", message=r".*the tasks take no reset options; \{'options': 1\} ignored")
        parallel_api_test(make(), num_cycles=1000)
        parallel_seed_test(make)


@pytest.mark.parametrize("task", TASKS)
def test_task_passes_pettingzoos_api_and_seed_tests(task):
    passes_pettingzoo_tests(lambda: parallel_env(task))


@pytest.mark.parametrize(("task", "method"), [(task, "modular-sbd") for task in TASKS] + [("AntPush-v0", "modular")])
def test_composed_env_passes_pettingzoos_api_and_seed_tests(task, method):
    passes_pettingzoo_tests(lambda: composed_parallel_env(task, method))


@pytest.mark.parametrize("task", TASKS)
def test_agents_see_and_drive_their_own_parts_of_the_gym_env(task):
    """Same seed, same actions: each agent's observation and action are its layout's slices of the gym env's."""
    env, reference = parallel_env(task), gym.make(task)
    layouts = get_agents(reference)
    assert env.possible_agents == [agent.name for agent in layouts]
    observations, infos = env.reset(seed=3)
    full, _ = reference.reset(seed=3)
    np.testing.assert_array_equal(env.state(), full)
    rng = np.random.default_rng(0)
    for _ in range(5):
        for agent in layouts:
            np.testing.assert_array_equal(observations[agent.name], full[agent.obs_indices])
            assert env.observation_space(agent.name).contains(observations[agent.name])
        joint = rng.uniform(-1, 1, reference.action_space.shape).astype(np.float32)
        actions = {agent.name: joint[agent.action_indices] for agent in layouts}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        full, reward, terminated, truncated, info = reference.step(joint)
        assert rewards == dict.fromkeys(env.possible_agents, reward), "every agent gets the team's reward"
        assert terminations == dict.fromkeys(env.possible_agents, terminated)
        assert truncations == dict.fromkeys(env.possible_agents, truncated)
        for agent_info in infos.values():
            assert data_equivalence(agent_info, info) and "is_success" in agent_info
            assert sum(value for key, value in agent_info.items() if key.startswith("reward_")) == pytest.approx(reward)


def test_shared_observation_gives_every_agent_the_whole_observation():
    env = parallel_env("AntPush-v0", observation="shared")
    observations, _ = env.reset(seed=0)
    for agent in env.possible_agents:
        assert env.observation_space(agent).shape == (100,)
        np.testing.assert_array_equal(observations[agent], env.state())


def test_episode_end_removes_every_agent_and_asks_for_a_reset():
    env = parallel_env("JacoBarMoving-v0")
    env.reset(seed=0)
    steps, truncations = 0, {}
    while env.agents:
        _, _, _, truncations, _ = env.step({agent: np.zeros(9, np.float32) for agent in env.agents})
        steps += 1
    assert steps == 100 and truncations == {"right": True, "left": True}, "the registration's time limit truncates"
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({"right": np.zeros(9), "left": np.zeros(9)})


def test_bad_actions_are_refused_with_the_agent_named():
    env = parallel_env("JacoPickPushPlace-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"no action for \['left'\]"):
        env.step({"right": np.zeros(9)})
    with pytest.raises(ValueError, match=r"unknown agents \['third'\]"):
        env.step({"right": np.zeros(9), "left": np.zeros(9), "third": np.zeros(9)})
    with pytest.raises(ValueError, match=r"Agent 'left': expected an action of shape \(9,\), got \(18,\)"):
        env.step({"right": np.zeros(9), "left": np.zeros(18)})
    with pytest.raises(ValueError, match="observation must be 'agent'"):
        parallel_env("AntPush-v0", observation="mine")
    with pytest.raises(ValueError, match="HierarchicalSkillEnv"):
        ComposedParallelEnv(gym.make("AntPush-v0"))


def test_render_goes_through_the_task_env():
    env = parallel_env("JacoBarMoving-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.std() > 0
    assert env.metadata["name"] == "sb3_sbd/JacoBarMoving-v0" and "rgb_array" in env.metadata["render_modes"]
    env.close()


def test_composed_agents_choose_a_skill_and_a_z_each():
    env = composed_parallel_env("JacoPickPushPlace-v0", "modular-sbd")
    assert isinstance(env, ComposedParallelEnv) and env.hierarchical.skill_counts == (2, 1)
    assert env.action_space("right")["skill"].n == 2 and env.action_space("left")["skill"].n == 1
    observations, _ = env.reset(seed=0)
    z_right = np.full(5, 0.5, np.float32)
    actions = {"right": {"skill": 1, "z": z_right}, "left": {"skill": 0, "z": np.full(5, 9.0, np.float32)}}
    observations, rewards, _, _, infos = env.step(actions)
    assert infos["right"]["skill"] == 1 and infos["left"]["skill"] == 0
    assert (infos["right"]["skill_name"], infos["left"]["skill_name"]) == ("place-center", "push-left")
    np.testing.assert_array_equal(infos["right"]["z"], z_right)
    np.testing.assert_array_equal(infos["left"]["z"], np.full(5, 3.0), "z is clipped to the action space's bound")
    assert "skills" not in infos["right"] and infos["right"]["env_steps"] == 1
    assert rewards["right"] == rewards["left"]
    for agent in env.possible_agents:
        assert env.observation_space(agent).contains(observations[agent])
    with pytest.raises(ValueError, match="Agent 'left': the action is a dict with 'skill' and 'z'"):
        env.step({"right": actions["right"], "left": 0})


def test_composed_ant_agents_see_their_features_of_the_meta_observation():
    """AntPush-v0's meta policy sees entries 0-93 (no goal); an ant sees its own 47 of them, the state all 94."""
    env = composed_parallel_env("AntPush-v0", "modular")
    observations, _ = env.reset(seed=1)
    state = env.state()
    assert state.shape == (94,) and env.action_space("ant0").n == 4
    layouts = {agent.name: agent for agent in env.layouts}
    for agent, obs in observations.items():
        np.testing.assert_array_equal(obs, state[layouts[agent].obs_indices])
    _, _, _, _, infos = env.step({"ant0": 3, "ant1": 0})
    assert infos["ant0"]["env_steps"] == 5 and "z" not in infos["ant0"], "T_low 5; Modular chooses no z"
    names = (infos["ant0"]["skill_name"], infos["ant1"]["skill_name"])
    assert names == ("right-zfree", "up-zfree"), "the Modular baseline's primitives without z"


def test_task_view_refuses_an_env_without_an_agent_layout():
    with pytest.raises(TypeError, match="does not describe its agents"):
        TaskParallelEnv(gym.make("Pendulum-v1"))


def test_skrl_example_trains_mappo_for_a_few_steps(capsys):
    """examples/marl_skrl.py: skrl's MAPPO on the PettingZoo view; one update moves the policies' log std."""
    script = load_example("marl_skrl")
    models = script.train("JacoBarMoving-v0", timesteps=50, rollouts=50, seed=0)
    for agent in ("right", "left"):
        assert not np.allclose(models[agent]["policy"].log_std.detach().numpy(), -0.5), f"{agent}'s policy was updated"
    steps, _, _ = script.evaluate("JacoBarMoving-v0", models, seed=1)
    assert steps == 100


def test_reset_options_are_dropped_with_a_warning():
    env = parallel_env("AntPush-v0")
    with pytest.warns(UserWarning, match="take no reset options; {'goal': 3} ignored"):
        observations, _ = env.reset(seed=0, options={"goal": 3})
    assert set(observations) == set(env.possible_agents)
