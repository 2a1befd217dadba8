"""
The env a meta policy acts on, built from the package's own RL Zoo entry of its task and method: the task env under
a ``Monitor`` (as RL Zoo trains it, so that episode lengths count env steps), then the wrappers the entry's
``env_wrapper`` list names (``HierarchicalSkillEnv`` with its primitives and skill interval, ``FlatHybridAction``
for Modular-SBD)::

    env = sb3_sbd.make_composed_env("JacoBarMoving-v0", "modular-sbd")

Given a meta policy that records its primitives (a shipped one does), the env composes those instead of the entry's,
so that a policy trained before the entry moved to other primitives still runs on the ones it learned with.
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor

from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy
from sb3_sbd.composition.shipped import file_sha256, primitive_path, shipped_primitives
from sb3_sbd.experiments.registry import (
    hierarchical_kwargs,
    hyperparams,
    missing_primitives,
    missing_primitives_message,
    with_primitives,
)
from sb3_sbd.experiments.shipped_meta import meta_key


def compose(env_id: str, wrapper: Callable[[gym.Env], gym.Env], env_kwargs: Mapping[str, Any] | None = None) -> gym.Env:
    """``wrapper(Monitor(gym.make(env_id, **env_kwargs)))``: the env of an RL Zoo meta run, as it trained on it."""
    return wrapper(Monitor(gym.make(env_id, **dict(env_kwargs or {}))))


def make_composed_env(
    task: str, method: str, policy: FrozenMetaPolicy | None = None, render_mode: str | None = None
) -> gym.Env:
    """
    The composed env of a task and modular method from the package's yml entry (``hyperparams/ppo.yml`` for
    Modular-SBD, ``ppo_modular.yml`` for Modular).

    :param task: one of the paper's tasks, e.g. ``"JacoBarMoving-v0"``
    :param method: ``"modular-sbd"`` or ``"modular"``
    :param policy: a meta policy: the env composes the primitives it records for this task (a shipped one does), and
        is checked against it (see :func:`check_fits`); None: the entry's primitives, nothing checked
    :param render_mode: the task env's render mode (None: the entry's env kwargs as they are)
    :raises FileNotFoundError: when the entry's primitives are neither shipped nor on disk (the message says how
        to make them)
    :raises ValueError: for a task or method not of the paper's modular ones, or a policy that does not fit
    """
    from rl_zoo3.utils import get_wrapper_class

    meta_key(task, method)  # a modular method and a task of the paper
    entry = hyperparams(method, task)
    recorded = policy.metadata.get("primitives") if policy is not None else None
    if isinstance(recorded, dict) and policy is not None and policy.metadata.get("task") == task:
        entry = with_primitives(entry, recorded)
    missing = missing_primitives(method, task, entry)
    if missing:
        raise FileNotFoundError(missing_primitives_message(method, task, missing))
    wrapper = get_wrapper_class(entry)
    if wrapper is None:
        raise ValueError(f"The yml entry of {method} on {task} has no env_wrapper")
    env_kwargs = dict(entry.get("env_kwargs") or {})
    if render_mode is not None:
        env_kwargs["render_mode"] = render_mode
    env = compose(task, wrapper, env_kwargs)
    if policy is not None:
        check_fits(policy, env, primitive_checksums(hierarchical_kwargs(entry)["primitives"]))
    return env


def check_fits(policy: FrozenMetaPolicy, env: gym.Env, primitives_sha256: Mapping[str, str] | None = None) -> None:
    """
    Check that a meta policy acts on this env: the same observation space, the same action space (skill counts,
    z size and bound) and, where both the policy (a shipped one does) and ``primitives_sha256`` record them, the
    same primitive files.

    :param policy: the meta policy
    :param env: the composed env
    :param primitives_sha256: checksum of each of the env's primitive files, by the name its yml gives it
    :raises ValueError: naming every mismatch
    """
    problems = _observation_mismatch(policy.observation_space, env.observation_space)
    problems += _action_mismatch(policy.action_space, env.action_space)
    recorded = policy.metadata.get("primitives_sha256")
    if isinstance(recorded, dict) and primitives_sha256 is not None:
        if set(recorded) != set(primitives_sha256):
            problems.append(f"primitives {sorted(recorded)} (policy) vs {sorted(primitives_sha256)} (env)")
        else:
            problems += [
                f"primitive {name} is not the file the policy was trained with (checksum differs)"
                for name in recorded
                if primitives_sha256[name] != recorded[name]
            ]
    if problems:
        raise ValueError("The meta policy does not fit the env: " + "; ".join(problems))


def _observation_mismatch(ours: spaces.Box, theirs: spaces.Space) -> list[str]:
    if not isinstance(theirs, spaces.Box) or ours.shape != theirs.shape:
        return [f"observation space {ours} (policy) vs {theirs} (env)"]
    if not (np.array_equal(ours.low, theirs.low) and np.array_equal(ours.high, theirs.high)):
        return ["observation bounds differ between policy and env"]
    return []


def _action_mismatch(ours: HybridBox | spaces.MultiDiscrete, theirs: spaces.Space) -> list[str]:
    if isinstance(ours, HybridBox) and isinstance(theirs, HybridBox):
        return [
            f"action {fact} {getattr(ours, fact)} (policy) vs {getattr(theirs, fact)} (env)"
            for fact in ("skill_counts", "latent_dim", "latent_bound")
            if getattr(ours, fact) != getattr(theirs, fact)
        ]
    if isinstance(ours, spaces.MultiDiscrete) and isinstance(theirs, spaces.MultiDiscrete):
        if ours.nvec.tolist() != theirs.nvec.tolist():
            return [f"action skill counts {ours.nvec.tolist()} (policy) vs {theirs.nvec.tolist()} (env)"]
        return []
    return [f"action space {ours} (policy) vs {theirs} (env)"]


def primitive_checksums(primitives: Mapping[str, Sequence[str]]) -> dict[str, str]:
    """
    The sha256 of each primitive file, by the name the yml gives it: a shipped name's ``.npz`` in the package, a
    path's file (relative to the working directory).

    :param primitives: names per agent, as a yml entry's ``HierarchicalSkillEnv`` gets them
    """
    shipped = set(shipped_primitives())
    names = dict.fromkeys(name for names in primitives.values() for name in names)
    return {name: file_sha256(primitive_path(name) if name in shipped else pathlib.Path(name)) for name in names}
