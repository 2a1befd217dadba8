"""A tiny learn() for SACSBD and every option."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.vec_env import VecNormalize

from sb3_sbd import SACSBD
from sb3_sbd.common.latent_env import LatentVecEnv
from sb3_sbd.sac_sbd.buffers import LatentReplayBuffer

TINY = dict(learning_starts=50, batch_size=32, buffer_size=2000, seed=0)


class SuccessEnv(gym.Env):
    """Ten-step episodes; success when the summed actions end positive."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.total = 0.0
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.total, self.t = 0.0, 0
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        self.total += float(action[0])
        done = self.t >= 10
        info = {"is_success": self.total > 0} if done else {}
        return np.array([self.total / 10, self.t / 10], dtype=np.float32), float(action[0]), False, done, info


@pytest.mark.parametrize("bonus_mode", ["collection", "relabel"])
@pytest.mark.parametrize("diversity_coef", [0.0, 0.1])
def test_learn(bonus_mode, diversity_coef):
    model = SACSBD("MlpPolicy", "Pendulum-v1", bonus_mode=bonus_mode, diversity_coef=diversity_coef, **TINY)
    model.learn(200)
    assert model.num_timesteps == 200
    logged = model.logger.name_to_value
    for key in ("train/discriminator_loss", "train/discriminator_log_likelihood", "train/diversity_bonus", "train/ent_coef"):
        assert key in logged and np.isfinite(logged[key]), key
    if diversity_coef == 0:
        assert logged["train/diversity_bonus"] == 0.0


def test_buffer_follows_the_bonus_mode():
    collection = SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=0.1, **TINY)
    assert isinstance(collection.env, LatentVecEnv), "the training env only adds z"
    buffer = collection.replay_buffer
    assert isinstance(buffer, LatentReplayBuffer) and buffer.bonus_fn is not None
    assert not buffer.relabel and not buffer.bonus_on_next_state
    relabel = SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=0.1, bonus_mode="relabel", bonus_on="next_state", **TINY)
    assert relabel.replay_buffer.relabel and relabel.replay_buffer.bonus_on_next_state
    plain = SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=0.0, **TINY)
    assert plain.replay_buffer.bonus_fn is None, "diversity_coef=0: latent-conditioned SAC without any bonus"


@pytest.mark.parametrize("bonus_on", ["state", "next_state"])
def test_collection_mode_stores_bonus_and_relabel_mode_adds_it_at_sampling(bonus_on):
    # Before learning starts the actions are seeded random ones and neither the discriminator nor the normalisation
    # (no episode ends in 50 Pendulum steps) changes, so the rewards stored with coefficient 0 are the env's own and
    # the difference is exactly the bonus.
    plain = SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=0.0, **TINY).learn(50)
    env_rewards = plain.replay_buffer.rewards[:50, 0]
    for mode in ("collection", "relabel"):
        model = SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=1.0, bonus_mode=mode, bonus_on=bonus_on, **TINY)
        model.learn(50)
        buffer = model.replay_buffer
        batch = buffer._get_samples(np.arange(50))
        states = batch.observations if bonus_on == "state" else batch.next_observations
        bonus = model._bonus(states).detach().numpy()
        assert np.abs(bonus).max() > 1e-3
        other = model._bonus(batch.next_observations if bonus_on == "state" else batch.observations).detach().numpy()
        assert np.abs(bonus - other).max() > 1e-4, "s_t and s' give different bonuses, so the test can tell them apart"
        if mode == "collection":
            np.testing.assert_allclose(buffer.rewards[:50, 0], env_rewards + bonus, rtol=1e-5, atol=1e-5)
            np.testing.assert_allclose(batch.rewards.numpy().ravel(), buffer.rewards[:50, 0])
        else:
            np.testing.assert_allclose(buffer.rewards[:50, 0], env_rewards)
            np.testing.assert_allclose(batch.rewards.numpy().ravel(), env_rewards + bonus, rtol=1e-5, atol=1e-5)


def test_multiple_envs():
    env = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    model = SACSBD("MlpPolicy", env, **TINY)
    model.learn(100)
    assert model.replay_buffer.observations.shape[1:] == (2, 8)


def test_episodic_training_as_the_paper():
    model = SACSBD("MlpPolicy", SuccessEnv(), train_freq=(1, "episode"), gradient_steps=5, **TINY)
    model.learn(100)
    assert model._n_updates == 5 * 5  # episodes 6..10 are past learning_starts=50


class Capture(KVWriter):
    def __init__(self) -> None:
        self.records: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.records.append(dict(key_values))


def test_success_rate_is_logged():
    model = SACSBD("MlpPolicy", SuccessEnv(), **TINY)
    capture = Capture()
    model.set_logger(Logger(None, [capture]))
    model.learn(60, log_interval=1)
    assert len(model.ep_success_buffer) == 6
    rates = [r["rollout/success_rate"] for r in capture.records if "rollout/success_rate" in r]
    assert rates and all(0.0 <= rate <= 1.0 for rate in rates)


def test_default_networks_are_the_reference_codes():
    model = SACSBD("MlpPolicy", "Pendulum-v1", **TINY)
    actor_layers = [m.out_features for m in model.actor.latent_pi if hasattr(m, "out_features")]
    critic_layers = [m.out_features for m in model.critic.qf0 if hasattr(m, "out_features")]
    assert actor_layers == [64, 64]
    assert critic_layers == [64, 64, 1]
    assert model.actor.latent_pi[0].in_features == 3 + 5
    assert model.discriminator.body[0].in_features == 3
    custom = SACSBD("MlpPolicy", "Pendulum-v1", policy_kwargs={"net_arch": [32, 32]}, **TINY)
    assert [m.out_features for m in custom.actor.latent_pi if hasattr(m, "out_features")] == [32, 32]


@pytest.mark.parametrize("latent_dim", [-1, 1.5, True, 1025])
def test_bad_latent_dim(latent_dim):
    with pytest.raises(ValueError, match="latent_dim"):
        SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=latent_dim)


def test_learn_without_z():
    model = SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=0, diversity_coef=0.0, **TINY)
    assert model.observation_space.shape == model.policy.observation_space.shape == model.replay_buffer.obs_shape == (3,)
    assert model.actor.latent_pi[0].in_features == 3 and model.critic.qf0[0].in_features == 3 + 1
    assert model.discriminator is None and model.policy.discriminator is None
    assert len(model.actor.optimizer.param_groups) == 1, "no discriminator parameters in the actor's optimizer"
    assert model.replay_buffer.bonus_fn is None
    heads = th.cat([model.actor.mu.weight.flatten(), model.actor.log_std.weight.flatten()])
    assert heads.abs().max() <= 1e-3, "the actor's heads start near zero, as with z"
    model.learn(200)
    assert model.num_timesteps == 200 and model.policy.obs_normalizer.count.item() > 1
    logged = model.logger.name_to_value
    assert np.isfinite(logged["train/actor_loss"]) and np.isfinite(logged["train/critic_loss"])
    assert not [key for key in logged if "discriminator" in key or "diversity" in key]
    action, z = model.predict(np.zeros(3, dtype=np.float32), deterministic=True)
    assert action.shape == (1,) and z.shape == (0,)
    actions, z = model.predict(np.zeros((4, 3), dtype=np.float32), state=z, episode_start=np.ones(4, dtype=bool))
    assert actions.shape == (4, 1) and z.shape == (4, 0)
    with pytest.raises(ValueError, match=r"latent_dim 0.*state"):
        model.predict(np.zeros(3, dtype=np.float32), state=np.zeros(5))
    with pytest.raises(ValueError, match="no discriminator"):
        model.policy.diversity_bonus(th.zeros(2, 3), 0.1)


def test_no_z_refuses_a_diversity_bonus_and_discriminator_settings():
    with pytest.raises(ValueError, match=r"latent_dim 0 .*diversity_coef must be 0"):
        SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=0)  # the default diversity 0.1
    with pytest.raises(ValueError, match="discriminator_obs_indices and discriminator_weight_decay"):
        SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=0, diversity_coef=0.0, policy_kwargs={"discriminator_obs_indices": [0]})


def test_contradicting_latent_dim_in_policy_kwargs():
    with pytest.raises(ValueError, match="contradicts"):
        SACSBD("MlpPolicy", "Pendulum-v1", latent_dim=5, policy_kwargs={"latent_dim": 3})


def test_bad_bonus_mode_and_coefficient():
    with pytest.raises(ValueError, match="bonus_mode"):
        SACSBD("MlpPolicy", "Pendulum-v1", bonus_mode="later")
    with pytest.raises(ValueError, match="diversity_coef"):
        SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=float("nan"))
    with pytest.raises(ValueError, match="bonus_on"):
        SACSBD("MlpPolicy", "Pendulum-v1", bonus_on="s_prime")
    with pytest.raises(ValueError, match="discriminator_loss_weight"):
        SACSBD("MlpPolicy", "Pendulum-v1", discriminator_loss_weight=0)
    with pytest.raises(ValueError, match="clamp_target_q"):
        SACSBD("MlpPolicy", "Pendulum-v1", clamp_target_q="yes")


def test_unconditionable_observation_space():
    dict_env = gym.wrappers.TransformObservation(
        gym.make("Pendulum-v1"), lambda o: {"x": o}, spaces.Dict({"x": spaces.Box(-8, 8, (3,))})
    )
    with pytest.raises(ValueError, match="flat Box"):
        SACSBD("MlpPolicy", dict_env)


def test_vec_normalize_refused():
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=1))
    with pytest.raises(ValueError, match="VecNormalize"):
        SACSBD("MlpPolicy", env)


def test_discriminator_update_ratio():
    model = SACSBD(
        "MlpPolicy", SuccessEnv(), discriminator_gradient_steps=0.2, train_freq=(1, "episode"), gradient_steps=10, **TINY
    )
    model.learn(70)
    assert model._n_updates == 20  # episodes 6 and 7 are past learning_starts=50
    optimizer_state = model.actor.optimizer.state
    assert {int(optimizer_state[p]["step"]) for p in model.actor.parameters()} == {20}
    steps = {int(optimizer_state[p]["step"]) for p in model.discriminator.parameters()}
    assert steps == {4}, "2 discriminator updates in each episode's 10 SAC steps, in the actor's optimizer"
    for bad in (0, 1.5):
        with pytest.raises(ValueError, match="discriminator_gradient_steps"):
            SACSBD("MlpPolicy", "Pendulum-v1", discriminator_gradient_steps=bad)


def test_time_limit_is_terminal_by_default_as_the_reference():
    model = SACSBD("MlpPolicy", SuccessEnv(), **TINY)
    assert model.timeout_as_terminal and not model.replay_buffer.handle_timeout_termination
    model.learn(30)
    assert model.replay_buffer.dones[9, 0] == 1.0  # the time limit, stored as a terminal state
    samples = model.replay_buffer._get_samples(np.array([9]))
    assert samples.dones.item() == 1.0
    bootstrapping = SACSBD("MlpPolicy", SuccessEnv(), timeout_as_terminal=False, **TINY)
    assert bootstrapping.replay_buffer.handle_timeout_termination
    bootstrapping.learn(30)
    assert bootstrapping.replay_buffer._get_samples(np.array([9])).dones.item() == 0.0


def test_contradicting_timeout_semantics_are_refused():
    with pytest.raises(ValueError, match="handle_timeout_termination"):
        SACSBD("MlpPolicy", SuccessEnv(), replay_buffer_kwargs={"handle_timeout_termination": True}, **TINY)
    with pytest.raises(ValueError, match="timeout_as_terminal"):
        SACSBD("MlpPolicy", SuccessEnv(), timeout_as_terminal="no", **TINY)


def test_output_layers_start_near_zero_as_the_reference():
    model = SACSBD("MlpPolicy", "Pendulum-v1", **TINY)
    for layer in (model.actor.mu, model.actor.log_std, model.discriminator.head):
        assert layer.weight.abs().max() <= 1e-3 and layer.bias.abs().max() <= 1e-3
    observations = th.as_tensor(np.concatenate([np.ones((4, 3)), np.random.default_rng(0).normal(size=(4, 5))], 1))
    # q_phi starts as the prior: the first bonus is about zero
    assert model.policy.diversity_bonus(observations.float(), 1.0).abs().max() < 0.05
    default = SACSBD("MlpPolicy", "Pendulum-v1", policy_kwargs={"near_zero_output_init": False}, **TINY)
    assert default.discriminator.head.weight.abs().max() > 1e-2


def test_discriminator_weight_decay_shrinks_only_the_discriminator(tmp_path):
    def trained(weight_decay):
        model = SACSBD("MlpPolicy", "Pendulum-v1", policy_kwargs={"discriminator_weight_decay": weight_decay}, **TINY)
        model.learn(150)
        return model

    plain, decayed = trained(0.0), trained(5.0)
    groups = decayed.actor.optimizer.param_groups
    assert [group["weight_decay"] for group in groups] == [0, 5.0], "the actor's group has none, q_phi's has it"
    norm = lambda model: sum(p.square().sum() for p in model.discriminator.body.parameters()).item()  # noqa: E731
    assert norm(decayed) < 0.9 * norm(plain)
    decayed.save(tmp_path / "decayed")
    loaded = SACSBD.load(tmp_path / "decayed")
    assert loaded.policy.discriminator_weight_decay == 5.0 and loaded.actor.optimizer.param_groups[1]["weight_decay"] == 5.0
    with pytest.raises(ValueError, match=r"discriminator_weight_decay must be a finite number >= 0, got -0\.1"):
        SACSBD("MlpPolicy", "Pendulum-v1", policy_kwargs={"discriminator_weight_decay": -0.1}, **TINY)
