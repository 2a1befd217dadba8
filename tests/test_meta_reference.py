"""
The reference implementation's meta-policy settings as options: an unbounded z, a state-dependent log-std of z,
scaled categorical entropies, advantages normalised per episode, the time limit as a terminal state; their frozen
copies; the AntPush-v0 yml entries that set them.
"""

from __future__ import annotations

import copy
import itertools
import json
import math

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.distributions import MultiCategoricalDistribution
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from test_hierarchical import linear_primitive, reach_primitive
from toy_envs import HybridBandit, TwoPointReach

import sb3_sbd
from sb3_sbd.common.checks import DEFAULT_SKILL_INTERVAL
from sb3_sbd.common.latent_space import UNBOUNDED_LATENT, HybridBox
from sb3_sbd.common.safe_yaml import read_python_value
from sb3_sbd.composition import FlatHybridAction, FrozenPrimitive, HierarchicalSkillEnv, InputNormalization
from sb3_sbd.composition.advantages import EpisodeAdvantageNormalization, normalize_per_episode
from sb3_sbd.composition.meta_policy import (
    LOG_STD_BOUNDS,
    HybridDistribution,
    MetaPolicy,
    ScaledMultiCategoricalDistribution,
)
from sb3_sbd.experiments.methods import hierarchical_kwargs, hyperparams
from sb3_sbd.experiments.registry import skill_interval

REFERENCE = {"state_dependent_log_std": True, "categorical_entropy_scale": 10.0}


def two_point_env(modular: bool = False, **kwargs):
    def make():
        env = HierarchicalSkillEnv(TwoPointReach(), {"a": [reach_primitive(), reach_primitive()], "b": [reach_primitive()]},
                                   behavior=not modular, **kwargs)  # fmt: skip
        return env if modular else FlatHybridAction(env)

    return make


# --- an unbounded z


def test_unbounded_hybrid_box() -> None:
    box = HybridBox((2, 3), 2, latent_bound=None, seed=0)
    assert box.latent_bound == math.inf and not box.latent_bounded
    assert HybridBox((2,), 2).latent_bounded and not HybridBox((2,), 2, latent_bound=math.inf).latent_bounded
    np.testing.assert_array_equal(box.high[2:], UNBOUNDED_LATENT)  # finite, as SB3 asks of a Box
    assert np.isfinite(box.low).all() and np.isfinite(box.high).all()
    skills, latents = box.split(np.array([1, 2, -50, 7, 1e6, 0.5], dtype=np.float32))
    np.testing.assert_array_equal(skills, [1, 2])
    np.testing.assert_array_equal(latents, [[-50, 7], [1e6, 0.5]])  # nothing clipped
    draws = np.stack([box.sample()[2:] for _ in range(2000)])
    assert np.abs(draws).max() > 3.0  # the prior's tails, not clipped to +-3
    assert "latent_bound=inf" in repr(box)
    with pytest.raises(ValueError, match="latent_bound"):
        HybridBox((2,), 2, latent_bound=float("nan"))


def test_unbounded_z_reaches_the_primitives_unclipped() -> None:
    w_z = np.array([[0.01, 0.0], [0.0, 0.0]])  # action 0 = tanh(0.01 z_0): 3 and 50 give different actions
    skills = {"a": [linear_primitive(w_z=w_z)], "b": [linear_primitive(w_z=w_z)]}
    actions = {}
    for bound in (3.0, None):
        env = HierarchicalSkillEnv(TwoPointReach(), skills, latent_bound=bound)
        env.reset(seed=0)
        z = np.array([[50.0, 0.0], [-50.0, 0.0]], dtype=np.float32)
        _, _, _, _, info = env.step({"skill": np.array([0, 0]), "z": z})
        actions[bound] = np.tanh(0.01 * info["z"][:, 0])
        if bound is None:
            assert env.action_space["z"].high[0, 0] == np.inf
            np.testing.assert_array_equal(info["z"], z)
            flat = FlatHybridAction(env).action_space
            assert isinstance(flat, HybridBox) and not flat.latent_bounded
        else:
            np.testing.assert_array_equal(info["z"][:, 0], [3.0, -3.0])
    assert not np.allclose(actions[3.0], actions[None])
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step({"skill": np.array([0, 0]), "z": np.full((2, 2), np.inf, dtype=np.float32)})


def test_a_normalised_primitive_clips_an_unbounded_z_as_the_reference() -> None:
    """The primitive's own input normalisation bounds z: raw +-200, then +-5 after standardising."""
    base = linear_primitive(w_z=np.array([[0.5, 0.0], [0.0, 0.5]]))
    normalization = InputNormalization(np.zeros(6), np.ones(6))
    primitive = FrozenPrimitive(base.weights, base.observation_space, base.action_space, 2, normalization=normalization)
    obs = np.zeros(4, dtype=np.float32)
    np.testing.assert_array_equal(primitive.act(obs, np.array([1e6, -1e6])), primitive.act(obs, np.array([5.0, -5.0])))
    assert not np.allclose(primitive.act(obs, np.array([4.0, 0.0])), primitive.act(obs, np.array([5.0, 0.0])))
    ant = sb3_sbd.load_primitive("ant/up")  # the shipped primitives that the AntPush entries compose all normalise
    assert ant.normalization is not None and ant.normalization.normalized_clip == 5.0


# --- a state-dependent log-std, scaled categorical entropies


def test_state_dependent_log_std_is_an_output_of_the_actor() -> None:
    space = HybridBox((2, 3), 2, latent_bound=None)
    policy = MetaPolicy(spaces.Box(-1, 1, (3,)), space, lambda _: 3e-4, log_std_init=-0.5, **REFERENCE)
    assert policy.action_net.out_features == 5 + 2 * 4 and policy.log_std.numel() == 0
    obs = th.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    std = policy.get_distribution(obs).distribution.stddev
    th.testing.assert_close(std, th.full((2, 4), math.exp(-0.5)), atol=0.05, rtol=0)  # starts near log_std_init
    with th.no_grad():
        policy.action_net.weight[-4:].normal_()
    std = policy.get_distribution(obs).distribution.stddev
    assert not th.allclose(std[0], std[1])  # depends on the state
    # the log-std head learns from PPO's loss
    policy.get_distribution(obs).log_prob(th.zeros(2, 6)).sum().backward()
    assert policy.action_net.weight.grad[-4:].abs().sum() > 0
    with th.no_grad():
        policy.action_net.bias[-4:] = 100.0
    std = policy.get_distribution(obs).distribution.stddev
    assert std.max().item() == pytest.approx(math.exp(LOG_STD_BOUNDS[1]))  # clamped as the reference
    with pytest.raises(ValueError, match="HybridBox"):
        MetaPolicy(spaces.Box(-1, 1, (3,)), spaces.MultiDiscrete([2, 3]), lambda _: 3e-4, state_dependent_log_std=True)
    with pytest.raises(ValueError, match="categorical_entropy_scale"):
        MetaPolicy(spaces.Box(-1, 1, (3,)), space, lambda _: 3e-4, categorical_entropy_scale=-1.0)


def test_categorical_entropy_scale() -> None:
    params = th.randn(5, 2 + 3 + 4, generator=th.Generator().manual_seed(0))
    log_std = th.full((4,), -0.3)
    plain = HybridDistribution([2, 3], 2).proba_distribution(params, log_std)
    scaled = HybridDistribution([2, 3], 2, categorical_entropy_scale=10.0).proba_distribution(params, log_std)
    categorical = sum(c.entropy() for c in plain.categoricals)
    gaussian = plain.distribution.entropy().sum(dim=1)
    th.testing.assert_close(scaled.entropy(), gaussian + 10.0 * categorical)
    th.testing.assert_close(plain.entropy(), gaussian + categorical)

    box = spaces.Box(-1, 1, (3,))
    default = MetaPolicy(box, spaces.MultiDiscrete([2, 3]), lambda _: 3e-4)
    assert type(default.action_dist) is MultiCategoricalDistribution  # what saved Modular policies were built with
    modular = MetaPolicy(box, spaces.MultiDiscrete([2, 3]), lambda _: 3e-4, categorical_entropy_scale=10.0)
    assert isinstance(modular.action_dist, ScaledMultiCategoricalDistribution)
    obs = th.rand(4, 3)
    th.testing.assert_close(
        modular.get_distribution(obs).entropy(), 10.0 * MultiCategoricalDistribution([2, 3]).proba_distribution(
            modular.action_net(modular.mlp_extractor.forward_actor(obs))).entropy()
    )  # fmt: skip


@pytest.mark.parametrize("modular", [False, True])
def test_reference_settings_train_save_load_and_freeze(tmp_path, modular: bool) -> None:
    kwargs = {"categorical_entropy_scale": 10.0} if modular else REFERENCE
    env_kwargs = {"timeout_as_terminal": True} | ({} if modular else {"latent_bound": None})
    vec = VecNormalize(DummyVecEnv([two_point_env(modular, **env_kwargs)]), norm_reward=False, clip_obs=5.0)
    model = PPO(MetaPolicy, vec, n_steps=64, batch_size=32, n_epochs=2, ent_coef=-1e-4, normalize_advantage=False,
                policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]}, **kwargs}, seed=0, device="cpu")  # fmt: skip
    model.learn(128, callback=EpisodeAdvantageNormalization())
    assert len(model.policy.mlp_extractor.policy_net) == 4  # 2 x (Linear, ReLU)
    if not modular:
        with th.no_grad():  # means far outside the old +-3 bound: the frozen policy must not clip them
            model.policy.action_net.bias[5:9] = th.tensor([8.0, -9.0, 10.0, -11.0])
    model.save(tmp_path / "meta")
    loaded = PPO.load(tmp_path / "meta", device="cpu")
    assert loaded.policy.categorical_entropy_scale == 10.0
    raw = np.stack([two_point_env(modular, **env_kwargs)().reset(seed=s)[0] for s in range(20)])
    expected, _ = model.predict(vec.normalize_obs(raw), deterministic=True)
    np.testing.assert_array_equal(loaded.predict(vec.normalize_obs(raw), deterministic=True)[0], expected)
    path = sb3_sbd.save_meta_policy(model, tmp_path / "meta.npz")
    meta = sb3_sbd.load_meta_policy(path)
    actual, _ = meta.predict(raw)
    if modular:
        np.testing.assert_array_equal(actual, expected)
        return
    assert loaded.policy.state_dependent_log_std
    header = json.loads(str(np.load(path)["header"]))
    assert header["action_space"]["latent_bound"] is None
    assert not meta.action_space.latent_bounded
    np.testing.assert_array_equal(actual[:, :2], expected[:, :2])
    np.testing.assert_allclose(actual[:, 2:], expected[:, 2:], atol=1e-5)
    assert np.abs(actual[:, 2:]).max() > 5.0  # unclipped means


def test_old_meta_policy_files_still_load() -> None:
    meta = sb3_sbd.load_shipped_meta_policy("JacoBarMoving-v0", "modular-sbd")  # written before these options
    assert isinstance(meta.action_space, HybridBox) and meta.action_space.latent_bound == 3.0
    obs = np.zeros(meta.obs_dim)
    assert np.abs(meta.predict(obs)[0][meta.action_space.n_agents :]).max() <= 3.0


# --- advantages per episode


def test_normalize_per_episode() -> None:
    rng = np.random.default_rng(0)
    advantages = rng.normal(3.0, 5.0, (10, 2)).astype(np.float32)
    starts = np.zeros((10, 2), dtype=np.float32)
    starts[[0, 4, 9], 0] = 1  # env 0: segments 0-3, 4-8 and the one-step 9
    out = normalize_per_episode(advantages, starts)
    assert out.dtype == np.float32
    for column, segments in ((0, [(0, 4), (4, 9)]), (1, [(0, 10)])):
        for begin, end in segments:
            assert abs(out[begin:end, column].mean()) < 1e-6 and out[begin:end, column].std() == pytest.approx(1, abs=1e-5)
    assert out[9, 0] == 0.0  # a segment that does not vary: zero, as the reference
    np.testing.assert_allclose(out[:4, 0], (advantages[:4, 0] - advantages[:4, 0].mean()) / advantages[:4, 0].std(),
                               rtol=1e-5)  # fmt: skip


class _Record(BaseCallback):
    """Copies the buffer's advantages and returns at the end of every rollout."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer
        self.seen.append((buffer.advantages.copy(), buffer.returns.copy(), buffer.episode_starts.copy()))


def test_episode_advantage_normalization_in_ppo() -> None:
    env = make_vec_env(two_point_env(), n_envs=2, seed=0)
    model = PPO(MetaPolicy, env, n_steps=50, batch_size=50, n_epochs=1, normalize_advantage=False, seed=0, device="cpu")
    before, after = _Record(), _Record()
    model.learn(200, callback=CallbackList([before, EpisodeAdvantageNormalization(), after]))
    assert len(after.seen) == 2
    for (raw, returns, starts), (normalised, returns_after, _) in zip(before.seen, after.seen, strict=True):
        np.testing.assert_array_equal(returns_after, returns)  # the value targets are untouched
        assert abs(raw.std() - 1.0) > 0.1  # SB3's advantages were not normalised already
        np.testing.assert_array_equal(normalised, normalize_per_episode(raw, starts))
        for column in range(2):
            bounds = [0, *np.flatnonzero(starts[1:, column] > 0) + 1, 50]
            lengths = np.diff(bounds)
            assert (lengths >= 10).all()  # TwoPointReach's 20-step episodes: every segment has a spread
            for begin, end in itertools.pairwise(bounds):
                segment = normalised[begin:end, column]
                assert abs(segment.mean()) < 1e-5 and segment.std() == pytest.approx(1.0, abs=1e-4)
    with pytest.raises(ValueError, match="normalize_advantage=False"):
        PPO(MetaPolicy, env, n_steps=50, batch_size=50, device="cpu").learn(50, callback=EpisodeAdvantageNormalization())


# --- the time limit as a terminal state


@pytest.mark.parametrize("timeout_as_terminal", [False, True])
def test_timeout_as_terminal(timeout_as_terminal: bool) -> None:
    vec = DummyVecEnv([two_point_env(timeout_as_terminal=timeout_as_terminal)])
    vec.reset()
    action = np.zeros((1, 2 + 4), dtype=np.float32)
    steps = 0
    while True:
        _, _, dones, infos = vec.step(action)
        steps += 1
        if dones[0]:
            break
    assert steps == 20  # TwoPointReach's time limit
    assert infos[0]["TimeLimit.truncated"] is (not timeout_as_terminal)  # what PPO bootstraps from
    env = two_point_env(timeout_as_terminal=timeout_as_terminal)()
    env.reset(seed=0)
    for _ in range(20):
        _, _, terminated, truncated, _ = env.step(action[0])
    assert (terminated, truncated) == (timeout_as_terminal, not timeout_as_terminal)


# --- the AntPush-v0 entries


@pytest.mark.parametrize("method", ["modular-sbd", "modular"])
def test_ant_push_entries_set_the_reference_values(method: str) -> None:
    entry = hyperparams(method, "AntPush-v0")
    policy_kwargs = read_python_value(entry["policy_kwargs"])
    assert policy_kwargs["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
    assert policy_kwargs["categorical_entropy_scale"] == 10.0
    assert entry["ent_coef"] == -1e-4 and entry["normalize_advantage"] is False
    assert "sb3_sbd.composition.advantages.EpisodeAdvantageNormalization" in entry["callback"]
    kwargs = hierarchical_kwargs(entry)
    assert kwargs["timeout_as_terminal"] is True
    if method == "modular-sbd":
        assert policy_kwargs["state_dependent_log_std"] is True and kwargs["latent_bound"] is None
    for task in ("JacoPickPushPlace-v0", "JacoBarMoving-v0"):  # their shipped meta policies' settings, unchanged
        jaco = hyperparams(method, task)
        assert "policy_kwargs" not in jaco and "normalize_advantage" not in jaco and jaco["ent_coef"] == 1e-4
        assert not {"latent_bound", "timeout_as_terminal"} & set(hierarchical_kwargs(jaco))


@pytest.mark.parametrize("method", ["modular-sbd", "modular", "rl", "marl-sbd"])
def test_skill_interval_of_an_entry_counts_env_steps_per_training_step(method: str) -> None:
    # the reference's T_low: 1 on the Jaco tasks, 5 on Ant Push; a non-modular run's steps are env steps
    modular = method.startswith("modular")
    assert skill_interval(hyperparams(method, "AntPush-v0")) == (5 if modular else 1)
    assert skill_interval(hyperparams(method, "JacoPickPushPlace-v0")) == 1
    entry = copy.deepcopy(hyperparams(method, "AntPush-v0"))
    if modular:  # the wrapper's default where an entry gives no interval
        (wrapper,) = [w for w in entry["env_wrapper"] if isinstance(w, dict) and "HierarchicalSkillEnv" in next(iter(w))]
        next(iter(wrapper.values())).pop("skill_interval")
        assert skill_interval(entry) == DEFAULT_SKILL_INTERVAL


def test_ant_push_composed_env_is_unbounded_and_terminal_at_the_time_limit() -> None:
    env = sb3_sbd.make_composed_env("AntPush-v0", "modular-sbd")
    assert isinstance(env.action_space, HybridBox) and not env.action_space.latent_bounded
    assert env.unwrapped is not env and env.get_wrapper_attr("timeout_as_terminal") is True
    env.close()


def test_ppo_learns_the_hybrid_bandit_with_a_state_dependent_log_std() -> None:
    """PPO with the state-dependent log-std still solves the hybrid bandit (the distribution's gradients are right)."""
    env = make_vec_env(HybridBandit, n_envs=4, seed=0)
    model = PPO(MetaPolicy, env, n_steps=128, batch_size=128, n_epochs=10, learning_rate=3e-3, seed=0, device="cpu",
                policy_kwargs={"state_dependent_log_std": True})  # fmt: skip
    model.learn(8_000)
    actions, _ = model.predict(np.eye(2, dtype=np.float32), deterministic=True)
    skills, latents = HybridBox((2, 3), 2).split(actions)
    np.testing.assert_array_equal(skills, [[0, 1], [1, 2]])
    assert np.all(latents[0] < -0.5) and np.all(latents[1] > 0.5)
