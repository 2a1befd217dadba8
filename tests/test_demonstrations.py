"""DemonstrationCallback: scripted episodes land in the replay buffer as the learner's own collection would."""

import pathlib

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO, SAC

from sb3_sbd import SACSBD
from sb3_sbd.envs.jaco.scripted import ScriptedPick
from sb3_sbd.sac_sbd.demonstrations import DemonstrationCallback, resolve_controller

PICK = "sb3_sbd.envs.jaco.scripted.ScriptedPick"


def test_scripted_pick_episodes_fill_the_buffer_with_z_and_successes():
    model = SACSBD("MlpPolicy", "JacoPick-v0", diversity_coef=0.01, learning_starts=10_000, seed=0)
    callback = DemonstrationCallback(PICK, episodes=2, noise_std=0.2)
    model.learn(50, callback=callback)
    assert model.num_timesteps == 50, "demonstration steps do not count as the learner's own"
    assert callback.successes == [True, True]
    assert model.logger.name_to_value["demo/success_rate"] == 1.0
    # success ends a JacoPick episode, so each demonstration is shorter than the 100-step limit
    ends = np.flatnonzero(model.replay_buffer.dones[: callback.steps, 0])
    assert len(ends) == 2 and ends[-1] == callback.steps - 1 and callback.steps < 200
    assert model.replay_buffer.size() == callback.steps + 50
    assert not model.replay_buffer.timeouts[ends, 0].any(), "a success end is stored as a termination"
    obs = model.replay_buffer.observations[: callback.steps, 0]
    assert obs.shape[-1] == 44 + 5
    first, second = obs[: ends[0] + 1], obs[ends[0] + 1 :]
    for episode in (first, second):  # z is fixed within an episode and differs between episodes
        assert np.allclose(episode[:, -5:], episode[0, -5:])
    assert not np.allclose(first[0, -5:], second[0, -5:])
    assert model.replay_buffer.rewards[ends, 0].min() > 100, "the demonstrations end with the success bonus"


def test_resumed_run_is_not_seeded_twice_unless_it_anchors():
    model = SAC("MlpPolicy", "Pendulum-v1", learning_starts=1000, seed=0)
    model.learn(30)
    callback = DemonstrationCallback(_with_reset(lambda env: lambda obs: np.zeros(1)), episodes=1, bc_steps=10)
    model.learn(30, callback=callback, reset_num_timesteps=False)
    assert callback.steps == 0 and model.replay_buffer.size() == 60
    anchoring = DemonstrationCallback(_with_reset(lambda env: lambda obs: np.zeros(1)), episodes=1, bc_anchor_steps=5)
    model.learn(30, callback=anchoring, reset_num_timesteps=False)
    # (the env was not reset between the calls, so the first demonstration finishes the episode under way)
    assert anchoring.steps > 0 and model.replay_buffer.size() == 60 + anchoring.steps + 30
    assert "demo/bc_mse" in model.logger.name_to_value, "anchored after the last update"
    assert np.allclose(anchoring._demo_actions.numpy(), 0.0), "clones the rows it added, not the buffer's first"


def test_any_off_policy_algorithm_with_a_controller_factory():
    model = SAC("MlpPolicy", "Pendulum-v1", learning_starts=1000, seed=0)
    callback = DemonstrationCallback(lambda env: lambda obs: np.ones(1), episodes=1)
    callback.controller_factory = _with_reset(callback.controller_factory)
    model.learn(10, callback=callback)
    assert callback.steps == 200 and np.allclose(model.replay_buffer.actions[:200], 0.5), "actions stored scaled"


@pytest.mark.parametrize("ent_coef", ["auto", 0.05])
def test_behavior_cloning_makes_the_actor_act_like_the_controller(ent_coef):
    def policy(obs):
        return np.array([0.5 * obs[0] + 0.2 * obs[2]])

    model = SACSBD("MlpPolicy", "Pendulum-v1", learning_starts=10_000, ent_coef=ent_coef, seed=0)
    callback = DemonstrationCallback(_with_reset(lambda env: policy), episodes=2, bc_steps=400, bc_batch_size=128)
    model.learn(1, callback=callback)
    assert model.logger.name_to_value["demo/bc_mse"] < 0.01
    visited = model.replay_buffer.observations[:400:10, 0]  # the demonstrations' states, with their z
    acted = model.actor(model.policy.normalize(model.policy.obs_to_tensor(visited)[0]), deterministic=True).detach().numpy()
    error = np.abs(model.policy.unscale_action(acted)[:, 0] - [policy(o)[0] for o in visited])
    assert error.mean() < 0.1
    assert np.isfinite(model.logger.name_to_value["demo/critic_loss"])


def test_anchor_steps_pull_the_actor_back_after_sac_updates():
    def policy(obs):
        return np.array([0.5 * obs[0] + 0.2 * obs[2]])

    def error_of(model):
        visited = model.replay_buffer.observations[:400:10, 0]
        acted = (
            model.actor(model.policy.normalize(model.policy.obs_to_tensor(visited)[0]), deterministic=True).detach().numpy()
        )
        return np.abs(model.policy.unscale_action(acted)[:, 0] - [policy(o)[0] for o in visited]).mean()

    errors = []
    for anchor in (0, 200):
        model = SACSBD(
            "MlpPolicy",
            "Pendulum-v1",
            learning_starts=0,
            learning_rate=1e-3,
            train_freq=(1, "episode"),
            gradient_steps=50,
            seed=0,
        )
        callback = DemonstrationCallback(
            _with_reset(lambda env: policy), episodes=2, bc_steps=300, bc_batch_size=128, bc_anchor_steps=anchor
        )
        model.learn(400, callback=callback)
        errors.append(error_of(model))
    assert errors[1] < 0.5 * errors[0], errors


def test_cloning_needs_a_squashed_gaussian_actor():
    from stable_baselines3 import TD3

    with pytest.raises(TypeError, match=r"bc_steps needs SAC \(or a subclass such as SACSBD\), got TD3"):
        TD3("MlpPolicy", "Pendulum-v1").learn(1, callback=DemonstrationCallback(PICK, bc_steps=10))


def _with_reset(factory):
    def make(env):
        act = factory(env)
        controller = type("Controller", (), {"__call__": lambda self, obs: act(obs), "reset": lambda self: None})
        return controller()

    return make


def test_bad_controller_and_algorithm_are_named():
    assert resolve_controller(PICK) is ScriptedPick
    with pytest.raises(ValueError, match=r"Unknown controller 'sb3_sbd\.nope\.Pick'"):
        DemonstrationCallback("sb3_sbd.nope.Pick")
    with pytest.raises(ValueError, match="episodes must be at least 1"):
        DemonstrationCallback(PICK, episodes=0)
    with pytest.raises(TypeError, match="needs an off-policy algorithm, got PPO"):
        PPO("MlpPolicy", "Pendulum-v1", n_steps=64).learn(64, callback=DemonstrationCallback(PICK))


def test_the_shipped_recipe_names_a_working_controller_for_every_primitive():
    config = yaml.safe_load((pathlib.Path(__file__).parents[1] / "hyperparams" / "sac_sbd_demos.yml").read_text())
    for env_id in ("JacoPick-v0", "JacoPush-v0", "JacoPlaceCenter-v0", "JacoPlaceTowardsArm-v0"):
        (callback,) = config[env_id]["callback"]
        kwargs = callback["sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback"]
        env = gym.make(env_id)
        controller = resolve_controller(kwargs["controller"])(env)
        obs, _ = env.reset(seed=0)
        assert env.action_space.contains(controller(obs).astype(np.float32)), env_id
        assert config[env_id]["learning_starts"] == 0 and kwargs["bc_anchor_steps"] > 0
