"""Success rates (pooled Bernoulli std, across seeds), charged primitive steps, learning curves."""

from __future__ import annotations

import math
import pathlib

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from test_hierarchical import reach_primitive
from toy_envs import TwoPointReach

from sb3_sbd.analysis.evaluation import (
    RunLogs,
    SuccessRate,
    behavior_usage,
    bernoulli_std,
    evaluate_success,
    format_table,
    plot_success_curves,
    primitive_training_steps,
    success_curve,
    summarize_seeds,
    training_episodes,
)
from sb3_sbd.composition import FlatHybridAction, FrozenPrimitive, HierarchicalSkillEnv


class EveryFourth(gym.Env):
    """Episodes of 3 steps; episode k (from 0) succeeds iff k % 4 == 0 and returns k."""

    def __init__(self, report: bool = True) -> None:
        self.observation_space = spaces.Box(-1, 1, (1,), dtype=np.float32)
        self.action_space = spaces.Box(-1, 1, (1,), dtype=np.float32)
        self.report = report
        self.episode = -1
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.episode += 1
        self.t = 0
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        info = {"is_success": self.episode % 4 == 0} if self.report else {}
        return np.zeros(1, dtype=np.float32), float(self.episode) / 3, False, self.t == 3, info


class Zero:
    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.zeros((len(observation), 1), dtype=np.float32), None


def test_bernoulli_std_matches_the_papers_table() -> None:
    # Table 1 of the paper: Modular-SBD 0.902 +- 0.298, Modular 0.324 +- 0.468, Bar-Moving 0.950 +- 0.218
    for p, std in ((0.902, 0.298), (0.324, 0.468), (0.950, 0.218)):
        successes = np.zeros(1000, dtype=bool)
        successes[: round(p * 1000)] = True
        assert bernoulli_std(successes) == pytest.approx(std, abs=1e-3)
    assert bernoulli_std([True, True, True]) == 0.0


@pytest.mark.parametrize("n_envs", [1, 2])
def test_evaluate_success_counts_episode_ends(n_envs: int) -> None:
    env = make_vec_env(EveryFourth, n_envs=n_envs)  # Monitor-wrapped, as in training
    result = evaluate_success(Zero(), env, n_eval_episodes=8)
    assert result.n_episodes == 8 and len(result.returns) == 8
    assert result.mean == 0.25 and result.std == pytest.approx(math.sqrt(0.25 * 0.75))
    np.testing.assert_array_equal(result.lengths, 3)
    if n_envs == 1:
        np.testing.assert_array_equal(result.successes, [True, False, False, False] * 2)
        np.testing.assert_allclose(result.returns, np.arange(8))
    assert str(result) == "0.250 +- 0.433 (8 episodes)"
    with pytest.raises(KeyError, match="is_success"):
        evaluate_success(Zero(), make_vec_env(EveryFourth, env_kwargs={"report": False}), n_eval_episodes=2)


def test_summarize_seeds() -> None:
    def rate(successes):
        successes = np.asarray(successes, dtype=bool)
        return SuccessRate(successes, np.zeros(len(successes)), np.ones(len(successes)))

    summary = summarize_seeds([rate([1, 1, 1, 1]), rate([1, 0, 0, 0]), rate([0, 0])])
    np.testing.assert_allclose(summary.rates, [1.0, 0.25, 0.0])
    assert summary.mean == pytest.approx(1.25 / 3)
    assert summary.std == pytest.approx(np.std([1.0, 0.25, 0.0]))
    assert summary.pooled.n_episodes == 10 and summary.pooled.mean == pytest.approx(0.5)
    assert summary.pooled.std == pytest.approx(0.5)
    table = format_table({"Modular-SBD": {"Task": summary}, "Modular": {"Task": rate([0, 0]), "Other": rate([1])}})
    assert table.splitlines() == [
        "| method | Task | Other |",
        "| --- | --- | --- |",
        "| Modular-SBD | 0.500 +- 0.500 |  |",
        "| Modular | 0.000 +- 0.000 | 1.000 +- 0.000 |",
    ]
    with pytest.raises(ValueError):
        summarize_seeds([])


def test_primitive_training_steps(tmp_path) -> None:
    def primitive(steps):
        weights = [(np.zeros((2, 6)), np.zeros(2))]
        box = spaces.Box(-1, 1, (4,), dtype=np.float32)
        return FrozenPrimitive(weights, box, spaces.Box(-1, 1, (2,), dtype=np.float32), 2, metadata={"num_timesteps": steps})

    pick, push = primitive(300_000), primitive(200_000)
    pick.save(tmp_path / "pick.npz")
    # a file listed for two agents counts once, as does an object listed twice
    assert primitive_training_steps([tmp_path / "pick.npz", str(tmp_path / "pick.npz"), push, push]) == 500_000
    unrecorded = FrozenPrimitive(pick.weights, pick.observation_space, pick.action_space, pick.latent_dim)
    with pytest.raises(ValueError, match="does not record"):
        primitive_training_steps([unrecorded])


def write_monitor_csv(log_dir, lengths, successes) -> pathlib.Path:
    log_dir.mkdir(parents=True)
    rows = [f"0.0,{length},{i},{bool(s)}" for i, (length, s) in enumerate(zip(lengths, successes, strict=True))]
    (log_dir / "0.monitor.csv").write_text("\n".join(['#{"t_start": 0.0}', "r,l,t,is_success", *rows]) + "\n")
    return log_dir


def test_a_resumed_runs_episodes_leave_out_those_taken_again(tmp_path) -> None:
    # meta steps of T_low 4: the episodes of 10 env steps take 3 each, so a checkpoint at 6 follows the second
    first = write_monitor_csv(tmp_path / "a", [10, 10, 10, 10], [True, False, True, True])
    second = write_monitor_csv(tmp_path / "b", [7, 10], [False, True])
    third = write_monitor_csv(tmp_path / "c", [9], [True])
    logs = RunLogs((first, second, third), (6, 12), skill_interval=4)
    episodes = training_episodes(logs)
    assert list(episodes["l"]) == [10, 10, 7, 10, 9], "a's first two; b's two (2 + 3 meta steps from 6 to 12); c's"
    steps, success = success_curve(logs, window=2)
    np.testing.assert_array_equal(steps, [10, 20, 27, 37, 46])
    np.testing.assert_allclose(success, [1.0, 0.5, 0.0, 0.5, 1.0])
    assert len(training_episodes(RunLogs((first, second), (100,)))) == 6, "resumed after the last episode: all kept"
    with pytest.raises(ValueError, match="3 folders need 2 resume points"):
        RunLogs((first, second, third), (6,))
    with pytest.raises(ValueError, match="go back"):
        RunLogs((first, second, third), (12, 6))


def write_monitor_run(log_dir, n_episodes: int, info_keywords=("is_success",)) -> None:
    log_dir.mkdir(parents=True, exist_ok=True)
    env = Monitor(EveryFourth(), str(log_dir / "0"), info_keywords=info_keywords)
    for _ in range(n_episodes):
        env.reset()
        done = False
        while not done:
            *_, truncated, _ = env.step(np.zeros(1))
            done = truncated
    env.close()


def test_success_curve_and_plot(tmp_path) -> None:
    write_monitor_run(tmp_path / "sbd_seed0", 12)
    write_monitor_run(tmp_path / "sbd_seed1", 8)
    write_monitor_run(tmp_path / "flat", 8)
    steps, success = success_curve(tmp_path / "sbd_seed0", window=4)
    np.testing.assert_array_equal(steps, 3 * np.arange(1, 13))
    np.testing.assert_allclose(success[:5], [1.0, 0.5, 1 / 3, 0.25, 0.25])
    png = tmp_path / "curves.png"
    figure = plot_success_curves(
        {"Modular-SBD": [tmp_path / "sbd_seed0", tmp_path / "sbd_seed1"], "flat": [tmp_path / "flat"]},
        png,
        primitive_steps={"Modular-SBD": 1000},
        window=4,
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sbd_line, flat_line = figure.axes[0].get_lines()
    # the modular method's curve starts after its primitives' steps and stops where its shortest seed stops
    assert sbd_line.get_xdata()[0] == 1000 + 3 and sbd_line.get_xdata()[-1] == 1000 + 24
    assert flat_line.get_xdata()[0] == 3 and "1,000 primitive steps" in sbd_line.get_label()
    assert figure.axes[0].get_ylabel() == "training success rate"
    assert figure.axes[0].get_title() == "moving average of 4 episodes"
    write_monitor_run(tmp_path / "bare", 2, info_keywords=())
    with pytest.raises(ValueError, match="is_success"):
        success_curve(tmp_path / "bare")


def test_plot_says_when_runs_are_shorter_than_the_window_and_marks_the_evaluation(tmp_path) -> None:
    write_monitor_run(tmp_path / "short", 8)
    evaluation = SuccessRate(np.array([True, False, False, False]), np.zeros(4), np.full(4, 3))
    figure = plot_success_curves({"M": [tmp_path / "short"]}, tmp_path / "c.png", evaluations={"M": evaluation})
    axes = figure.axes[0]
    assert axes.get_title() == "moving average of up to 100 episodes; the shortest run has 8"
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(figure).get_renderer()
    label, frame = axes.yaxis.label.get_window_extent(renderer), figure.bbox
    assert frame.y0 <= label.y0 and label.y1 <= frame.y1 and frame.x0 <= label.x0, "the y label is not cut"
    (point,) = [c for c in axes.containers if "deterministic evaluation, 0.25 (4 episodes)" in c.get_label()]
    assert point.lines[0].get_xdata()[0] == 24 and point.lines[0].get_ydata()[0] == 0.25  # at the curve's end


class SteerByZ:
    """A meta policy for TwoPointReach whose z points each agent at its goal (skill 0 always)."""

    def __init__(self, constant: bool = False) -> None:
        self.constant = constant

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation).reshape(-1, 8)
        z_a, z_b = 5.0 * (obs[:, 4:6] - obs[:, 2:4]), 5.0 * (obs[:, 6:8] - obs[:, 0:2])
        z = np.concatenate([z_a, z_b], axis=1)
        if self.constant:
            z = np.full_like(z, 0.5)
        return np.concatenate([np.zeros((len(obs), 2)), np.clip(z, -3, 3)], axis=1).astype(np.float32), None


def steered_env() -> gym.Env:
    identity = FrozenPrimitive(
        [(np.concatenate([np.zeros((2, 4)), np.eye(2)], axis=1), np.zeros(2))],
        spaces.Box(-2, 2, (4,), dtype=np.float32),
        spaces.Box(-1, 1, (2,), dtype=np.float32),
        2,
    )  # acts tanh(z): only z moves the point
    return FlatHybridAction(HierarchicalSkillEnv(TwoPointReach(max_steps=40), {"a": [identity], "b": [identity]}))


def test_behavior_usage_tells_a_policy_that_steers_with_z_from_one_that_does_not() -> None:
    usage = behavior_usage(SteerByZ(), steered_env(), n_eval_episodes=10, seed=0)
    assert usage.success.mean >= 0.9 and usage.success_zero_z.mean <= 0.1  # z = 0 leaves the points where they start
    assert usage.within_episode_std.shape == (2,) and np.all(usage.within_episode_std > 0.1)
    constant = behavior_usage(SteerByZ(constant=True), steered_env(), n_eval_episodes=4, seed=0)
    np.testing.assert_allclose(constant.within_episode_std, 0.0, atol=1e-12)
    np.testing.assert_allclose(constant.mean_abs, 0.5)
    assert "with z = 0" in str(usage)
    # one agent's z = 0 leaves that agent's point where it starts, so neither alone succeeds
    assert set(usage.success_zero_z_per_agent) == {"a", "b"}
    assert all(rate.mean <= 0.1 for rate in usage.success_zero_z_per_agent.values())
    assert "with a's z = 0" in str(usage)
    assert behavior_usage(SteerByZ(), steered_env(), n_eval_episodes=2, per_agent=False).success_zero_z_per_agent == {}
    # the same start states in both evaluations: with primitives that ignore z, both score exactly the same
    reach = FlatHybridAction(HierarchicalSkillEnv(TwoPointReach(), {"a": [reach_primitive()], "b": [reach_primitive()]}))
    same = behavior_usage(SteerByZ(), reach, n_eval_episodes=6, seed=3)
    np.testing.assert_array_equal(same.success.returns, same.success_zero_z.returns)
    for rate in same.success_zero_z_per_agent.values():
        np.testing.assert_array_equal(same.success.returns, rate.returns)
    assert len(set(same.success.returns.tolist())) == 6  # six different starts
    assert reach.get_wrapper_attr("zero_z") is False  # put back


def test_behavior_usage_needs_the_chosen_z() -> None:
    env = HierarchicalSkillEnv(TwoPointReach(), {"a": [reach_primitive()], "b": [reach_primitive()]}, behavior=False)

    class FirstSkills:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(observation), 2), dtype=np.int64), None

    with pytest.raises(ValueError, match="no chosen z"):
        behavior_usage(FirstSkills(), env, n_eval_episodes=1)
