"""SACSBD trained as the paper's reference trains it: normalised inputs, target clamp, bonus on s_t, policy from step 0."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_sbd import SACSBD, FrozenPrimitive

EPISODIC = dict(train_freq=(1, "episode"), gradient_steps=3, batch_size=16, buffer_size=5000, seed=0)


class CountingEnv(gym.Env):
    """Ten-step episodes; the observation is (a scale times) the step count and a fixed offset per episode."""

    def __init__(self, scale: float = 1.0) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, (2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.scale = scale
        self.t = 0
        self.offset = 0.0

    def _obs(self) -> np.ndarray:
        return np.array([self.scale * self.t, self.offset], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.offset = 0, float(self.np_random.uniform(3.0, 5.0))
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        return self._obs(), float(action[0]), False, self.t >= 10, {}


def episode_observations(model: SACSBD, episodes: int) -> np.ndarray:
    """Every observation (with z) of the first ``episodes`` 10-step episodes, the last one of each included."""
    buffer = model.replay_buffer
    rows = []
    for k in range(episodes):
        rows.append(buffer.observations[10 * k : 10 * k + 10, 0])
        rows.append(buffer.next_observations[10 * k + 9 : 10 * k + 10, 0])
    return np.concatenate(rows).astype(np.float64)


def reference_statistics(observations: np.ndarray, std_floor: float = 1e-2) -> tuple[np.ndarray, np.ndarray]:
    """rl/normalizer.py of the reference: a count that starts at 1, clipped sums, a floored std."""
    clipped = np.clip(observations, -200, 200)
    count = 1 + len(clipped)
    mean = clipped.sum(0) / count
    return mean, np.sqrt(np.maximum(std_floor**2, np.square(clipped).sum(0) / count - mean**2))


def test_statistics_follow_the_reference_rule_after_each_episodes_update():
    model = SACSBD("MlpPolicy", CountingEnv(), **EPISODIC)
    counts_at_update = []
    original = model.train

    def train(gradient_steps, batch_size):
        counts_at_update.append(model.policy.obs_normalizer.count.item())
        original(gradient_steps, batch_size)

    model.train = train
    model.learn(50)
    # Each episode's update still uses the statistics before it; the episode enters them afterwards.
    assert counts_at_update == [1.0, 12.0, 23.0, 34.0, 45.0]
    normalizer = model.policy.obs_normalizer
    assert normalizer.count.item() == 1 + 5 * 11
    mean, std = reference_statistics(episode_observations(model, 5))
    np.testing.assert_allclose(normalizer.mean.numpy(), mean, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(normalizer.std.numpy(), std, rtol=1e-6, atol=1e-7)
    assert normalizer.std[0] > 1.0 and normalizer.std[1] < 0.9, "statistics of the observation and of z, per feature"


def test_replay_buffer_keeps_raw_observations():
    model = SACSBD("MlpPolicy", CountingEnv(scale=300.0), **EPISODIC).learn(20)
    np.testing.assert_array_equal(model.replay_buffer.observations[:10, 0, 0], 300.0 * np.arange(10))
    np.testing.assert_array_equal(model.replay_buffer.next_observations[9, 0, 0], 3000.0)


@pytest.mark.parametrize("normalize", [True, False])
def test_every_network_reads_normalised_inputs_at_act_and_train_time(normalize):
    model = SACSBD("MlpPolicy", CountingEnv(scale=300.0), policy_kwargs=dict(normalize_observations=normalize), **EPISODIC)
    largest: dict[str, float] = {}

    def record(name):
        def hook(module, inputs):
            largest[name] = max(largest.get(name, 0.0), float(inputs[0].abs().max()))

        return hook

    for name in ("critic", "critic_target", "discriminator"):
        getattr(model.policy, name).register_forward_pre_hook(record(name))
    # the actor's own layers: SACSBD's fast paths (sampling, the gradient step) call them without Actor.forward
    model.policy.actor.latent_pi.register_forward_pre_hook(record("actor"))
    model.learn(40)
    assert set(largest) == {"actor", "critic", "critic_target", "discriminator"}
    if normalize:
        assert max(largest.values()) <= 5.0 + 1e-6
    else:
        assert min(largest.values()) >= 300.0, "without normalisation the raw inputs reach the networks"


def test_frozen_primitive_acts_as_the_trained_policy(tmp_path):
    model = SACSBD("MlpPolicy", CountingEnv(), **EPISODIC).learn(60)
    normalizer = model.policy.obs_normalizer
    assert normalizer.count.item() > 1 and float(normalizer.mean.abs().min()) > 0, "the statistics moved"
    rng = np.random.default_rng(0)
    obs = rng.uniform([0, 3], [10, 5], (32, 2)).astype(np.float32)
    z = rng.standard_normal((32, 5)).astype(np.float32)
    expected, _ = model.predict(obs, state=z, deterministic=True)
    model.save(tmp_path / "model.zip")
    FrozenPrimitive.from_model(model).save(tmp_path / "primitive.npz")
    for primitive in (
        FrozenPrimitive.from_model(model),
        FrozenPrimitive.load(tmp_path / "model.zip"),
        FrozenPrimitive.load(tmp_path / "primitive.npz"),
    ):
        np.testing.assert_allclose(primitive.act(obs, z), expected, rtol=0, atol=1e-6)
        states, latents = model.policy.discriminator_inputs(th.as_tensor(np.concatenate([obs, z], axis=1)))
        np.testing.assert_allclose(
            primitive.discriminator_log_prob(obs, z), model.discriminator.log_prob(states, latents).detach().numpy(), rtol=1e-5
        )
    frozen = FrozenPrimitive.from_model(model)
    raw = FrozenPrimitive(frozen.weights, frozen.observation_space, frozen.action_space, frozen.latent_dim)
    assert np.abs(raw.act(obs, z) - expected).max() > 1e-3, "the statistics matter for these inputs"


@pytest.mark.parametrize("clamp", [True, False])
def test_target_q_is_clamped_to_one_over_one_minus_gamma(clamp):
    model = SACSBD("MlpPolicy", CountingEnv(), clamp_target_q=clamp, diversity_coef=0.0, gamma=0.99, **EPISODIC)
    model.learn(10)  # one episode and its update
    buffer = model.replay_buffer
    buffer.rewards[: buffer.pos] = 1000.0
    data = buffer._get_samples(np.arange(buffer.pos))
    with th.no_grad():
        current = model.critic(model.policy.normalize(data.observations), data.actions)
    model.train(1, batch_size=256)  # one update on these transitions (drawn with replacement)
    loss = model.logger.name_to_value["train/critic_loss"]
    clamped_loss = 0.5 * sum(float(((q - 100.0) ** 2).mean()) for q in current)
    if clamp:
        assert abs(loss - clamped_loss) < 0.05 * clamped_loss
    else:
        assert loss > 50 * clamped_loss


def test_policy_acts_from_the_first_step():
    model = SACSBD("MlpPolicy", CountingEnv(), **EPISODIC)
    assert model.learning_starts == 0
    uniform, acted = [], []
    original = model.action_space.sample
    model.action_space.sample = lambda *args: uniform.append(1) or original(*args)  # SB3's warm-up draws from it
    # the actor's passes on one observation (the env step's; the gradient steps pass batches of 16 or 32)
    model.policy.actor.latent_pi.register_forward_pre_hook(lambda module, inputs: acted.append(len(inputs[0])))
    model.learn(20)
    assert not uniform and acted.count(1) == 20, "every action came from the policy, none from a uniform warm-up"


def test_collection_bonus_is_that_of_the_discriminator_and_statistics_that_acted():
    model = SACSBD("MlpPolicy", CountingEnv(), diversity_coef=1.0, learning_rate=1e-2, **EPISODIC)
    expected = np.zeros(60, dtype=np.float32)
    original = model.collect_rollouts

    def collect(*args, **kwargs):
        start = model.replay_buffer.pos
        result = original(*args, **kwargs)
        rows = np.arange(start, model.replay_buffer.pos)
        with th.no_grad():  # the discriminator and the statistics are those the rollout ran with
            expected[rows] = model._bonus(th.as_tensor(model.replay_buffer.observations[rows, 0])).numpy()
        return result

    model.collect_rollouts = collect
    model.learn(60)
    buffer = model.replay_buffer
    env_rewards = buffer.actions[:60, 0, 0]  # CountingEnv pays the action
    np.testing.assert_allclose(buffer.rewards[:60, 0], env_rewards + expected, rtol=1e-5, atol=1e-5)
    with th.no_grad():
        now = model._bonus(th.as_tensor(buffer.observations[:60, 0])).numpy()
    assert np.abs(now - expected).max() > 1e-3, "discriminator and statistics changed between rollouts"
