"""The spread of final positions across behavior embeddings (sb3_sbd.analysis.diversity)."""

import gymnasium as gym
import numpy as np
import pytest
import yaml

import sb3_sbd
from sb3_sbd.analysis.diversity import TORSO, Rollouts, probed_parts, rollouts, sample_latents
from sb3_sbd.envs.agents import AgentLayout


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
    parts = probed_parts(env)
    assert result.spread_across_latents(parts["hand"]) > 0.0
    assert result.spread_across_starts(parts["object"]) > 0.0  # the object starts in different places
    assert result.positions is None  # the Jaco envs report no torso
    with pytest.raises(ValueError, match="no torso positions"):
        result.spread_across_latents(TORSO)


def test_rollouts_of_an_ant_primitive_follow_the_torso():
    env = gym.make("AntMoveUp-v0", max_episode_steps=6)
    primitive = sb3_sbd.as_primitive(sb3_sbd.SACSBD("MlpPolicy", env, seed=0))
    result = rollouts(primitive, env, sample_latents(3, primitive.latent_dim), [0, 1])
    assert result.positions is not None and result.positions.shape == (3, 2, 7, 2)
    # the torso positions are the env's: the reset's x_position and y_position, then every step's
    obs, _ = env.reset(seed=1)
    first = env.step(primitive.act(obs, sample_latents(3, primitive.latent_dim)[0]))[-1]
    np.testing.assert_allclose(result.positions[0, 1, 1], [first["x_position"], first["y_position"]])
    np.testing.assert_array_equal(result.positions[0, :, 0], result.positions[2, :, 0])  # one start for every z
    assert result.spread_across_latents(TORSO) > 0.0 and result.spread_across_starts(TORSO) > 0.1  # starts metres apart
    with pytest.raises(ValueError, match="observation slice"):
        result.tracks("hand")


def test_the_probe_reads_the_parts_from_the_env_layout():
    for env_id in ("JacoPick-v0", "JacoPush-v0", "JacoPickPushPlace-v0"):
        env = gym.make(env_id)
        assert probed_parts(env) == {"hand": slice(18, 21), "object": slice(31, 34)}  # docs/envs_jaco.md
        assert all(agent.parts == probed_parts(env) for agent in env.unwrapped.agents)
    assert probed_parts(gym.make("AntMoveLeft-v0")) == {"torso": TORSO}
    assert probed_parts(gym.make("AntPush-v0")) == {"torso": TORSO}
    assert probed_parts(gym.make("Pendulum-v1")) is None


def test_plot_diversity_draws_the_torso_of_ant_runs(tmp_path, capsys):
    from sb3_sbd.experiments.diagnostics import plot_diversity

    zips = []
    for name, coef in (("sbd", 0.1), ("twin", 0.0)):
        run_dir = tmp_path / name / "AntMoveUp-v0_1"
        (run_dir / "AntMoveUp-v0").mkdir(parents=True)
        sb3_sbd.SACSBD("MlpPolicy", gym.make("AntMoveUp-v0"), diversity_coef=coef, seed=0).save(run_dir / "model.zip")
        args = {"env": "AntMoveUp-v0", "seed": 0, "env_kwargs": None, "algo": "sac_sbd"}
        (run_dir / "AntMoveUp-v0" / "args.yml").write_text(yaml.dump(args))
        zips.append(str(run_dir / "model.zip"))
    argv = ["--names", zips[0], "--twins", zips[1], "--latents", "2", "--starts", "1", "--out", str(tmp_path / "img")]
    assert plot_diversity.main(argv) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if "| torso |" in line]
    assert len(rows) == 2 and rows[0].startswith(f"| {zips[0]} ") and rows[1].startswith(f"| {zips[1]} ")
    assert (tmp_path / "img" / "diversity_AntMoveUp-v0_1.png").stat().st_size > 0


def test_a_layout_refuses_a_part_outside_its_observation():
    with pytest.raises(ValueError, match="part 'hand' must be a non-empty slice"):
        AgentLayout("arm", [0, 1, 2], [0], {"hand": slice(5, 8)})
    assert AgentLayout.contiguous("arm", 3, 3, 0, 1, {"hand": slice(0, 2)}).parts == {"hand": slice(0, 2)}
