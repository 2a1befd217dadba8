"""SACSBD's gradient step against the plain form of SB3's SAC update: the same losses and parameters."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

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
