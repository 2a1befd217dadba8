"""run_episode records an episode; predictor_policy hands a model back its state (SACSBD's z) every step."""

import gymnasium as gym
import numpy as np
from toy_envs import PointReach

from sb3_sbd.common.episodes import predictor_policy, run_episode


class RecordingModel:
    """predict() returns the state it got plus one, and records what it got."""

    def __init__(self) -> None:
        self.states: list = []

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        self.states.append(state)
        return np.ones(2, dtype=np.float32), (0 if state is None else state + 1)


def test_run_episode_records_every_step():
    infos = []
    episode = run_episode(PointReach(max_steps=7), lambda obs: np.zeros(2, dtype=np.float32), seed=3, on_step=infos.append)
    assert episode.length == 7 and len(episode.observations) == 8 and len(episode.infos) == 7
    assert infos == episode.infos and episode.success is bool(episode.infos[-1]["is_success"])
    assert episode.episode_return == sum(episode.rewards)
    again = run_episode(PointReach(max_steps=7), lambda obs: np.zeros(2, dtype=np.float32), seed=3)
    np.testing.assert_array_equal(np.array(again.observations), np.array(episode.observations))


def test_run_episode_keeps_the_reset_info():
    class StartInInfo(gym.Wrapper):
        def reset(self, **kwargs):
            observation, _ = self.env.reset(**kwargs)
            return observation, {"start": observation.copy()}

    episode = run_episode(StartInInfo(PointReach(max_steps=3)), lambda obs: np.zeros(2, dtype=np.float32), seed=1)
    np.testing.assert_array_equal(episode.reset_info["start"], episode.observations[0])


def test_predictor_policy_passes_the_state_back():
    model = RecordingModel()
    run_episode(PointReach(max_steps=4), predictor_policy(model), seed=0)
    assert model.states == [None, 0, 1, 2]
    fixed = RecordingModel()
    run_episode(PointReach(max_steps=2), predictor_policy(fixed, state=10), seed=0)
    assert fixed.states == [10, 11]
