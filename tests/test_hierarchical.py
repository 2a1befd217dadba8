"""HierarchicalSkillEnv and FlatHybridAction on a toy two-agent env, with hand-made and SACSBD-trained primitives."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from toy_envs import PointReach, TwoPointReach

from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition import FlatHybridAction, FrozenPrimitive, HierarchicalSkillEnv
from sb3_sbd.sac_sbd import SACSBD

LATENT_DIM = 2


class Recorder(gym.Wrapper):
    """Records every joint action and reward that reaches the underlying env."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []

    def step(self, action):
        self.actions.append(np.array(action))
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.rewards.append(float(reward))
        return obs, reward, terminated, truncated, info


def linear_primitive(
    obs_dim: int = 4, act_dim: int = 2, latent_dim: int = LATENT_DIM, w_obs=None, w_z=None, bias=None
) -> FrozenPrimitive:
    """A FrozenPrimitive without hidden layer: ``tanh(w_obs @ obs + w_z @ z + bias)``."""
    w_obs = np.zeros((act_dim, obs_dim)) if w_obs is None else np.asarray(w_obs, dtype=np.float64)
    w_z = np.zeros((act_dim, latent_dim)) if w_z is None else np.asarray(w_z, dtype=np.float64)
    bias = np.zeros(act_dim) if bias is None else np.asarray(bias, dtype=np.float64)
    return FrozenPrimitive(
        [(np.concatenate([w_obs, w_z], axis=1), bias)],
        spaces.Box(-2, 2, (obs_dim,), dtype=np.float32),
        spaces.Box(-1, 1, (act_dim,), dtype=np.float32),
        latent_dim,
    )


def constant_primitive(value, **kwargs) -> FrozenPrimitive:
    return linear_primitive(bias=np.arctanh(np.asarray(value, dtype=np.float64)), **kwargs)


def reach_primitive(**kwargs) -> FrozenPrimitive:
    """Moves the point towards its goal: observation [position, goal]."""
    return linear_primitive(w_obs=5.0 * np.array([[-1, 0, 1, 0], [0, -1, 0, 1]]), **kwargs)


@pytest.fixture(scope="module")
def sbd_primitive_path(tmp_path_factory) -> str:
    model = SACSBD("MlpPolicy", PointReach(), latent_dim=5, diversity_coef=0.1, learning_starts=100, seed=0, device="cpu")
    model.learn(300)
    path = tmp_path_factory.mktemp("primitives") / "reach_sbd.zip"
    model.save(path)
    return str(path)


def random_meta_action(env: HierarchicalSkillEnv, rng: np.random.Generator):
    skills = np.array([rng.integers(n) for n in env.skill_counts])
    if not env.behavior:
        return skills
    return {"skill": skills, "z": rng.standard_normal((len(env.skill_counts), env.latent_dim)).astype(np.float32)}


@pytest.mark.parametrize("skill_interval", [1, 3, 5])
def test_meta_steps_and_interval_rewards(skill_interval: int) -> None:
    recorder = Recorder(TwoPointReach(max_steps=23))
    env = HierarchicalSkillEnv(
        recorder, {"a": [reach_primitive(), constant_primitive([0.3, 0.3])], "b": [reach_primitive()]}, skill_interval
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    done, meta_steps, env_steps = False, 0, 0
    while not done:
        before = len(recorder.rewards)
        _, reward, terminated, truncated, info = env.step(random_meta_action(env, rng))
        done = terminated or truncated
        meta_steps += 1
        assert info["env_steps"] == len(recorder.rewards) - before
        assert reward == pytest.approx(sum(recorder.rewards[before:]))
        env_steps += info["env_steps"]
        if not done:
            assert info["env_steps"] == skill_interval
    assert truncated and env_steps == 23 == len(recorder.rewards)
    assert meta_steps == math.ceil(23 / skill_interval)


def test_episode_ending_inside_an_interval_ends_the_meta_step() -> None:
    recorder = Recorder(TwoPointReach(max_steps=50, terminate_at=7))
    env = HierarchicalSkillEnv(recorder, {"a": [reach_primitive()], "b": [reach_primitive()]}, skill_interval=5)
    env.reset(seed=1)
    action = {"skill": np.zeros(2, dtype=np.int64), "z": np.zeros((2, LATENT_DIM), dtype=np.float32)}
    _, reward, terminated, _, info = env.step(action)
    assert not terminated and info["env_steps"] == 5 and info["t"] == 5
    _, reward, terminated, _, info = env.step(action)
    assert terminated and info["env_steps"] == 2 and info["t"] == 7 and len(recorder.rewards) == 7
    assert reward == pytest.approx(sum(recorder.rewards[5:]))  # steps 6 and 7 only: 600 + 700 minus distances
    assert 1290 < reward < 1300


def test_actions_land_on_their_agents_indices() -> None:
    recorder = Recorder(TwoPointReach())
    primitives = {
        "a": [constant_primitive([0.5, -0.25]), constant_primitive([-0.5, 0.75])],
        "b": [constant_primitive([0.1, 0.2])],
    }
    env = HierarchicalSkillEnv(recorder, primitives, behavior=False)
    assert env.action_space == spaces.MultiDiscrete([2, 1])
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0, 0]))
    # agent b owns action entries 0-1, agent a entries 2-3 (TwoPointReach's scrambled layout)
    np.testing.assert_allclose(recorder.actions[-1], [0.1, 0.2, 0.5, -0.25], atol=1e-6)
    np.testing.assert_array_equal(info["skills"], [0, 0])
    _, _, _, _, info = env.step(np.array([1, 0]))
    np.testing.assert_allclose(recorder.actions[-1], [0.1, 0.2, -0.5, 0.75], atol=1e-6)
    assert info["skill_names"] == ("skill 1", "skill 0")
    assert "is_success" in info
    with pytest.raises(ValueError, match="outside the skill counts"):
        env.step(np.array([2, 0]))


def test_primitives_see_their_agents_observation() -> None:
    recorder = Recorder(TwoPointReach())
    env = HierarchicalSkillEnv(recorder, {"a": [reach_primitive()], "b": [reach_primitive()]}, behavior=False)
    obs, _ = env.reset(seed=3)
    env.step(np.array([0, 0]))
    pos_b, pos_a, goal_a, goal_b = obs[0:2], obs[2:4], obs[4:6], obs[6:8]
    expected = np.tanh(5.0 * np.concatenate([goal_b - pos_b, goal_a - pos_a]))
    np.testing.assert_allclose(recorder.actions[-1], expected, rtol=1e-5, atol=1e-6)


def test_z_reaches_the_primitive() -> None:
    recorder = Recorder(TwoPointReach())
    w_z = np.array([[1.0, 0.0], [0.0, -1.0]])
    env = HierarchicalSkillEnv(recorder, {"a": [linear_primitive(w_z=w_z)], "b": [linear_primitive(w_z=w_z)]})
    env.reset(seed=0)
    z = np.array([[0.2, 0.4], [-0.6, 0.8]], dtype=np.float32)
    env.step({"skill": np.zeros(2, dtype=np.int64), "z": z})
    np.testing.assert_allclose(recorder.actions[-1], np.tanh([-0.6, -0.8, 0.2, -0.4]), rtol=1e-5)
    env.step({"skill": np.zeros(2, dtype=np.int64), "z": np.full((2, 2), 9.0, dtype=np.float32)})
    np.testing.assert_allclose(recorder.actions[-1], np.tanh([3.0, -3.0, 3.0, -3.0]), rtol=1e-5)  # clipped to 3
    modular = HierarchicalSkillEnv(
        recorder, {"a": [linear_primitive(w_z=w_z)], "b": [linear_primitive(w_z=w_z)]}, behavior=False
    )
    modular.reset(seed=0)
    modular.step(np.array([0, 0]))
    np.testing.assert_allclose(recorder.actions[-1], 0.0, atol=1e-7)  # Modular: z = 0, the prior's mean


def test_meta_policy_sees_its_slice_and_primitives_the_full_observation() -> None:
    recorder = Recorder(TwoPointReach())
    primitives = {"a": [reach_primitive()], "b": [reach_primitive()]}
    env = HierarchicalSkillEnv(recorder, primitives, behavior=False, meta_obs_indices=[4, 5, 6, 7])
    assert env.observation_space.shape == (4,)
    obs, _ = env.reset(seed=3)
    full = recorder.unwrapped._obs()
    np.testing.assert_array_equal(obs, full[4:8])  # the goals only
    next_obs, *_ = env.step(np.array([0, 0]))
    pos_b, pos_a, goal_a, goal_b = full[0:2], full[2:4], full[4:6], full[6:8]
    expected = np.tanh(5.0 * np.concatenate([goal_b - pos_b, goal_a - pos_a]))  # from the positions it did not see
    np.testing.assert_allclose(recorder.actions[-1], expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(next_obs, recorder.unwrapped._obs()[4:8])
    assert HierarchicalSkillEnv(TwoPointReach(), primitives, behavior=False).observation_space.shape == (8,)


def test_ant_push_meta_policy_does_not_see_the_goal() -> None:
    ant = linear_primitive(obs_dim=47, act_dim=8)
    recorder = Recorder(gym.make("AntPush-v0"))
    env = FlatHybridAction(HierarchicalSkillEnv(recorder, {"ant0": [ant], "ant1": [ant]}, skill_interval=5))
    assert env.observation_space.shape == (94,)
    obs, _ = env.reset(seed=0)
    full = recorder.unwrapped._get_obs()
    np.testing.assert_array_equal(obs, full[:94])
    obs, *_ = env.step(env.action_space.sample())
    assert obs.shape == (94,) and len(recorder.actions) == 5


@pytest.mark.parametrize("indices", [[], [0, 0], [8], [-1], [0.5]])
def test_bad_meta_obs_indices_are_refused(indices) -> None:
    with pytest.raises(ValueError, match="meta_obs_indices"):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [reach_primitive()], "b": [reach_primitive()]}, meta_obs_indices=indices)


def test_zero_z_gives_the_primitives_zero_and_reports_the_chosen_z() -> None:
    recorder = Recorder(TwoPointReach())
    w_z = np.array([[1.0, 0.0], [0.0, -1.0]])
    primitives = {"a": [linear_primitive(w_z=w_z)], "b": [linear_primitive(w_z=w_z)]}
    env = HierarchicalSkillEnv(recorder, primitives, zero_z=True)
    env.reset(seed=0)
    z = np.array([[0.2, 0.4], [-0.6, 9.0]], dtype=np.float32)
    *_, info = env.step({"skill": np.zeros(2, dtype=np.int64), "z": z})
    np.testing.assert_allclose(recorder.actions[-1], 0.0, atol=1e-7)
    np.testing.assert_allclose(info["z"], [[0.2, 0.4], [-0.6, 3.0]])  # chosen (and clipped), not what was given
    env.set_zero_z(False)
    env.step({"skill": np.zeros(2, dtype=np.int64), "z": z})
    np.testing.assert_allclose(recorder.actions[-1], np.tanh([-0.6, -3.0, 0.2, -0.4]), rtol=1e-5)
    from stable_baselines3.common.vec_env import DummyVecEnv

    vec = DummyVecEnv([lambda: FlatHybridAction(HierarchicalSkillEnv(TwoPointReach(), primitives))])
    vec.env_method("set_zero_z", True)  # through the outer wrapper, as an evaluation sets it
    assert vec.get_attr("zero_z") == [True]


def test_zero_z_of_one_agent_leaves_the_other_agents_z() -> None:
    recorder = Recorder(TwoPointReach())
    w_z = np.array([[1.0, 0.0], [0.0, -1.0]])
    primitives = {"a": [linear_primitive(w_z=w_z)], "b": [linear_primitive(w_z=w_z)]}
    env = HierarchicalSkillEnv(recorder, primitives, zero_z=["b"])
    assert env.zero_z == ("b",)
    env.reset(seed=0)
    z = np.array([[0.2, 0.4], [-0.6, 0.5]], dtype=np.float32)
    env.step({"skill": np.zeros(2, dtype=np.int64), "z": z})
    # agent b acts first in the joint action (TwoPointReach's layout), then a
    np.testing.assert_allclose(recorder.actions[-1], np.tanh([0.0, 0.0, 0.2, -0.4]), rtol=1e-5, atol=1e-7)
    env.set_zero_z(["a"])
    env.step({"skill": np.zeros(2, dtype=np.int64), "z": z})
    np.testing.assert_allclose(recorder.actions[-1], np.tanh([-0.6, -0.5, 0.0, 0.0]), rtol=1e-5, atol=1e-7)
    env.set_zero_z([])
    assert env.zero_z == ()


def test_sbd_trained_primitive_from_a_zip(sbd_primitive_path: str) -> None:
    recorder = Recorder(TwoPointReach())
    env = HierarchicalSkillEnv(recorder, {"a": [sbd_primitive_path], "b": [sbd_primitive_path]})
    assert env.latent_dim == 5 and env.skill_names == (("reach_sbd",), ("reach_sbd",))
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = []
    for _ in range(2):
        z = rng.standard_normal((2, 5)).astype(np.float32)
        env.reset(seed=0)
        env.step({"skill": np.zeros(2, dtype=np.int64), "z": z})
        actions.append(recorder.actions[-1])
        # the hierarchical env gives the primitive exactly its agent's observation and z
        primitive = env.skills[0][0]
        np.testing.assert_allclose(actions[-1][2:4], primitive.act(obs[[2, 3, 4, 5]], z[0]), rtol=1e-6)
        np.testing.assert_allclose(actions[-1][0:2], primitive.act(obs[[0, 1, 6, 7]], z[1]), rtol=1e-6)
    assert np.abs(actions[0] - actions[1]).max() > 1e-3  # different z, different action
    flat = FlatHybridAction(env)
    flat.reset(seed=0)
    _, reward, *_ = flat.step(flat.action_space.sample())
    assert np.isfinite(reward)


def test_mismatched_primitives_are_refused() -> None:
    good = reach_primitive()
    with pytest.raises(
        ValueError, match=r"Agent 'a', skill 1 \(skill 1\): the primitive's observation shape is \(5,\), the agent's is \(4,\)"
    ):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [good, linear_primitive(obs_dim=5)], "b": [good]})
    with pytest.raises(
        ValueError, match=r"Agent 'b', skill 0 \(skill 0\): the primitive's action shape is \(3,\), the agent's is \(2,\)"
    ):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [good], "b": [linear_primitive(act_dim=3)]})
    with pytest.raises(ValueError, match=r"Agent 'b', skill 0 .*behavior embedding has size 3, expected 2"):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [good], "b": [linear_primitive(latent_dim=3)]})
    # without behavior embeddings, primitives of different z sizes may be mixed
    HierarchicalSkillEnv(TwoPointReach(), {"a": [good], "b": [linear_primitive(latent_dim=3)]}, behavior=False)
    with pytest.raises(ValueError, match=r"unknown agent\(s\) \['c'\]; no primitive for agent\(s\) \['b'\]"):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [good], "c": [good]})
    with pytest.raises(TypeError, match="agents"):
        HierarchicalSkillEnv(PointReach(), {"a": [good]})
    with pytest.raises(ValueError, match="skill_interval"):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [good], "b": [good]}, skill_interval=0)


def test_modular_composes_primitives_without_z_and_modular_sbd_refuses_them(tmp_path) -> None:
    recorder = Recorder(TwoPointReach())
    without_z = constant_primitive([0.5, -0.25], latent_dim=0)
    without_z.save(tmp_path / "still.npz")
    # Modular: z-free and z-conditioned primitives mixed (the latter get z = 0)
    primitives = {"a": [tmp_path / "still.npz", reach_primitive()], "b": [constant_primitive([0.1, 0.2])]}
    env = HierarchicalSkillEnv(recorder, primitives, behavior=False)
    assert env.latent_dim == 0 and env.skills[0][0].latent_dim == 0 and env.skill_names[0][0] == "still"
    assert env.action_space == spaces.MultiDiscrete([2, 1])
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.array([0, 0]))
    np.testing.assert_allclose(recorder.actions[-1], [0.1, 0.2, 0.5, -0.25], rtol=1e-6)  # b's indices, then a's
    assert np.isfinite(reward) and "z" not in info
    env.step(np.array([1, 0]))
    assert not np.allclose(recorder.actions[-1][2:4], [0.5, -0.25]), "skill 1 of a acts now"
    with pytest.raises(
        ValueError,
        match=r"Agent 'a', skill 0 \(still\): the primitive was trained without a behavior embedding z \(latent_dim 0\); "
        r"Modular-SBD \(behavior=True\) needs primitives that take z",
    ):
        HierarchicalSkillEnv(TwoPointReach(), primitives)


def test_flat_hybrid_action() -> None:
    recorder = Recorder(TwoPointReach())
    w_z = np.eye(2)
    env = HierarchicalSkillEnv(
        recorder, {"a": [constant_primitive([0.5, 0.5]), linear_primitive(w_z=w_z)], "b": [linear_primitive(w_z=w_z)]}
    )
    assert isinstance(env.action_space, spaces.Dict)
    assert env.action_space["skill"] == spaces.MultiDiscrete([2, 1]) and env.action_space["z"].shape == (2, 2)
    flat = FlatHybridAction(env)
    space = flat.action_space
    assert isinstance(space, HybridBox) and space.skill_counts == (2, 1) and space.latent_dim == 2
    assert space.latent_bound == 3.0
    flat.reset(seed=0)
    flat.step(np.array([0.9, 0.2, 0.1, 0.2, 0.3, -0.4], dtype=np.float32))  # skill of a rounds to 1, of b to 0
    np.testing.assert_allclose(recorder.actions[-1], np.tanh([0.3, -0.4, 0.1, 0.2]), rtol=1e-5)
    flat.step(np.array([0.2, 0.0, 0.1, 0.2, 0.3, -0.4], dtype=np.float32))
    np.testing.assert_allclose(recorder.actions[-1], [np.tanh(0.3), np.tanh(-0.4), 0.5, 0.5], rtol=1e-5)
    with pytest.raises(ValueError, match="MultiDiscrete action space that PPO takes as is"):
        FlatHybridAction(
            HierarchicalSkillEnv(TwoPointReach(), {"a": [reach_primitive()], "b": [reach_primitive()]}, behavior=False)
        )
