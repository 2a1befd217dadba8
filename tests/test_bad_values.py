"""No silent wrong results: NaN, infinite or fractional values, misplaced primitives and unfinished runs are refused."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv
from toy_envs import PointReach, Poisoned, StopAt, TwoPointReach

from sb3_sbd import SACSBD, FrozenPrimitive, HierarchicalSkillEnv
from sb3_sbd.methods import load_meta_run
from sb3_sbd.primitives.ship import ship
from sb3_sbd.wrappers import FlatHybridAction, LatentVecEnv
from sb3_sbd.zoo import read_run


@pytest.mark.parametrize(("what", "value"), [("obs", np.nan), ("obs", np.inf), ("reward", np.nan), ("reward", -np.inf)])
def test_latent_wrapper_refuses_non_finite_env_output(what, value):
    env = LatentVecEnv(DummyVecEnv([lambda: Poisoned(what, value)]), latent_dim=2, seed=0)
    env.reset()
    for _ in range(2):
        env.step(np.zeros((1, 2), dtype=np.float32))
    label = "observation" if what == "obs" else "reward"
    with pytest.raises(ValueError, match=rf"NaN or infinite {label} from step\(\) \(env index \[0\]\)"):
        env.step(np.zeros((1, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="NaN or infinite"):
        SACSBD("MlpPolicy", Poisoned(what, value), latent_dim=2, learning_starts=10).learn(20)


def primitive(weight: float = 0.0, low: float = -1.0, obs_low: float = -2.0, agent: str | None = None) -> FrozenPrimitive:
    """A linear primitive of TwoPointReach's agents (gymnasium's Box itself refuses NaN bounds)."""
    return FrozenPrimitive(
        [(np.full((2, 6), weight), np.zeros(2))],
        spaces.Box(obs_low, 2, (4,), dtype=np.float32),
        spaces.Box(low, 1, (2,), dtype=np.float32),
        latent_dim=2,
        metadata={"agent": agent} if agent else None,
    )


def test_primitive_refuses_non_finite_weights_and_bounds(tmp_path):
    with pytest.raises(ValueError, match="layer 0 of its actor holds NaN or infinite weights"):
        primitive(weight=np.nan)
    with pytest.raises(ValueError, match="action space bounds must be finite"):
        primitive(low=-np.inf)
    assert primitive(obs_low=-np.inf).obs_dim == 4, "unbounded observations are fine"
    path = tmp_path / "p.npz"
    primitive().save(path)
    with np.load(path) as archive:
        arrays = dict(archive)
    arrays["w0"][0, 0] = np.inf
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=r"p\.npz: layer 0 of its actor holds NaN or infinite weights"):
        FrozenPrimitive.load(path)


def test_hierarchical_env_refuses_nan_z_and_non_integer_skills():
    env = HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(), primitive()], "b": [primitive()]})
    env.reset(seed=0)
    z = np.zeros((2, 2), dtype=np.float32)
    env.step({"skill": np.array([1, 0]), "z": z})
    env.step({"skill": np.array([1.0, 0.0]), "z": z})  # integral floats are indices
    for skill in ([np.nan, 0], [1.5, 0], [np.inf, 0]):
        with pytest.raises(ValueError, match="Skill indices must be integers"):
            env.step({"skill": np.array(skill), "z": z})
    with pytest.raises(ValueError, match="behavior embeddings z of the meta action hold NaN"):
        env.step({"skill": np.array([1, 0]), "z": np.full((2, 2), np.nan, dtype=np.float32)})
    flat = FlatHybridAction(env)
    with pytest.raises(ValueError, match="flat meta action holds NaN"):
        flat.step(np.array([np.nan, 0, 0, 0, 0, 0], dtype=np.float32))


def test_primitive_of_another_agent_is_refused_unless_asked_for():
    with pytest.raises(ValueError, match="trained for agent 'b'; pass allow_other_agents=True"):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="b")], "b": [primitive(agent="b")]})
    HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="b")], "b": [primitive()]}, allow_other_agents=True)
    # an agent the env does not have (a single-ant primitive in a two-ant env) fits any agent
    HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="ant")], "b": [primitive(agent="ant")]})


def test_shipped_left_arm_primitive_is_refused_on_the_right_arm():
    with pytest.raises(ValueError, match="Agent 'right', skill 0 \\(push-left\\): the primitive was trained for agent 'left'"):
        HierarchicalSkillEnv(gym.make("JacoPickPushPlace-v0"), {"right": ["jaco/push-left"], "left": ["jaco/push-left"]})


@pytest.mark.parametrize("coef", ["0.1", None, [0.1], True])
def test_diversity_coef_of_the_wrong_type(coef):
    with pytest.raises(ValueError, match="diversity_coef must be a"):
        SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=coef)


def test_interrupted_run_is_refused_by_ship_and_the_methods(tmp_path):
    """A final model short of its target (RL Zoo saves one on Ctrl-C) is no finished run."""
    run = tmp_path / "sac_sbd" / "PointReach-v0_1"
    (run / "PointReach-v0").mkdir(parents=True)
    (run / "PointReach-v0" / "args.yml").write_text(yaml.dump({"env": "PointReach-v0", "seed": 0}))
    model = SACSBD("MlpPolicy", PointReach(), latent_dim=2, learning_starts=10, batch_size=16)
    model.learn(100, callback=StopAt(30))
    model.save(run / "PointReach-v0.zip")
    found = read_run(run)
    assert (found.reached, found.target, found.finished) == (30, 100, False)
    for refuse in (lambda: ship(run, "toy/x", 1, 0, tmp_path / "out"), lambda: load_meta_run(run)):
        with pytest.raises(ValueError, match="stopped at 30 of 100 steps: the run was interrupted"):
            refuse()
    entry = ship(run, "toy/x", 1, 0, tmp_path / "out", checkpoint="PointReach-v0.zip")  # named: shipped as it is
    assert entry["steps"] == 30 and entry["agent"] is None
