"""
Bit-identity of the env steps across throughput work: seeded random-action episodes of every env (through
``gym.make``) and of the composed envs of the paper's tasks (``make_composed_env``) must give, to the bit, the
observations, rewards, terminated / truncated flags and infos they gave at the commit the digests were recorded at
(``tests/data/step_digests.json``). The digests depend on MuJoCo's and NumPy's floating point, so the test runs
against the record only with the versions it was recorded with; with others (re-record them there at a commit known
to be right, ``python tests/test_step_digests.py``) it checks what it can: two runs of the same seed agree to the bit.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import pathlib
import platform
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import sb3_sbd
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.envs import ENV_IDS

# RL Zoo patches gymnasium's TimeLimit on import (its infos gain "TimeLimit.truncated"), and make_composed_env imports
# it: patched from the start, every digest is taken the same way whichever tests ran before
importlib.import_module("rl_zoo3.gym_patches")

DIGESTS = pathlib.Path(__file__).parent / "data" / "step_digests.json"
#: (task, method) of the composed envs: the five configurations of issue 24's benchmark
COMPOSED = (
    ("JacoPickPushPlace-v0", "modular-sbd"),
    ("JacoBarMoving-v0", "modular-sbd"),
    ("AntPush-v0", "modular-sbd"),
    ("JacoPickPushPlace-v0", "modular"),
    ("AntPush-v0", "modular"),
)
EPISODES = 2


def versions() -> dict[str, str]:
    """What the digests' floating point depends on."""
    return {"mujoco": mujoco.__version__, "numpy": np.__version__, "machine": platform.machine()}


def _feed(hasher: Any, value: Any) -> None:
    """Feed a value to the hash with its type, so that a float that turned into an int (or a copy's dtype) counts."""
    hasher.update(type(value).__name__.encode())
    if isinstance(value, (np.ndarray, np.generic)):  # bytes, not repr: NumPy's print options change the repr of scalars
        hasher.update(f"{value.dtype}{np.shape(value)}".encode())
        hasher.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        for key, item in value.items():
            hasher.update(repr(key).encode())
            _feed(hasher, item)
    elif isinstance(value, (tuple, list)):
        for item in value:
            _feed(hasher, item)
    else:  # repr of a float is exact (the shortest string that reads back as the same float)
        hasher.update(repr(value).encode())


def episode_digest(env: gym.Env, seed: int, episodes: int = EPISODES) -> str:
    """
    sha256 of ``episodes`` seeded episodes: every reset's (obs, info) and every step's (obs, reward, terminated,
    truncated, info), Monitor's wall-clock time left out. Box actions (HybridBox ones too) are drawn uniformly from
    the box widened by half its range on either side, so that the clipping is exercised (an unbounded z: from +-4.5,
    the widened +-3 of a bounded one); others by the seeded space.

    :param env: the env, freshly made
    :param seed: seed of the first reset (the next ones continue its generator) and of the actions
    :param episodes: how many episodes
    """
    hasher = hashlib.sha256()
    space = env.action_space
    space.seed(seed)
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        _feed(hasher, env.reset(seed=seed if episode == 0 else None))
        done = False
        while not done:
            if isinstance(space, gym.spaces.Box):
                low, high = space.low, space.high
                if isinstance(space, HybridBox) and not space.latent_bounded:  # z drawn as from the old +-3 box
                    low, high = np.maximum(low, -3.0), np.minimum(high, 3.0)
                half = 0.5 * (high - low)
                action = rng.uniform(low - half, high + half).astype(space.dtype)
            else:
                action = space.sample()
            obs, reward, terminated, truncated, info = env.step(action)
            if "episode" in info:  # Monitor's episode entry holds the wall-clock time: all but that
                info = {**info, "episode": {k: v for k, v in info["episode"].items() if k != "t"}}
            _feed(hasher, (obs, reward, terminated, truncated, info))
            done = bool(terminated or truncated)
    return hasher.hexdigest()


def all_digests() -> dict[str, str]:
    digests = {env_id: episode_digest(gym.make(env_id), seed=7) for env_id in ENV_IDS}
    for task, method in COMPOSED:
        digests[f"{task}/{method}"] = episode_digest(sb3_sbd.make_composed_env(task, method), seed=7)
    return digests


def _check(digest: str, key: str, again: Any) -> None:
    """The digest against the record, or, with other MuJoCo / NumPy versions, against a second run of the seed."""
    recorded = json.loads(DIGESTS.read_text())
    if recorded["versions"] == versions():
        assert digest == recorded["digests"][key]
    else:
        assert digest == again(), f"two runs of seed 7 differ (the record is of {recorded['versions']}, not {versions()})"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_steps_unchanged(env_id: str) -> None:
    _check(episode_digest(gym.make(env_id), seed=7), env_id, lambda: episode_digest(gym.make(env_id), seed=7))


@pytest.mark.parametrize(("task", "method"), COMPOSED)
def test_composed_steps_unchanged(task: str, method: str) -> None:
    def digest() -> str:
        return episode_digest(sb3_sbd.make_composed_env(task, method), seed=7)

    _check(digest(), f"{task}/{method}", digest)


def test_digest_sees_a_change() -> None:
    """The digest is not blind: one bit of one observation entry, or a reward's type, changes it."""
    obs = np.zeros(3)
    changed = obs.copy()
    changed[1] = np.nextafter(0.0, 1.0)
    digests = set()
    for value in ((obs, 1.0, False), (changed, 1.0, False), (obs, 1, False), (obs, 1.0, np.False_)):
        hasher = hashlib.sha256()
        _feed(hasher, value)
        digests.add(hasher.hexdigest())
    assert len(digests) == 4


if __name__ == "__main__":  # record the digests of the checked-out code
    DIGESTS.parent.mkdir(exist_ok=True)
    DIGESTS.write_text(json.dumps({"versions": versions(), "digests": all_digests()}, indent=1) + "\n")
    print(f"wrote {DIGESTS}")
