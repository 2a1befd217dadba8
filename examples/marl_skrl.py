"""
Train a multi-agent library's agent on a task of sb3-sbd through its PettingZoo view: skrl's MAPPO (Yu et al., "The
Surprising Effectiveness of PPO in Cooperative Multi-Agent Games", 2022) on ``JacoBarMoving-v0``, one Gaussian
policy per arm on the arm's own 44 features, a critic per arm on the whole observation (``state()``). The default is
tiny (1,000 env steps, well under a minute): it shows the API, not a trained policy.

    pip install "sb3-sbd[pettingzoo]" skrl
    python examples/marl_skrl.py
    python examples/marl_skrl.py --env AntPush-v0 --timesteps 20000

skrl (https://skrl.readthedocs.io) is used because it installs from PyPI beside this package's torch with nothing
but TensorBoard, and takes PettingZoo's parallel API as it is.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.experiments.pettingzoo import parallel_env

try:
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.memories.torch import RandomMemory
    from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
    from skrl.multi_agents.torch.mappo import MAPPO, MAPPO_CFG
    from skrl.trainers.torch import SequentialTrainer
    from skrl.utils import set_seed
except ImportError as e:
    sys.exit(f"{e}: this example needs skrl (pip install skrl)")


class Policy(GaussianMixin, Model):
    """A Gaussian policy on the agent's observation, 2 x 64 tanh."""

    def __init__(self, observation_space, action_space, device=None) -> None:  # type: ignore[no-untyped-def]
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        GaussianMixin.__init__(self, clip_actions=True)
        self.net = nn.Sequential(
            nn.Linear(self.num_observations, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, self.num_actions)
        )
        self.log_std = nn.Parameter(torch.full((self.num_actions,), -0.5))

    def compute(self, inputs, role=""):  # type: ignore[no-untyped-def]
        return self.net(inputs["observations"]), {"log_std": self.log_std}


class Critic(DeterministicMixin, Model):
    """A centralised value on the whole observation (the ParallelEnv's state()), 2 x 64 tanh."""

    def __init__(self, state_space, action_space, device=None) -> None:  # type: ignore[no-untyped-def]
        Model.__init__(self, state_space=state_space, action_space=action_space, device=device)
        DeterministicMixin.__init__(self)
        self.net = nn.Sequential(nn.Linear(self.num_states, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, 1))

    def compute(self, inputs, role=""):  # type: ignore[no-untyped-def]
        return self.net(inputs["states"]), {}


def train(env_id: str, timesteps: int, rollouts: int, seed: int = 0) -> dict[str, dict[str, Model]]:
    """
    Train skrl's MAPPO on the PettingZoo view of a task.

    :param env_id: ``"JacoPickPushPlace-v0"``, ``"JacoBarMoving-v0"`` or ``"AntPush-v0"``
    :param timesteps: env steps of training
    :param rollouts: env steps per update
    :param seed: seed of torch, NumPy and the first reset
    :return: the models per agent (``"policy"``, ``"value"``)
    """
    set_seed(seed)  # torch, NumPy and skrl's key, which seeds the wrapper's first reset
    env = wrap_env(parallel_env(env_id), wrapper="pettingzoo")
    device = env.device
    models: dict[str, dict[str, Model]] = {
        agent: {
            "policy": Policy(env.observation_space(agent), env.action_space(agent), device),
            "value": Critic(env.state_space(agent), env.action_space(agent), device),
        }
        for agent in env.possible_agents
    }
    memories = {agent: RandomMemory(memory_size=rollouts, device=device) for agent in env.possible_agents}
    # skrl 2.1 reads an empty dict setting as a per-agent mapping that lacks the agents: give the empty ones per agent
    empty = ("learning_rate_scheduler_kwargs", "observation_preprocessor_kwargs", "state_preprocessor_kwargs")
    cfg = MAPPO_CFG(
        rollouts=rollouts,
        learning_epochs=4,
        mini_batches=2,
        learning_rate=3e-4,
        **{key: {agent: {} for agent in env.possible_agents} for key in (*empty, "value_preprocessor_kwargs")},
    )
    cfg.experiment.write_interval = 0  # no TensorBoard files
    cfg.experiment.checkpoint_interval = 0
    agent = MAPPO(
        possible_agents=env.possible_agents,
        models=models,
        memories=memories,
        observation_spaces=env.observation_spaces,
        state_spaces=env.state_spaces,
        action_spaces=env.action_spaces,
        device=device,
        cfg=cfg,
    )
    settings = {"timesteps": timesteps, "headless": True, "disable_progressbar": True, "close_environment_at_exit": False}
    SequentialTrainer(env=env, agents=agent, cfg=settings).train()
    env.close()
    return models


def evaluate(env_id: str, models: dict[str, dict[str, Model]], seed: int) -> tuple[int, float, bool]:
    """One episode of the policies' mean actions, through the PettingZoo API: its steps, team return and success."""
    env = parallel_env(env_id)
    observations, _ = env.reset(seed=seed)
    steps, total, success = 0, 0.0, False
    with torch.no_grad():
        while env.agents:
            actions = {}
            for name, obs in observations.items():
                mean, _ = models[name]["policy"].compute({"observations": torch.as_tensor(obs, dtype=torch.float32)[None]})
                actions[name] = np.clip(mean[0].numpy(), -1.0, 1.0)
            observations, rewards, _, _, infos = env.step(actions)
            steps, total = steps + 1, total + rewards[env.possible_agents[0]]
            success = bool(infos[env.possible_agents[0]]["is_success"])
    env.close()
    return steps, total, success


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip())
    parser.add_argument("--env", default="JacoBarMoving-v0", help="JacoPickPushPlace-v0, JacoBarMoving-v0 or AntPush-v0")
    parser.add_argument("--timesteps", type=int, default=1_000, help="env steps of training")
    parser.add_argument("--rollouts", type=int, default=250, help="env steps per MAPPO update")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.rollouts < 1 or args.timesteps < args.rollouts:
        parser.error(f"--timesteps ({args.timesteps}) must be at least --rollouts ({args.rollouts}), which is positive")
    models = train(args.env, args.timesteps, args.rollouts, args.seed)
    steps, total, success = evaluate(args.env, models, args.seed + 1)
    print(
        f"skrl MAPPO on {args.env}: {args.timesteps} env steps of training, {args.timesteps // args.rollouts} updates; "
        f"one episode of the mean actions: {steps} steps, team return {total:.2f}, success {success}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
