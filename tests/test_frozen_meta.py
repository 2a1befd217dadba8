"""A meta policy saved as weights only (sb3_sbd.save_meta_policy) acts as the PPO model it came from."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from test_hierarchical import reach_primitive
from toy_envs import TwoPointReach

import sb3_sbd
from sb3_sbd.analysis.evaluation import evaluate_success
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition import FlatHybridAction, HierarchicalSkillEnv
from sb3_sbd.composition.meta_policy import MetaPolicy


def make_env(modular: bool):
    def make():
        env = HierarchicalSkillEnv(TwoPointReach(), {"a": [reach_primitive(), reach_primitive()], "b": [reach_primitive()]},
                                   behavior=not modular)  # fmt: skip
        return env if modular else FlatHybridAction(env)

    return make


@pytest.mark.parametrize("modular", [False, True])
def test_saved_meta_policy_predicts_as_the_model(tmp_path, modular: bool) -> None:
    vec = VecNormalize(DummyVecEnv([make_env(modular)]), norm_reward=False, clip_obs=5.0)
    model = PPO(MetaPolicy, vec, n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu")
    model.learn(128)
    assert vec.obs_rms.count > 100  # statistics that differ from the identity
    path = sb3_sbd.save_meta_policy(model, tmp_path / "meta.npz", metadata={"task": "TwoPointReach"})
    assert path.stat().st_size < 50_000
    meta = sb3_sbd.load_meta_policy(path)
    assert meta.metadata == {"num_timesteps": 128, "task": "TwoPointReach"}
    assert isinstance(meta.action_space, spaces.MultiDiscrete if modular else HybridBox)
    raw = np.stack([make_env(modular)().reset(seed=s)[0] for s in range(20)]) * np.linspace(0.5, 3.0, 8)
    expected, _ = model.predict(vec.normalize_obs(raw), deterministic=True)
    actual, _ = meta.predict(raw)
    if modular:
        np.testing.assert_array_equal(actual, expected)
    else:
        np.testing.assert_array_equal(actual[:, :2], expected[:, :2])  # skills exactly
        np.testing.assert_allclose(actual[:, 2:], expected[:, 2:], atol=1e-5)
    one, _ = meta.predict(raw[0])
    assert one.shape == expected[0].shape
    result = evaluate_success(meta, DummyVecEnv([make_env(modular)]), n_eval_episodes=2)  # on the raw env
    assert result.n_episodes == 2


def test_bad_meta_policy_files_and_calls_are_refused(tmp_path) -> None:
    vec = DummyVecEnv([make_env(False)])
    model = PPO(MetaPolicy, vec, n_steps=16, batch_size=16, n_epochs=1, device="cpu")
    meta = sb3_sbd.load_meta_policy(sb3_sbd.save_meta_policy(model, tmp_path / "meta.npz"))
    assert meta.obs_mean is None  # no VecNormalize: observations as they are
    with pytest.raises(ValueError, match="deterministic"):
        meta.predict(np.zeros(8), deterministic=False)
    with pytest.raises(ValueError, match="observes 8 entries"):
        meta.predict(np.zeros(5))
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable sb3-sbd meta policy"):
        sb3_sbd.load_meta_policy(tmp_path / "bad.npz")
    np.savez(tmp_path / "primitive.npz", header=np.array('{"format": "sb3-sbd-primitive-2"}'))
    with pytest.raises(ValueError, match="not an sb3-sbd meta policy file"):
        sb3_sbd.load_meta_policy(tmp_path / "primitive.npz")
