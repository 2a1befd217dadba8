"""The spread of final positions across behavior embeddings (sb3_sbd.diversity), the measure of issue 13's bar."""

import gymnasium as gym
import numpy as np

import sb3_sbd
from sb3_sbd.diversity import JACO_HAND, JACO_OBJECT, Rollouts, rollouts, sample_latents


def test_spreads_by_hand():
    # 2 z x 2 starts, 1 step, a 3-d position: z moves the final point by 3 along x, the start by 1 along y
    obs = np.zeros((2, 2, 1, 3))
    obs[1, :, 0, 0] = 3.0
    obs[:, 1, 0, 1] = 1.0
    spread = Rollouts(obs, np.zeros((2, 2), dtype=bool))
    assert spread.spread_across_latents(slice(0, 3)) == 3.0
    assert spread.spread_across_starts(slice(0, 3)) == 1.0
    assert spread.spread_across_latents(slice(2, 3)) == 0.0
    # two steps: z apart by 3 at the last step only, so by 1.5 on average over the trajectory
    obs = np.zeros((2, 1, 2, 1))
    obs[1, 0, 1, 0] = 3.0
    assert Rollouts(obs, np.zeros((2, 1), dtype=bool)).trajectory_spread_across_latents(slice(0, 1)) == 1.5


def test_sample_latents_is_reproducible():
    np.testing.assert_array_equal(sample_latents(5, 5, seed=1), sample_latents(5, 5, seed=1))
    assert not np.allclose(sample_latents(5, 5, seed=1), sample_latents(5, 5, seed=2))


def test_rollouts_of_a_jaco_primitive():
    env = gym.make("JacoPick-v0", max_episode_steps=4)
    primitive = sb3_sbd.as_primitive(sb3_sbd.SACSBD("MlpPolicy", env, seed=0))
    result = rollouts(primitive, env, sample_latents(3, primitive.latent_dim), [0, 1])
    assert result.observations.shape == (3, 2, 5, primitive.obs_dim) and result.successes.shape == (3, 2)
    assert result.start_seeds == [0, 1]
    # the same start for every z: the reset observations agree, the final hands differ with z
    np.testing.assert_array_equal(result.observations[0, :, 0], result.observations[2, :, 0])
    assert result.spread_across_latents(JACO_HAND) > 0.0
    assert result.spread_across_starts(JACO_OBJECT) > 0.0  # the object starts in different places
