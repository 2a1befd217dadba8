"""
Evaluate a shipped meta policy on its composed task, on evaluation seeds of your own: deterministic episodes (the
argmax skill and mean z of each agent), the env seeded once before the first, as ``ship_meta`` evaluated it::

    python -m sb3_sbd evaluate_meta JacoBarMoving-v0 modular-sbd --episodes 100 --seed 7

From Python: ``sb3_sbd.evaluate_shipped_meta("JacoBarMoving-v0", "modular-sbd", n_eval_episodes=100, seed=7)``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import gymnasium as gym
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_sbd.analysis.evaluation import SuccessRate, evaluate_success
from sb3_sbd.common.checks import positive_int
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy
from sb3_sbd.experiments.composed_env import make_composed_env
from sb3_sbd.experiments.registry import TASKS, get_method
from sb3_sbd.experiments.shipped_meta import MODULAR_METHODS, load_shipped_meta_policy


def evaluate_meta_policy(policy: FrozenMetaPolicy, env: gym.Env, n_eval_episodes: int = 100, seed: int = 0) -> SuccessRate:
    """
    The success rate of a meta policy over deterministic episodes of a composed env, the env seeded with ``seed``
    before the first episode (the episodes after it follow from that seed): the evaluation of the manifest.

    :param policy: the meta policy
    :param env: its composed env (:func:`sb3_sbd.make_composed_env`)
    :param n_eval_episodes: episodes
    :param seed: seed of the env
    """
    vec_env = DummyVecEnv([lambda: env])
    vec_env.seed(seed)
    # FrozenMetaPolicy.predict takes array observations only (SB3's protocol allows dicts too): these envs' are arrays
    return evaluate_success(policy, vec_env, n_eval_episodes=n_eval_episodes)  # type: ignore[arg-type]


def evaluate_shipped_meta(task: str, method: str, n_eval_episodes: int = 100, seed: int = 0) -> SuccessRate:
    """
    Evaluate the shipped meta policy of a task and method on the package's composed env of them
    (:func:`sb3_sbd.make_composed_env`): a row of the paper's Table 1 without training.

    :param task: e.g. ``"JacoBarMoving-v0"``
    :param method: ``"modular-sbd"`` or ``"modular"``
    :param n_eval_episodes: deterministic episodes (the paper: 100)
    :param seed: seed of the evaluation env
    :raises KeyError: for a pair that has no shipped meta policy (the message lists those that do)
    :raises ValueError: for an unknown task or method, a file whose checksum differs from the manifest's, or an env
        that does not fit the policy
    """
    policy = load_shipped_meta_policy(task, method)
    return evaluate_meta_policy(policy, make_composed_env(task, method, policy), n_eval_episodes, seed)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd evaluate_meta", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("task", help=f"one of {', '.join(TASKS)}")
    parser.add_argument("method", help=f"one of {', '.join(MODULAR_METHODS)}")
    parser.add_argument("--episodes", type=positive_int, default=100, help="deterministic evaluation episodes (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation env (default 0)")
    args = parser.parse_args(argv)
    try:
        policy = load_shipped_meta_policy(args.task, args.method)
        env = make_composed_env(args.task, args.method, policy)
    except (KeyError, ValueError, FileNotFoundError) as e:
        print(e.args[0] if isinstance(e, KeyError) else e, file=sys.stderr)
        return 2
    result = evaluate_meta_policy(policy, env, args.episodes, args.seed)
    entry = policy.metadata["manifest"]
    label = get_method(args.method).label
    print(f"{args.task}, {label}: {result.mean:.3f} +- {result.std:.3f} over {result.n_episodes} episodes, seed {args.seed}")
    shipped = f"{entry['success_rate']:.3f} +- {entry['success_std']:.3f} over {entry['eval_episodes']} episodes"
    print(f"  shipped: {shipped}, seed {entry['eval_seed']} (run seed {entry['seed']}, {entry['num_timesteps']} meta steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
