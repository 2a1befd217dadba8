"""SACSBD's gradient step against the plain form of SB3's SAC update and against SAC.train: the same losses and parameters."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from sb3_sbd import SACSBD
from sb3_sbd.sac_sbd.squashed_gaussian import sample_with_log_prob, supports_fast_sample

ENV = "Pendulum-v1"


def trained_model(**kwargs) -> SACSBD:
    model = SACSBD("MlpPolicy", ENV, seed=0, batch_size=64, gradient_steps=5, train_freq=(1, "episode"), **kwargs)
    model.learn(400)
    return model


def test_sample_matches_sb3_actor() -> None:
    model = trained_model()
    observations = model.policy.normalize(th.as_tensor(model.replay_buffer.observations[:128, 0]))
    th.manual_seed(3)
    expected_actions, expected_log_prob = model.actor.action_log_prob(observations)
    th.manual_seed(3)
    actions, log_prob = sample_with_log_prob(model.actor, observations)
    assert th.allclose(actions, expected_actions, atol=1e-6)
    assert th.allclose(log_prob, expected_log_prob, atol=1e-4)


def test_noise_of_one_pass_is_that_of_two() -> None:
    """The gradient step samples s and s' in one pass: the noise must be what SB3's two passes draw."""
    th.manual_seed(0)
    first, second = th.randn(256, 9), th.randn(256, 9)
    th.manual_seed(0)
    both = th.randn(512, 9)
    assert th.equal(th.cat([first, second]), both)


def parameters(model: SACSBD) -> list[th.Tensor]:
    tensors = [*model.policy.parameters(), *([model.log_ent_coef] if model.log_ent_coef is not None else [])]
    return [tensor.detach().clone() for tensor in tensors]


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"bonus_on": "next_state", "discriminator_gradient_steps": 0.5},
        {"ent_coef": 0.1},
        {"latent_dim": 0, "diversity_coef": 0.0},  # no z, no discriminator
    ],
)
def test_gradient_step_equals_reference(kwargs, monkeypatch) -> None:
    model, reference = trained_model(**kwargs), trained_model(**kwargs)
    start = parameters(model)
    assert all(th.equal(a, b) for a, b in zip(start, parameters(reference), strict=True))
    assert supports_fast_sample(model.actor)
    reference._gradient_step = reference._reference_gradient_step  # type: ignore[method-assign]
    records = []
    for algo in (model, reference):
        logged: dict[str, float] = {}
        monkeypatch.setattr(algo.logger, "record", lambda key, value, exclude=None, logged=logged: logged.update({key: value}))
        np.random.seed(1)
        th.manual_seed(1)
        algo.train(20, batch_size=64)
        records.append(logged)
    for fast, plain in zip(parameters(model), parameters(reference), strict=True):
        assert th.allclose(fast, plain, atol=1e-5), (fast - plain).abs().max()
    assert records[0].keys() == records[1].keys()
    for key in records[0]:
        assert records[0][key] == pytest.approx(records[1][key], rel=1e-4, abs=1e-5), key
    assert ("train/discriminator_loss" in records[0]) is (model.latent_dim > 0)
    # the step moved the parameters: the comparison is not of two untouched copies
    assert not all(th.equal(a, b) for a, b in zip(parameters(model), start, strict=True))


def test_exploration_action_matches_sb3_predict_path() -> None:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    model = trained_model()
    th.manual_seed(5)
    action, buffer_action = model._sample_action(learning_starts=0)
    th.manual_seed(5)
    expected_action, expected_buffer_action = OffPolicyAlgorithm._sample_action(model, learning_starts=0)
    assert np.allclose(action, expected_action, atol=1e-5) and np.allclose(buffer_action, expected_buffer_action, atol=1e-6)
    assert action.shape == (1, 1) and np.all(np.abs(buffer_action) <= 1.0)
    th.manual_seed(6)
    assert not np.allclose(model._sample_action(learning_starts=0)[1], buffer_action)  # a draw, not a fixed action


def fixed_batch(model: SACSBD, size: int = 64, seed: int = 0, discounts: th.Tensor | None = None) -> ReplayBufferSamples:
    """A batch of made-up transitions: what both updates sample at every gradient step."""
    rng = np.random.default_rng(seed)
    obs_dim, action_dim = model.observation_space.shape[0], model.action_space.shape[0]  # type: ignore[index]

    def tensor(values: np.ndarray) -> th.Tensor:
        return th.as_tensor(values, dtype=th.float32)

    return ReplayBufferSamples(
        observations=tensor(rng.uniform(-1, 1, (size, obs_dim))),
        actions=tensor(rng.uniform(-1, 1, (size, action_dim))),
        next_observations=tensor(rng.uniform(-1, 1, (size, obs_dim))),
        dones=tensor(rng.integers(0, 2, (size, 1))),
        rewards=tensor(rng.standard_normal((size, 1))),
        discounts=discounts,
    )


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"ent_coef": 0.1}, {"target_update_interval": 2, "tau": 0.05}, {"gamma": 0.9, "learning_rate": 1e-3}],
)
@pytest.mark.parametrize("n_step_discounts", [False, True])
def test_update_at_diversity_0_is_sb3_sac_train(kwargs, n_step_discounts, monkeypatch) -> None:
    """
    SACSBD.train is SB3's SAC.train with three changes (normalised inputs, the target clamp, the discriminator's
    loss in the actor's): with all three off it must give SB3's losses and parameters, so that a change of SB3's
    update fails here instead of drifting apart silently.
    """
    settings = dict(latent_dim=0, diversity_coef=0.0, clamp_target_q=False, seed=0, **kwargs)
    models = [SACSBD("MlpPolicy", ENV, policy_kwargs={"normalize_observations": False}, **settings) for _ in range(2)]
    batch = fixed_batch(models[0], discounts=th.full((64, 1), 0.8) if n_step_discounts else None)
    records = []
    for model in models:
        model.set_logger(Logger(None, []))
        logged: dict[str, float] = {}
        monkeypatch.setattr(
            model.logger, "record", lambda key, value, exclude=None, logged=logged: logged.update({key: value})
        )
        monkeypatch.setattr(model.replay_buffer, "sample", lambda batch_size, env=None: batch)
        records.append(logged)
    start = parameters(models[0])
    th.manual_seed(1)
    models[0].train(6, batch_size=64)
    th.manual_seed(1)
    SAC.train(models[1], 6, batch_size=64)
    for ours, sb3 in zip(parameters(models[0]), parameters(models[1]), strict=True):
        assert th.allclose(ours, sb3, atol=1e-5), (ours - sb3).abs().max()
    targets = zip(models[0].critic_target.parameters(), models[1].critic_target.parameters(), strict=True)
    assert all(th.allclose(ours, sb3, atol=1e-5) for ours, sb3 in targets)
    for key, value in records[1].items():
        assert records[0][key] == pytest.approx(value, rel=1e-4, abs=1e-5), key
    assert models[0]._n_updates == models[1]._n_updates == 6
    assert not all(th.equal(a, b) for a, b in zip(parameters(models[0]), start, strict=True))
