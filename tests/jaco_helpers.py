"""Helpers of the Jaco task tests: a still state to compute rewards by hand, moving objects."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest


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


def assert_potentials_telescope(env_id: str, seed: int, **env_kwargs) -> None:
    """Over a random episode the terms sum to each reward and each potential term pays Phi(end) - Phi(start)."""
    env = gym.make(env_id, **env_kwargs)
    env.reset(seed=seed)
    core = env.unwrapped
    start = core._potentials()
    paid = dict.fromkeys(start, 0.0)
    env.action_space.seed(seed)
    done = False
    while not done:
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(sum(info[name] for name in core.reward_terms))
        for name in paid:
            paid[name] += info[name]
        done = terminated or truncated
    for name, value in core._potentials().items():
        assert paid[name] == pytest.approx(value - start[name], abs=1e-9), name
