"""
Hyperparameter search over sb3-sbd's algorithms with RL Zoo's optuna integration (``rl_zoo3 train --optimize``):
the samplers RL Zoo draws each trial's hyperparameters from, registered in ``rl_zoo3.hyperparams_opt`` by the
package's RL Zoo hook (:func:`sb3_sbd.experiments.zoo.patch_experiment_manager`)::

    rl_zoo3 train --algo sac_sbd --env JacoPick-v0 -n 100000 --optimize --n-trials 20 \\
        --storage sqlite:///sbd.db --study-name pick                       # one machine
    rl_zoo3 train --algo sac_sbd --env JacoPick-v0 -n 100000 --optimize --n-trials 20 \\
        --storage postgresql://user@db-host/optuna --study-name pick       # each of several machines

- ``sac_sbd`` and ``joint_sbd`` (:func:`sample_sac_sbd_params`): SAC-SBD's learning rate, its diversity coefficient
  lambda_2 (``diversity_coef``) and the discriminator's loss weight (``discriminator_loss_weight``), Lee, Yang, Lim,
  "Learning to Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020, Section 3.2; every
  other setting is the yml entry's.
- ``ppo`` with sb3-sbd's :class:`~sb3_sbd.composition.MetaPolicy` (the meta policies of ``hyperparams/ppo.yml`` and
  ``ppo_modular.yml``; :func:`sample_meta_ppo_params`): the meta PPO's schedule (rollout length, minibatches,
  epochs), learning rate, clip range and entropy coefficient; the policy and the composed env stay the yml's. A
  ``ppo`` experiment with any other policy gets RL Zoo's own PPO sampler, unchanged.

Several workers share one study through the storage: each runs its ``--n-trials`` (or, with
``--max-total-trials``, the study's total) and optuna hands every trial out once.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from types import ModuleType
from typing import Any

import optuna

from sb3_sbd.composition.meta_policy import MetaPolicy

Sampler = Callable[[optuna.Trial, int, int, dict], dict[str, Any]]
Converter = Callable[[dict[str, Any]], dict[str, Any]]

#: the hyperparameters of the experiment whose trial runs in this thread (RL Zoo's ``n_jobs`` runs trials in threads)
_experiment = threading.local()


def sample_sac_sbd_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """
    SAC-SBD's learning rate, diversity coefficient lambda_2 and discriminator loss weight, on log scales around the
    paper's values (3e-4; 0.01 and 0.1; 1 and 10, ``hyperparams/sac_sbd.yml``).

    :param trial: the optuna trial
    :param n_actions: the action size (RL Zoo's argument; unused)
    :param n_envs: the number of envs (RL Zoo's argument; unused)
    :param additional_args: RL Zoo's other arguments (unused)
    :return: the hyperparameters, as ``SACSBD`` takes them
    """
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 2e-3, log=True),
        "diversity_coef": trial.suggest_float("diversity_coef", 1e-3, 1.0, log=True),
        "discriminator_loss_weight": trial.suggest_float("discriminator_loss_weight", 0.1, 30.0, log=True),
    }


def convert_sac_sbd_params(params: dict[str, Any]) -> dict[str, Any]:
    """A trial's parameters as hyperparameters (``rl_zoo3 train --trial-id``): the same names and values."""
    return dict(params)


#: the meta PPO's rollouts (meta steps per env) a trial chooses from; the reference's is 1000 env steps
META_N_STEPS = (64, 128, 256, 512, 1000, 2048)


def sample_meta_ppo_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """
    The meta PPO's schedule (``n_steps`` meta steps per rollout, ``n_minibatches`` of it per epoch, ``n_epochs``),
    learning rate, clip range and entropy coefficient (the reference's: 1000 env steps, 50 minibatches of 256, lr
    3e-4, clip 0.2; ``hyperparams/ppo.yml`` and docs/composition.md).

    :param trial: the optuna trial
    :param n_actions: the action size (RL Zoo's argument; unused)
    :param n_envs: the number of envs, whose rollouts a minibatch splits together
    :param additional_args: RL Zoo's other arguments (unused)
    :return: the hyperparameters, as ``PPO`` takes them
    """
    params = {
        "n_steps": trial.suggest_categorical("n_steps", META_N_STEPS),
        "n_minibatches": trial.suggest_categorical("n_minibatches", [1, 2, 4, 8]),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 13, 20, 50]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-6, 1e-2, log=True),
    }
    hyperparams = convert_meta_ppo_params(params, n_envs)
    trial.set_user_attr("batch_size", hyperparams["batch_size"])
    return hyperparams


def convert_meta_ppo_params(params: dict[str, Any], n_envs: int = 1) -> dict[str, Any]:
    """A trial's meta PPO parameters as PPO's: ``n_minibatches`` becomes ``batch_size = n_steps * n_envs / n_minibatches``."""
    hyperparams = dict(params)
    n_minibatches = hyperparams.pop("n_minibatches")
    hyperparams["batch_size"] = max(1, hyperparams["n_steps"] * n_envs // n_minibatches)
    return hyperparams


def is_meta_policy(policy: Any) -> bool:
    """Whether a yml entry's ``policy`` (a class, or its dotted name) is sb3-sbd's :class:`MetaPolicy` or a subclass."""
    if isinstance(policy, str):
        return policy.rsplit(".", 1)[-1] == MetaPolicy.__name__ and policy.startswith("sb3_sbd.")
    return isinstance(policy, type) and issubclass(policy, MetaPolicy)


def _ppo_sampler(rl_zoo_sampler: Sampler) -> Sampler:
    def sample_ppo_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        """:func:`sample_meta_ppo_params` for an experiment of sb3-sbd's ``MetaPolicy``, else RL Zoo's PPO sampler."""
        hyperparams = getattr(_experiment, "hyperparams", None) or {}
        sampler = sample_meta_ppo_params if is_meta_policy(hyperparams.get("policy")) else rl_zoo_sampler
        return sampler(trial, n_actions, n_envs, additional_args)

    sample_ppo_params._sb3_sbd_rl_zoo = rl_zoo_sampler  # type: ignore[attr-defined]
    return sample_ppo_params


def _ppo_converter(rl_zoo_converter: Converter) -> Converter:
    def convert_ppo_params(params: dict[str, Any]) -> dict[str, Any]:
        """:func:`convert_meta_ppo_params` for a trial of the meta PPO sampler, else RL Zoo's PPO converter."""
        return convert_meta_ppo_params(params) if "n_minibatches" in params else rl_zoo_converter(params)

    convert_ppo_params._sb3_sbd_rl_zoo = rl_zoo_converter  # type: ignore[attr-defined]
    return convert_ppo_params


def register_samplers(hyperparams_opt: ModuleType | None = None) -> None:
    """
    Add the samplers and converters of sb3-sbd's algorithms to ``rl_zoo3.hyperparams_opt`` (``HYPERPARAMS_SAMPLER``,
    ``HYPERPARAMS_CONVERTER``), and make ``ppo``'s choose the meta PPO sampler for a :class:`MetaPolicy`
    experiment (see :func:`patch_objective`), RL Zoo's own otherwise. Idempotent.
    """
    if hyperparams_opt is None:
        import rl_zoo3.hyperparams_opt

        hyperparams_opt = rl_zoo3.hyperparams_opt
    samplers, converters = hyperparams_opt.HYPERPARAMS_SAMPLER, hyperparams_opt.HYPERPARAMS_CONVERTER
    for algo in ("sac_sbd", "joint_sbd"):
        samplers[algo] = sample_sac_sbd_params
        converters[algo] = convert_sac_sbd_params
    if not hasattr(samplers["ppo"], "_sb3_sbd_rl_zoo"):
        samplers["ppo"] = _ppo_sampler(samplers["ppo"])
    if not hasattr(converters["ppo"], "_sb3_sbd_rl_zoo"):
        converters["ppo"] = _ppo_converter(converters["ppo"])


def _is_checkpoint_callback(entry: Any) -> bool:
    name = next(iter(entry), "") if isinstance(entry, dict) else entry
    return isinstance(name, str) and name.rsplit(".", 1)[-1] == "ResumableCheckpointCallback"


def patch_objective(manager_cls: Any) -> None:
    """
    Run RL Zoo's trials as sb3-sbd's algorithms need: ``ExperimentManager.objective`` records the experiment's yml
    hyperparameters for the thread that runs the trial (RL Zoo passes the samplers none of them), and trains
    without the yml's :class:`~sb3_sbd.common.checkpoints.ResumableCheckpointCallback` (a trial is never resumed, and RL
    Zoo gives its callbacks no run folder to save into).
    """
    if getattr(manager_cls.objective, "_sb3_sbd_patched", False):
        return
    original = manager_cls.objective

    @functools.wraps(original)
    def objective(self: Any, trial: optuna.Trial) -> float:
        entries = self.specified_callbacks if isinstance(self.specified_callbacks, list) else [self.specified_callbacks]
        self.specified_callbacks = [entry for entry in entries if not _is_checkpoint_callback(entry)]
        _experiment.hyperparams = self._hyperparams
        try:
            return original(self, trial)
        finally:
            _experiment.hyperparams = None

    objective._sb3_sbd_patched = True  # type: ignore[attr-defined]
    manager_cls.objective = objective
