"""
The one multi-agent MuJoCo base of sb3-sbd's environments (the Jaco and the Ant task suites).

A task subclasses :class:`MultiAgentMujocoEnv` and writes only what defines it: its model, its start
state, its reward terms, its success and failure tests. The base owns everything else, once:

- **stepping**: the action is checked (wrong shape, NaN or inf raise ``ValueError``), clipped to the
  action space ``[-1, 1]`` and written to ``MjData.ctrl`` by :meth:`~MultiAgentMujocoEnv._apply_action`;
  the physics runs ``frame_skip`` steps;
- **reward**: potential terms are paid as their change ``Phi(s') - Phi(s)`` (:meth:`_potentials`),
  per-step terms as they are (:meth:`_step_rewards`), the success bonus once (``reward_success``) and the
  control cost ``-ctrl_cost_weight ||clip(a)||^2`` (``reward_ctrl``) on the clipped action. Every term is
  in ``info`` under its name (``reward_*``) and the terms sum to the reward;
- **episode end**: success terminates the episode (``info["is_success"]`` is then True on the last
  step: success was reached within the episode); a task failure terminates it too; the time limit is
  gymnasium's ``TimeLimit`` (the registration's ``max_episode_steps``);
- **blow-up**: when MuJoCo reports a diverged state (bad ``qpos``/``qvel``/``qacc``, after which it
  resets the data itself) the step returns a finite observation, reward 0, ``truncated=True`` and
  ``info["physics_unstable"] = True`` with every reward key present (0.0). Stepping again before a reset
  returns the same again without touching the physics;
- **info keys**: reset info and step info have the same keys: the reward terms, ``is_success``,
  ``physics_unstable`` and the task's :meth:`_diagnostics`;
- **rendering**: ``metadata["render_fps"]`` follows ``dt = timestep x frame_skip`` (any ``frame_skip``);
- **agents**: :attr:`agents` (a tuple of :class:`~sb3_sbd.envs.agents.AgentLayout`) says which
  observation and action indices belong to which agent, so that wrappers never hard-code slices.

Pickling: a concrete env calls ``gymnasium.utils.EzPickle.__init__(self, <its constructor arguments>)``
first thing in its ``__init__`` (as gymnasium's MuJoCo envs do); the base refuses to start otherwise.

A task implements (see each method's docstring):

==========================  ===============================================================================
``potential_terms``         class attribute: names of the potential terms :meth:`_potentials` returns
``step_terms``              class attribute: names of the per-step terms :meth:`_step_rewards` returns
``success_ends_episode``    class attribute (default True): False keeps the episode going after success
``_reset_task()``           sample the start state (``set_state``) and reset the task's own counters
``_update_task()``          after each physics step, before any reward: advance counters and latches
``_potentials()``           the potential terms of the current state; a pure function (no side effects)
``_step_rewards()``         per-step terms of the step just taken (e.g. a fall penalty)
``_is_success()``           whether the current state is a success (ends the episode, pays the bonus)
``_is_failure()``           whether the current state ends the episode as a failure
``_get_obs()``              the observation of the current state
``_diagnostics()``          optional extra ``info`` entries (not reward terms), at reset and every step
``_apply_action(action)``   optional: how the checked action reaches ``MjData.ctrl`` (default: all of it)
==========================  ===============================================================================

Minimal example (one agent, one actuator)::

    class Reach(MultiAgentMujocoEnv):
        potential_terms = ("reward_distance",)

        def __init__(self, **kwargs):
            utils.EzPickle.__init__(self, **kwargs)
            super().__init__(build_model(), (AgentLayout.contiguous("arm", 0, 2, 0, 1),), observation_dim=2,
                             frame_skip=5, success_reward=10.0, ctrl_cost_weight=1e-3, **kwargs)

        def _potentials(self):
            return {"reward_distance": -abs(self.data.qpos[0] - 1.0)}
        ...
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.error import ResetNeeded
from gymnasium.spaces import Box

from sb3_sbd.common.checks import check_count, check_real
from sb3_sbd.envs.agents import AgentLayout, check_layout

#: The largest render width or height accepted (pixels)
MAX_RENDER_SIZE = 8192


class MultiAgentMujocoEnv(MujocoEnv, utils.EzPickle):
    """
    Base of every multi-agent MuJoCo task of sb3-sbd (the module docstring describes the contract).

    :param model: the compiled model (built in code by the task's scene); its actuators take ctrl in [-1, 1]
    :param agents: the agent layout, in the order of the observation and action vectors
    :param observation_dim: size of the observation vector
    :param frame_skip: physics steps per env step; ``dt = model.opt.timestep * frame_skip``
    :param success_reward: the bonus paid once, on the step that reaches success (``reward_success``)
    :param ctrl_cost_weight: weight of the control cost ``-w ||clip(a)||^2`` (``reward_ctrl``)
    :param render_mode: ``"human"``, ``"rgb_array"`` or ``"depth_array"``
    :param width: render width in pixels
    :param height: render height in pixels
    :param camera_name: a model camera to render from, instead of the free camera
    :param default_camera_config: the free camera's settings (gymnasium's ``MujocoRenderer``)
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}
    #: names of the potential reward terms, paid as their change each step
    potential_terms: tuple[str, ...] = ()
    #: names of the per-step reward terms
    step_terms: tuple[str, ...] = ()
    #: whether success ends the episode; where it does not (a primitive whose success is only a diagnostic),
    #: ``info["is_success"]`` stays True from the first step of success on and the bonus is still paid once
    success_ends_episode = True

    def __init__(
        self,
        model: mujoco.MjModel,
        agents: Sequence[AgentLayout],
        observation_dim: int,
        frame_skip: int,
        success_reward: float,
        ctrl_cost_weight: float,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str | None = None,
        default_camera_config: dict[str, Any] | None = None,
    ) -> None:
        if not hasattr(self, "_ezpickle_kwargs"):
            raise TypeError(
                f"{type(self).__name__}.__init__ must call gymnasium.utils.EzPickle.__init__(self, ...) with its "
                "constructor arguments before MultiAgentMujocoEnv.__init__ (so that the env can be pickled)"
            )
        if not isinstance(frame_skip, int) or frame_skip < 1:
            raise ValueError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        where = f"{type(self).__name__}: "
        success_reward = check_real(success_reward, "success_reward", where)
        ctrl_cost_weight = check_real(ctrl_cost_weight, "ctrl_cost_weight", where, minimum=0.0)
        self._check_rendering(render_mode, width, height)
        action_dim = sum(agent.action_dim for agent in agents)
        check_layout(agents, observation_dim, action_dim)
        self.agents: tuple[AgentLayout, ...] = tuple(agents)
        #: every reward key a step reports in ``info``; the terms sum to the reward
        self.reward_terms: tuple[str, ...] = (*self.potential_terms, *self.step_terms, "reward_success", "reward_ctrl")
        if len(set(self.reward_terms)) != len(self.reward_terms):
            raise ValueError(f"{type(self).__name__}: reward term names repeat: {self.reward_terms}")
        self._success_reward = success_reward
        self._ctrl_cost_weight = ctrl_cost_weight
        self._model = model
        # gymnasium checks render_fps against dt; derive it, so that any frame_skip works.
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / (model.opt.timestep * frame_skip)))}
        super().__init__(
            str(Path(__file__)),  # MujocoEnv only checks that the path exists: the model is built in code
            frame_skip,
            observation_space=Box(-np.inf, np.inf, shape=(observation_dim,), dtype=np.float64),
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            default_camera_config=default_camera_config,
        )
        if camera_name is not None and mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name) < 0:
            cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
            raise ValueError(f"{where}the model has no camera {camera_name!r}; its cameras: {cameras}")
        self._action_shape = (action_dim,)
        self._needs_reset = True
        # MuJoCo counts bad qpos / qvel / qacc here (and resets the data on each)
        self._instability_warnings = tuple(
            self.data.warning[int(w)]
            for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
        )
        self.elapsed_steps = 0
        self._last_potentials: dict[str, float] = {}
        self._succeeded = False
        self._unstable = False

    def _check_rendering(self, render_mode: Any, width: Any, height: Any) -> None:
        """Refuse a render mode the env does not have, a size of no pixels, or ``"human"`` where no window can open."""
        where = f"{type(self).__name__}: "
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"{where}render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        check_count(width, "width", where, maximum=MAX_RENDER_SIZE)
        check_count(height, "height", where, maximum=MAX_RENDER_SIZE)
        if render_mode == "human":
            from sb3_sbd.common.rendering import has_display

            if not has_display():  # GLFW would abort the process
                raise ValueError(
                    f"{where}render_mode='human' opens a window, and there is no display (DISPLAY and WAYLAND_DISPLAY "
                    "are unset): render with render_mode='rgb_array' instead"
                )

    # ------------------------------------------------------------------------------------------- gymnasium
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """
        Gymnasium's reset. The tasks take no reset options: any given are refused (rather than ignored).

        :raises ValueError: for non-empty ``options``
        """
        if options:
            raise ValueError(f"{type(self).__name__}.reset() takes no options, got {options!r}")
        return super().reset(seed=seed, options=options)

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = self._model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _set_action_space(self) -> Box:
        n = sum(agent.action_dim for agent in self.agents)
        self.action_space = Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        return self.action_space

    def reset_model(self) -> np.ndarray:
        self._needs_reset = False
        self.elapsed_steps = 0
        self._succeeded = False
        self._unstable = False
        self._reset_task()
        self._last_potentials = self._potentials()
        return self._get_obs()

    def _get_reset_info(self) -> dict[str, Any]:
        return {**dict.fromkeys(self.reward_terms, 0.0), "is_success": False, "physics_unstable": False, **self._diagnostics()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:  # type: ignore[override]
        if self._needs_reset:
            raise ResetNeeded(f"{type(self).__name__}: call reset() before step()")
        action = self.check_action(action)
        if self._unstable:
            return self._unstable_step()
        bad_q, bad_v, bad_a = self._instability_warnings
        warnings = bad_q.number + bad_v.number + bad_a.number
        self._apply_action(action)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        if bad_q.number + bad_v.number + bad_a.number > warnings:
            # MuJoCo has reset the data to the model's defaults: the episode cannot go on.
            self._unstable = True
            return self._unstable_step()
        self.elapsed_steps += 1
        self._update_task()
        potentials = self._potentials()
        last = self._last_potentials
        terms = {name: value - last[name] for name, value in potentials.items()}
        self._last_potentials = potentials
        if self.step_terms:
            terms.update(self._step_rewards())
        success = self._is_success()
        terms["reward_success"] = self._success_reward if success and not self._succeeded else 0.0
        terms["reward_ctrl"] = -self._ctrl_cost_weight * float(action @ action)
        reward = sum(terms.values())
        self._succeeded = self._succeeded or success
        terminated = (success and self.success_ends_episode) or self._is_failure()
        info = terms  # the reward terms, then the other entries
        info["is_success"] = self._succeeded
        info["physics_unstable"] = False
        info.update(self._diagnostics())
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, False, info

    def check_action(self, action: Any) -> np.ndarray:
        """
        The action as a float64 array clipped to ``[-1, 1]`` (the action space and every actuator's range).

        :raises ValueError: for a wrong shape, or a NaN or infinite entry (which must never reach the simulator)
        """
        a = np.array(action, dtype=np.float64)  # a copy: clipped in place below
        if a.shape != self._action_shape:
            raise ValueError(f"{type(self).__name__}: expected an action of shape {self._action_shape}, got {a.shape}")
        # One dot product catches NaN and inf; the full check runs only when it is not finite (or overflows).
        if not math.isfinite(a @ a) and not np.isfinite(a).all():
            raise ValueError(f"{type(self).__name__}: the action contains NaN or infinite values: {a}")
        np.minimum(a, 1.0, out=a)
        return np.maximum(a, -1.0, out=a)

    def _unstable_step(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all()):
            mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        info = {
            **dict.fromkeys(self.reward_terms, 0.0),
            "is_success": self._succeeded,
            "physics_unstable": True,
            **self._diagnostics(),
        }
        obs = np.nan_to_num(self._get_obs(), nan=0.0, posinf=0.0, neginf=0.0)
        return obs, 0.0, False, True, info

    # ------------------------------------------------------------------------------------------ task hooks
    def _apply_action(self, action: np.ndarray) -> None:
        """Write the checked, clipped action to ``MjData.ctrl`` (default: the action is the whole ctrl vector)."""
        self.data.ctrl[:] = action

    def _reset_task(self) -> None:
        """Sample the start state (after ``mj_resetData``; finish with ``set_state``) and reset the task's counters."""
        raise NotImplementedError

    def _update_task(self) -> None:
        """Advance the task's counters and latches after a physics step (before the reward is computed)."""

    def _potentials(self) -> dict[str, float]:
        """The potential terms Phi of the current state, keyed by ``potential_terms``; must not change any state."""
        return {}

    def _step_rewards(self) -> dict[str, float]:
        """The per-step terms of the step just taken, keyed by ``step_terms``."""
        return {}

    def _is_success(self) -> bool:
        """Whether the current state is a success: the episode terminates and ``reward_success`` is paid."""
        raise NotImplementedError

    def _is_failure(self) -> bool:
        """Whether the current state ends the episode as a failure (terminated, no bonus)."""
        return False

    def _get_obs(self) -> np.ndarray:
        raise NotImplementedError

    def _diagnostics(self) -> dict[str, Any]:
        """Extra ``info`` entries that are not reward terms; present in the reset info and in every step's info."""
        return {}
