"""The shared multi-agent MuJoCo base: checked actions, reward bookkeeping, episode end, blow-up, info keys, pickling."""

from __future__ import annotations

import pickle
from typing import Any

import mujoco
import numpy as np
import pytest
from gymnasium import utils
from gymnasium.error import ResetNeeded

from sb3_sbd.envs.agents import AgentLayout
from sb3_sbd.envs.base import MultiAgentMujocoEnv

GOAL = 0.3


def slider_model() -> mujoco.MjModel:
    """Two sliders (two agents), each with a motor of gear 1."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.01
    for name in ("a", "b"):
        body = spec.worldbody.add_body(name=name)
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=1.0, contype=0, conaffinity=0)
        spec.add_actuator(target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrlrange=[-1, 1], ctrllimited=True)
    return spec.compile()


class Sliders(MultiAgentMujocoEnv):
    """Two agents push their sliders to ``GOAL``; success when both are past it, failure when one is behind -GOAL."""

    potential_terms = ("reward_distance",)
    step_terms = ("reward_alive",)

    def __init__(self, frame_skip: int = 5, **kwargs: Any) -> None:
        utils.EzPickle.__init__(self, frame_skip=frame_skip, **kwargs)
        agents = (AgentLayout.contiguous("a", 0, 2, 0, 1), AgentLayout.contiguous("b", 2, 2, 1, 1))
        super().__init__(slider_model(), agents, 4, frame_skip, success_reward=10.0, ctrl_cost_weight=0.5, **kwargs)
        self.updates = 0

    def _reset_task(self) -> None:
        self.updates = 0
        self.set_state(self.init_qpos, self.init_qvel)

    def _update_task(self) -> None:
        self.updates += 1

    def _potentials(self) -> dict[str, float]:
        return {"reward_distance": -float(np.abs(self.data.qpos - GOAL).sum())}

    def _step_rewards(self) -> dict[str, float]:
        return {"reward_alive": 1.0}

    def _is_success(self) -> bool:
        return bool((self.data.qpos > GOAL).all())

    def _is_failure(self) -> bool:
        return bool((self.data.qpos < -GOAL).any())

    def _get_obs(self) -> np.ndarray:
        return np.concatenate([self.data.qpos[:1], self.data.qvel[:1], self.data.qpos[1:], self.data.qvel[1:]])

    def _diagnostics(self) -> dict[str, Any]:
        return {"position": self.data.qpos.copy()}


def test_render_fps_follows_frame_skip():
    for frame_skip in (1, 5, 10):
        assert Sliders(frame_skip=frame_skip).metadata["render_fps"] == round(1 / (0.01 * frame_skip))
    assert "render_fps" not in MultiAgentMujocoEnv.metadata


def test_reset_info_has_the_keys_of_step_info():
    env = Sliders()
    _, reset_info = env.reset(seed=0)
    _, _, _, _, step_info = env.step(np.zeros(2))
    assert set(reset_info) == set(step_info)
    assert {"reward_distance", "reward_alive", "reward_success", "reward_ctrl", "is_success", "physics_unstable"} <= set(
        step_info
    )
    assert env.reward_terms == ("reward_distance", "reward_alive", "reward_success", "reward_ctrl")


@pytest.mark.parametrize(
    ("action", "message"),
    [(np.zeros(3), r"shape \(2,\), got \(3,\)"), ([np.nan, 0.0], "NaN or infinite"), ([0.0, -np.inf], "NaN or infinite")],
)
def test_bad_actions_raise(action, message):
    env = Sliders()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_control_cost_is_charged_on_the_clipped_action():
    env = Sliders()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1e6, -0.5]))
    assert info["reward_ctrl"] == pytest.approx(-0.5 * (1.0 + 0.25))
    np.testing.assert_allclose(env.data.ctrl, [1.0, -0.5])


def test_terms_sum_to_the_reward_and_potentials_telescope():
    env = Sliders()
    env.reset(seed=0)
    start = env._potentials()["reward_distance"]
    paid = 0.0
    for _ in range(5):
        _, reward, _, _, info = env.step(np.array([0.2, 0.1]))
        assert reward == pytest.approx(sum(info[name] for name in env.reward_terms))
        paid += info["reward_distance"]
    assert env.updates == 5 and env.elapsed_steps == 5
    assert paid == pytest.approx(env._potentials()["reward_distance"] - start)


def test_success_terminates_and_is_paid_on_that_step():
    env = Sliders()
    env.reset(seed=0)
    infos = []
    terminated = False
    while not terminated:
        _, _, terminated, truncated, info = env.step(np.ones(2))
        assert not truncated
        infos.append(info)
    assert infos[-1]["is_success"] and infos[-1]["reward_success"] == 10.0
    assert not any(info["is_success"] or info["reward_success"] for info in infos[:-1])
    assert len(infos) > 1


def test_failure_terminates_without_success():
    env = Sliders()
    env.reset(seed=0)
    terminated, info = False, {}
    while not terminated:
        _, _, terminated, _, info = env.step(np.array([1.0, -1.0]))
    assert not info["is_success"] and info["reward_success"] == 0.0


def test_blow_up_truncates_with_every_reward_key_and_is_caught_again():
    env = Sliders()
    env.reset(seed=0)
    env.data.qfrc_applied[:] = 1e20  # qacc beyond mjMAXVAL: MuJoCo warns and resets the data
    for _ in range(2):  # stepped again without a reset: caught again, the physics is not touched
        obs, reward, terminated, truncated, info = env.step(np.zeros(2))
        assert truncated and not terminated and reward == 0.0 and info["physics_unstable"]
        assert np.isfinite(obs).all()
        assert all(info[name] == 0.0 for name in env.reward_terms)
        assert set(info) == set(env._get_reset_info())
    env.reset(seed=0)
    _, _, _, truncated, info = env.step(np.zeros(2))
    assert not truncated and not info["physics_unstable"]


def test_pickle_round_trip_keeps_the_constructor_arguments():
    env = Sliders(frame_skip=3)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.frame_skip == 3 and clone.dt == pytest.approx(0.03)
    obs, _ = clone.reset(seed=1)
    np.testing.assert_array_equal(obs, env.reset(seed=1)[0])


def test_a_task_that_skips_ezpickle_is_refused():
    class NoPickle(Sliders):
        def __init__(self) -> None:
            agents = (AgentLayout.contiguous("a", 0, 4, 0, 2),)
            MultiAgentMujocoEnv.__init__(self, slider_model(), agents, 4, 5, 0.0, 0.0)

    with pytest.raises(TypeError, match=r"must call gymnasium.utils.EzPickle.__init__"):
        NoPickle()


def test_agents_that_do_not_fit_are_refused():
    class Misfit(Sliders):
        def __init__(self) -> None:
            utils.EzPickle.__init__(self)
            agents = (AgentLayout.contiguous("a", 0, 5, 0, 2),)
            MultiAgentMujocoEnv.__init__(self, slider_model(), agents, 4, 5, 0.0, 0.0)

    with pytest.raises(ValueError, match="observation indices fall outside"):
        Misfit()


def test_success_that_does_not_end_the_episode_is_reported_on_and_paid_once():
    class LingeringSliders(Sliders):
        success_ends_episode = False

    env = LingeringSliders()
    env.reset(seed=0)
    infos = []
    for _ in range(60):
        _, _, terminated, _, info = env.step(np.ones(2))
        assert not terminated
        infos.append(info)
    first = next(i for i, info in enumerate(infos) if info["is_success"])
    assert all(info["is_success"] for info in infos[first:])
    assert [info["reward_success"] for info in infos[first:]] == [10.0] + [0.0] * (len(infos) - first - 1)


def test_reset_options_are_refused_not_ignored():
    env = Sliders()
    env.reset(seed=0, options={})  # no options, as gymnasium passes them
    with pytest.raises(ValueError, match=r"Sliders\.reset\(\) takes no options, got \{'start': 1\}"):
        env.reset(seed=0, options={"start": 1})


def test_stepping_before_reset_is_refused():
    env = Sliders()
    with pytest.raises(ResetNeeded, match=r"Sliders: call reset\(\) before step\(\)"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    assert env.step(np.zeros(2))[0].shape == (4,)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"width": 0}, "width must be a positive integer"),
        ({"height": -1}, "height must be a positive integer"),
        ({"width": 1e9}, "width must be a positive integer and at most 8192"),
        ({"render_mode": "rgb"}, "render_mode must be None or one of"),
        ({"camera_name": "nowhere"}, "the model has no camera 'nowhere'"),
    ],
)
def test_render_arguments_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Sliders(**kwargs)


def test_human_rendering_without_a_display_is_refused(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ValueError, match="render_mode='human' opens a window, and there is no display"):
        Sliders(render_mode="human")
