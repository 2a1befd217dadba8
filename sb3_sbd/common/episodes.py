"""One episode of a gymnasium env under a policy, recorded: the loop of every script that measures or films one."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

#: observation -> action
Policy = Callable[[np.ndarray], np.ndarray]


class Predictor(Protocol):
    """
    Anything with SB3's ``predict`` (PPO, SACSBD, JointSBD, ``FrozenMetaPolicy``). Looser than SB3's
    ``PolicyPredictor``, which SACSBD (its state is z, an array) and ``FrozenMetaPolicy`` (array observations only)
    do not match exactly.
    """

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> tuple[np.ndarray, Any]: ...


@dataclass
class Episode:
    """
    What one episode saw.

    :param observations: the reset observation, then the observation after every step
    :param rewards: the reward of every step
    :param infos: the info of every step (the last one holds ``is_success``)
    :param reset_info: the info of the reset
    """

    observations: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    infos: list[dict[str, Any]] = field(default_factory=list)
    reset_info: dict[str, Any] = field(default_factory=dict)

    @property
    def length(self) -> int:
        return len(self.rewards)

    @property
    def episode_return(self) -> float:
        return float(np.sum(self.rewards))

    @property
    def success(self) -> bool:
        """``info["is_success"]`` of the last step (False for an env that does not report it)."""
        return bool(self.infos[-1].get("is_success", False)) if self.infos else False


def predictor_policy(model: Predictor, deterministic: bool = True, state: Any = None) -> Policy:
    """
    A policy that calls ``model.predict`` and hands it back the state it returned, so that a model whose state is
    the behavior embedding (SACSBD's z, JointSBD's z and its clock) keeps one z for the episode. Make one per
    episode.

    :param model: anything with SB3's ``predict`` (PPO, SACSBD, JointSBD ...)
    :param deterministic: deterministic actions (the paper's evaluation)
    :param state: the state of the first call, e.g. a fixed z for a SACSBD primitive (None: the model picks it)
    """

    def act(observation: np.ndarray) -> np.ndarray:
        nonlocal state
        action, state = model.predict(observation, state=state, deterministic=deterministic)
        return action

    return act


def run_episode(
    env: gym.Env, policy: Policy, seed: int | None = None, on_step: Callable[[dict[str, Any]], None] | None = None
) -> Episode:
    """
    Reset ``env`` with ``seed`` and step it with ``policy`` until the episode terminates or is truncated.

    :param env: the env (with a time limit, or an episode that ends by itself)
    :param policy: observation -> action, e.g. :func:`predictor_policy` of a model or a ``FrozenPrimitive``'s ``act``
        with a fixed z
    :param seed: the reset seed (the same seed, policy and env give the same episode)
    :param on_step: called with each step's info right after the step, e.g. to measure the simulator's state
    :return: the observations, rewards and infos of the episode
    """
    observation, reset_info = env.reset(seed=seed)
    episode = Episode(observations=[observation], reset_info=reset_info)
    done = False
    while not done:
        observation, reward, terminated, truncated, info = env.step(policy(observation))
        episode.observations.append(observation)
        episode.rewards.append(float(reward))
        episode.infos.append(info)
        if on_step is not None:
            on_step(info)
        done = terminated or truncated
    return episode


__all__ = ["Episode", "Policy", "Predictor", "predictor_policy", "run_episode"]
