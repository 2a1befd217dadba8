"""Helpers of the Jaco task tests: a still state to compute rewards by hand, moving objects."""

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
