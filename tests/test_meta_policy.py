"""The hybrid categorical x Gaussian distribution and the meta policy, under stock PPO."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from toy_envs import HybridBandit

from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition.meta_policy import META_NET_ARCH, HybridDistribution, MetaPolicy


def make_distribution(batch: int = 7, seed: int = 0) -> tuple[HybridDistribution, th.Tensor, th.Tensor]:
    generator = th.Generator().manual_seed(seed)
    dist = HybridDistribution(skill_counts=[2, 3], latent_dim=2)
    params = th.randn(batch, 2 + 3 + 4, generator=generator)
    log_std = th.randn(4, generator=generator) * 0.3
    return dist.proba_distribution(params, log_std), params, log_std


def test_hybrid_box_layout() -> None:
    box = HybridBox(skill_counts=(2, 3), latent_dim=2, seed=0)
    assert box.shape == (2 + 2 * 2,)
    np.testing.assert_array_equal(box.low[:2], [0, 0])
    np.testing.assert_array_equal(box.high[:2], [1, 2])
    np.testing.assert_array_equal(box.low[2:], -3.0)
    np.testing.assert_array_equal(box.high[2:], 3.0)
    skills, latents = box.split(np.array([0.6, 7.0, 1, 2, 3, 4], dtype=np.float32))
    np.testing.assert_array_equal(skills, [1, 2])  # rounded, then clipped to the agent's range
    np.testing.assert_array_equal(latents, [[1, 2], [3, 3]])  # clipped to the bound
    np.testing.assert_array_equal(box.join(skills, latents), [1, 2, 1, 2, 3, 3])
    for _ in range(20):
        sample = box.sample()
        assert box.contains(sample) and np.all(sample[:2] == np.rint(sample[:2]))
    with pytest.raises(ValueError, match="at least one skill"):
        HybridBox(skill_counts=(2, 0), latent_dim=2)


def test_log_prob_and_entropy_match_torch_distributions() -> None:
    dist, params, log_std = make_distribution()
    logits0, logits1, means = params[:, :2], params[:, 2:5], params[:, 5:]
    cat0, cat1 = th.distributions.Categorical(logits=logits0), th.distributions.Categorical(logits=logits1)
    normal = th.distributions.Normal(means, log_std.exp().expand_as(means))
    skills = th.stack([cat0.sample(), cat1.sample()], dim=1)
    latents = normal.sample()
    actions = th.cat([skills.float(), latents], dim=1)

    expected = cat0.log_prob(skills[:, 0]) + cat1.log_prob(skills[:, 1]) + normal.log_prob(latents).sum(dim=1)
    th.testing.assert_close(dist.log_prob(actions), expected)
    expected_entropy = cat0.entropy() + cat1.entropy() + normal.entropy().sum(dim=1)
    th.testing.assert_close(dist.entropy(), expected_entropy)

    # a skill that travelled as a slightly perturbed float is rounded to its index
    th.testing.assert_close(dist.log_prob(actions + th.tensor([0.2, -0.3, 0, 0, 0, 0])), expected)


def test_sample_and_mode() -> None:
    dist, params, _ = make_distribution(batch=2000)
    samples = dist.sample()
    assert samples.shape == (2000, 6)
    assert set(samples[:, 0].unique().tolist()) <= {0.0, 1.0} and set(samples[:, 1].unique().tolist()) <= {0.0, 1.0, 2.0}
    mode = dist.mode()
    th.testing.assert_close(mode[:, 0], params[:, :2].argmax(dim=1).float())
    th.testing.assert_close(mode[:, 1], params[:, 2:5].argmax(dim=1).float())
    th.testing.assert_close(mode[:, 2:], params[:, 5:])
    # empirical skill frequencies follow the softmax of the logits (one row repeated)
    row = th.full((4000, 9), 0.0)
    row[:, :2] = th.tensor([0.0, 1.0])
    freq = dist.proba_distribution(row, th.zeros(4)).sample()[:, 0].mean().item()
    assert abs(freq - th.sigmoid(th.tensor(1.0)).item()) < 0.03


def test_policy_builds_hybrid_head_with_paper_architecture() -> None:
    model = PPO(MetaPolicy, HybridBandit(), n_steps=64, batch_size=32, seed=0, device="cpu")
    policy = model.policy
    assert isinstance(policy.action_dist, HybridDistribution)
    assert policy.action_net.out_features == 2 + 3 + 2 * 2  # logits of both agents, then the embedding means
    assert policy.log_std.shape == (4,)
    hidden = [m for m in policy.mlp_extractor.policy_net if isinstance(m, th.nn.Linear)]
    assert [m.out_features for m in hidden] == META_NET_ARCH["pi"]
    assert all(isinstance(m, th.nn.ReLU) for m in policy.mlp_extractor.policy_net if not isinstance(m, th.nn.Linear))
    obs = th.as_tensor(np.eye(2, dtype=np.float32))
    actions, _, log_prob = policy(obs)
    _, log_prob_again, entropy = policy.evaluate_actions(obs, actions)
    th.testing.assert_close(log_prob, log_prob_again)
    assert entropy is not None and entropy.shape == (2,)


def test_policy_on_multidiscrete_and_refusals() -> None:
    modular = MetaPolicy(spaces.Box(-1, 1, (3,)), spaces.MultiDiscrete([2, 3]), lambda _: 3e-4)
    assert modular.action_net.out_features == 5
    with pytest.raises(ValueError, match="HybridBox"):
        MetaPolicy(spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), lambda _: 3e-4)
    with pytest.raises(ValueError, match="gSDE"):
        MetaPolicy(spaces.Box(-1, 1, (3,)), HybridBox((2,), 2), lambda _: 3e-4, use_sde=True)


def test_ppo_learns_hybrid_bandit() -> None:
    env = make_vec_env(HybridBandit, n_envs=4, seed=0)
    model = PPO(MetaPolicy, env, n_steps=128, batch_size=128, n_epochs=10, learning_rate=3e-3, seed=0, device="cpu")
    before, _ = evaluate_policy(model, env, n_eval_episodes=100, deterministic=False)
    model.learn(8_000)
    after, _ = evaluate_policy(model, env, n_eval_episodes=100, deterministic=True)
    assert before < 0.5
    assert after > 1.7, (before, after)
    # the deterministic action picks each agent's rewarded skill and the mean embedding (near the target)
    actions, _ = model.predict(np.eye(2, dtype=np.float32), deterministic=True)
    skills, latents = HybridBox((2, 3), 2).split(actions)
    np.testing.assert_array_equal(skills, [[0, 1], [1, 2]])
    assert np.all(latents[0] < -0.5) and np.all(latents[1] > 0.5)


def test_save_load_roundtrip(tmp_path) -> None:
    env = HybridBandit()
    model = PPO(MetaPolicy, env, n_steps=64, batch_size=32, seed=0, device="cpu")
    model.learn(128)
    model.save(tmp_path / "meta")
    loaded = PPO.load(tmp_path / "meta", env=env, device="cpu")
    assert isinstance(loaded.policy, MetaPolicy) and isinstance(loaded.action_space, HybridBox)
    assert loaded.action_space.skill_counts == (2, 3) and loaded.action_space.latent_dim == 2
    for (name, value), (name_loaded, value_loaded) in zip(
        model.policy.state_dict().items(), loaded.policy.state_dict().items(), strict=True
    ):
        assert name == name_loaded
        th.testing.assert_close(value, value_loaded)
    obs = np.random.default_rng(0).uniform(0, 1, (16, 2)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    policy_path = tmp_path / "policy.pth"
    model.policy.save(policy_path)
    policy = MetaPolicy.load(policy_path, device="cpu")
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], policy.predict(obs, deterministic=True)[0])
