"""Helpers of the Jaco task tests: a still state to compute rewards by hand, moving objects, running scripts."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np


def freeze(env: gym.Env, contacts: bool = False) -> None:
    """Make the physics still: no gravity, no velocities, and (unless ``contacts``) no contacts."""
    core = env.unwrapped
    core.model.opt.gravity[:] = 0.0
    if not contacts:
        core.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    core.set_state(core.data.qpos.copy(), np.zeros(core.model.nv))


def move_object(env: gym.Env, name: str, position=None, quat=None) -> None:
    """Put a free object at ``position`` (and ``quat``), with zero velocity for everything."""
    core = env.unwrapped
    qpos = core.data.qpos.copy()
    adr = core.model.joint(name).qposadr[0]
    if position is not None:
        qpos[adr : adr + 3] = position
    if quat is not None:
        qpos[adr + 3 : adr + 7] = quat
    core.set_state(qpos, np.zeros(core.model.nv))


def run_script(env: gym.Env, script, seed: int) -> dict:
    """One episode of a scripted controller; the last step's info."""
    obs, _ = env.reset(seed=seed)
    script.reset()
    done, info = False, {}
    while not done:
        obs, _, terminated, truncated, info = env.step(script(obs))
        done = terminated or truncated
    return info


def successes(env_id: str, script_class, seeds, **kwargs) -> int:
    """How many of ``seeds`` a scripted controller solves."""
    env = gym.make(env_id, **kwargs)
    script = script_class(env)
    return sum(bool(run_script(env, script, seed)["is_success"]) for seed in seeds)
