"""
Compose frozen primitive skills with a PPO meta policy (Modular-SBD, or Modular with ``--modular``), evaluate it,
save it, and optionally film a composed episode.

Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020.

Without arguments it trains a small Modular-SBD meta policy on JacoPickPushPlace-v0 from the primitives at their
default paths (see ``--help``), and says how to train them when they are missing. Examples::

    python examples/compose.py
    python examples/compose.py --env AntPush-v0 --timesteps 200000 --eval-episodes 100
    python examples/compose.py --env JacoPickPushPlace-v0 --primitive right=pick.zip --primitive right=place.zip \\
        --primitive left=push.zip --video
"""

from __future__ import annotations

import argparse
import functools
import importlib
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import load_results
from stable_baselines3.common.vec_env import VecNormalize

import sb3_sbd  # noqa: F401  (registers the environments)
from sb3_sbd.analysis.evaluation import evaluate_success, plot_success_curves, primitive_training_steps
from sb3_sbd.common.checks import DEFAULT_SKILL_INTERVAL
from sb3_sbd.common.episodes import predictor_policy, run_episode
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.common.progress import ProgressLog
from sb3_sbd.common.rendering import check_rendering, save_video
from sb3_sbd.common.safe_yaml import read_python_value
from sb3_sbd.composition import FlatHybridAction, HierarchicalSkillEnv
from sb3_sbd.composition.advantages import EpisodeAdvantageNormalization
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy, freeze_meta_policy
from sb3_sbd.composition.meta_policy import MetaPolicy
from sb3_sbd.composition.shipped import close_primitive_names, served_agents, shipped_primitives
from sb3_sbd.experiments.registry import TASKS, get_method, hierarchical_kwargs, hyperparams, primitive_available
from sb3_sbd.experiments.registry import missing_primitives_message as missing_primitives_message_for
from sb3_sbd.experiments.zoo import unknown_env_message, yml_entry

# The default primitives, T_low and PPO settings of a task are those of its RL Zoo entry (hyperparams/ppo.yml for
# Modular-SBD, hyperparams/ppo_modular.yml for Modular), so that this script and
# `rl_zoo3 train --algo ppo --env <task> -conf hyperparams/ppo.yml -n <timesteps>` train the same thing.
METHOD = {False: "modular-sbd", True: "modular"}
PPO_SETTINGS = (
    "learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range", "vf_coef", "ent_coef",
    "max_grad_norm", "normalize_advantage",
)  # fmt: skip
#: The HierarchicalSkillEnv arguments of a yml entry taken beside its primitives and T_low (the AntPush entries set
#: the reference's: an unbounded z, the time limit as terminal), and the callbacks that change what is trained
ENV_OPTIONS = ("latent_bound", "timeout_as_terminal")
TRAINING_CALLBACKS = {"sb3_sbd.composition.advantages.EpisodeAdvantageNormalization": EpisodeAdvantageNormalization}


def task_defaults(task: str, modular: bool) -> tuple[dict[str, list[str]], int]:
    """The primitives per agent and the skill interval of a paper task's yml entry."""
    kwargs = hierarchical_kwargs(hyperparams(METHOD[modular], task))
    return kwargs["primitives"], int(kwargs.get("skill_interval", DEFAULT_SKILL_INTERVAL))


def ppo_settings(env_id: str, modular: bool) -> dict[str, Any]:
    """PPO's settings in the task's yml entry (the file's ``default`` entry for other envs)."""
    entry = yml_entry(get_method(METHOD[modular]).config_path, env_id)
    settings = {key: entry[key] for key in PPO_SETTINGS if key in entry}
    if "policy_kwargs" in entry:  # a "dict(...)" string, read without running it
        settings["policy_kwargs"] = read_python_value(entry["policy_kwargs"])
    return settings


def env_options(env_id: str, modular: bool) -> dict[str, Any]:
    """The task entry's ``HierarchicalSkillEnv`` arguments of :data:`ENV_OPTIONS` ({} for envs without an entry)."""
    if env_id not in TASKS:
        return {}
    kwargs = hierarchical_kwargs(hyperparams(METHOD[modular], env_id))
    return {key: kwargs[key] for key in ENV_OPTIONS if key in kwargs}


def training_callbacks(env_id: str, modular: bool) -> list[BaseCallback]:
    """The callbacks of :data:`TRAINING_CALLBACKS` that the task's yml entry lists (per-episode advantages)."""
    entry = yml_entry(get_method(METHOD[modular]).config_path, env_id)
    listed = entry.get("callback") or []
    items = listed if isinstance(listed, list) else [listed]
    names = [next(iter(item)) if isinstance(item, dict) else item for item in items]
    return [TRAINING_CALLBACKS[name]() for name in names if name in TRAINING_CALLBACKS]


def normalize_settings(env_id: str, modular: bool) -> dict[str, Any] | None:
    """The ``VecNormalize`` arguments of the task's yml entry (its ``normalize``), None without normalisation."""
    entry = yml_entry(get_method(METHOD[modular]).config_path, env_id)
    normalize = entry.get("normalize")
    if not normalize:
        return None
    return {"gamma": entry.get("gamma", 0.99), **(normalize if isinstance(normalize, dict) else {})}


class _HelpWithDefaults(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults in the help, except where the help says the default itself or there is none."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or "default" in (action.help or "").lower():
            return action.help
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip(), formatter_class=_HelpWithDefaults)
    parser.add_argument(
        "--env",
        default="JacoPickPushPlace-v0",
        help=f"composite task: a multi-agent env id ({', '.join(TASKS)} have default primitives; "
        "'module:EnvId' imports the module that registers it)",
    )
    parser.add_argument(
        "--primitive",
        action="append",
        default=[],
        metavar="AGENT=PATH",
        help="a skill of an agent: a saved SACSBD zip, a FrozenPrimitive .npz or a shipped primitive's name "
        "(sb3_sbd.shipped_primitives()); repeat it, in skill order, for every skill of every agent. Default for the "
        "paper's tasks: the primitives of the task's entry in hyperparams/ppo.yml (ppo_modular.yml with --modular)",
    )
    parser.add_argument(
        "--modular",
        action="store_true",
        help="the Modular baseline: the meta policy picks skills only (z = 0) and the default primitives are the "
        "diversity-0 ones",
    )
    parser.add_argument(
        "--allow-other-agents",
        action="store_true",
        help="let a primitive act for another agent than it was trained for (jaco/pick-right and "
        "jaco/place-towards-arm on the left arm, as Bar-Moving's yml does; their manifests' also_evaluated give "
        "their success there)",
    )
    parser.add_argument(
        "--skill-interval",
        type=int,
        default=None,
        help="T_low, env steps per meta step (default: the task's yml entry, 1 for Jaco and 5 for Ant; else 1)",
    )
    parser.add_argument("--timesteps", type=int, default=10_000, help="PPO training steps (meta steps)")
    parser.add_argument("--n-envs", type=int, default=1, help="parallel training envs (DummyVecEnv)")
    parser.add_argument("--n-steps", type=int, default=None, help="PPO rollout length per env (default: the yml's)")
    parser.add_argument("--batch-size", type=int, default=None, help="PPO minibatch size (default: the yml's)")
    parser.add_argument("--eval-episodes", type=int, default=20, help="deterministic evaluation episodes (the paper: 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of training (evaluation uses seed + 1000)")
    parser.add_argument(
        "--log-dir",
        type=pathlib.Path,
        default=None,
        help="where the Monitor logs, the model (meta_policy.zip; its actor and normalisation alone: meta_policy.npz), "
        "the success curve and the video go "
        "(default: logs/compose/<env>_<method>_seed<seed>)",
    )
    parser.add_argument("--video", action="store_true", help="write an mp4 of one deterministic composed episode")
    parser.add_argument("--video-slowdown", type=int, default=5, help="how many times slower than real time the video plays")
    parser.add_argument("--verbose", type=int, default=0, help="PPO verbosity (0: quiet, 1: training logs)")
    return parser


def resolve_primitives(args: argparse.Namespace) -> dict[str, list[str]]:
    """The primitive paths per agent: from ``--primitive``, else the task's defaults."""
    if args.primitive:
        primitives: dict[str, list[str]] = {}
        for item in args.primitive:
            agent, sep, path = item.partition("=")
            if not sep or not agent or not path:
                raise SystemExit(f"--primitive takes AGENT=PATH, got {item!r}")
            primitives.setdefault(agent, []).append(path)
        return primitives
    if args.env not in TASKS:
        raise SystemExit(f"{args.env} has no default primitives: give them with --primitive AGENT=PATH")
    return task_defaults(args.env, args.modular)[0]


def missing_primitives_message(args: argparse.Namespace, primitives: dict[str, list[str]]) -> str | None:
    missing = sorted({path for paths in primitives.values() for path in paths if not primitive_available(path)})
    if not missing:
        return None
    if args.primitive:
        lines = [f"No such primitive: {', '.join(missing)} (neither a file nor a shipped name)."]
        for path in missing:
            close = close_primitive_names(path)
            if close:
                lines.append(f"  {path}: did you mean {', '.join(close)}?")
        lines.append(f"Shipped: {', '.join(shipped_primitives())}")
        return "\n".join(lines)
    return missing_primitives_message_for(METHOD[args.modular], args.env, missing)


def check_env(env_id: str) -> str | None:
    """Why ``env_id`` cannot be made (one line, with the registered ids close to it), or None when it can."""
    module, _, name = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            return f"--env {env_id}: cannot import {module} ({e})"
    return None if name in gym.envs.registry else f"--env: {unknown_env_message(name)}"


def agents_message(env_id: str, primitives: dict[str, list[str]]) -> str | None:
    """Which of the env's agents have no primitive, or which given agents the env lacks, with what could serve them."""
    agents = [agent.name for agent in getattr(gym.make(env_id).unwrapped, "agents", [])]
    missing = [agent for agent in agents if agent not in primitives]
    unknown = [agent for agent in primitives if agent not in agents]
    if not missing and not unknown:
        return None
    lines = [f"{env_id}'s agents are {', '.join(agents)}; every one needs at least one --primitive AGENT=PATH."]
    if unknown:
        lines.append(f"  {env_id} has no agent {', '.join(unknown)}")
    served = {name: served_agents(name) for name in shipped_primitives()}
    for agent in missing:
        own = [name for name, agents in served.items() if agent.startswith(next(iter(agents)))]  # "ant" serves "ant0"
        other = [name for name, agents in served.items() if next(iter(agents)) != agent and agents.get(agent, 0) > 0]
        hint = f"shipped for it: {', '.join(own)}" if own else "none is shipped for it"
        if other:
            hint += f"; with --allow-other-agents also {', '.join(other)}"
        lines.append(f"  no primitive for agent {agent} ({hint})")
    return "\n".join(lines)


def wrap(
    env: gym.Env,
    primitives: dict[str, list[str]],
    skill_interval: int,
    behavior: bool,
    allow_other_agents: bool = False,
    **options: Any,
) -> gym.Env:
    """The meta-level env PPO trains on (``options``: further ``HierarchicalSkillEnv`` arguments)."""
    hierarchical = HierarchicalSkillEnv(
        env, primitives, skill_interval=skill_interval, behavior=behavior, allow_other_agents=allow_other_agents, **options
    )
    return FlatHybridAction(hierarchical) if behavior else hierarchical


def record_video(model: FrozenMetaPolicy, args: argparse.Namespace, wrapper: functools.partial, path: pathlib.Path) -> str:
    """
    Film one deterministic episode at every env step (not only at meta steps), ``--video-slowdown`` times slower
    than real time; returns what was written (:func:`sb3_sbd.common.rendering.save_video`).
    """
    base = gym.make(args.env, render_mode="rgb_array")
    frames_env = gym.wrappers.RenderCollection(base)
    env = wrapper(frames_env)
    run_episode(env, predictor_policy(model), seed=args.seed + 2000)
    frames = frames_env.render()  # RenderCollection: the list of frames since the reset
    env.close()
    # sb3-sbd's envs: render_fps is 1 / their step time
    return save_video(path, frames, base.metadata.get("render_fps", 30), slowdown=args.video_slowdown)


def missing_extras_message(video: bool) -> str | None:
    """
    What this script needs of sb3-sbd's extras and is not installed, said before training rather than after: the
    success curve's matplotlib and pandas (``plots``), and with ``--video`` imageio-ffmpeg (``video``); None when all
    are.
    """
    try:
        with needs_extra("plots", "examples/compose.py (its success curve)"):
            import matplotlib  # noqa: F401
            import pandas  # noqa: F401
        if video:
            with needs_extra("video", "examples/compose.py --video"):
                import imageio_ffmpeg  # noqa: F401  (imageio's mp4 writer)
    except ImportError as e:
        return str(e)
    return None


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    message = check_env(args.env)
    if message:
        print(message, file=sys.stderr)
        return 2
    primitives = resolve_primitives(args)
    message = missing_primitives_message(args, primitives) or agents_message(args.env, primitives)
    if message:
        print(message, file=sys.stderr)
        return 2
    message = missing_extras_message(args.video)
    if message:
        print(message, file=sys.stderr)
        return 2
    if args.video:
        check_rendering(args.env)  # fail now rather than after training
    behavior = not args.modular
    method = "Modular-SBD" if behavior else "Modular"
    skill_interval = args.skill_interval or (
        task_defaults(args.env, args.modular)[1] if args.env in TASKS else DEFAULT_SKILL_INTERVAL
    )
    log_dir = args.log_dir or pathlib.Path("logs") / "compose" / f"{args.env.split(':')[-1]}_{method}_seed{args.seed}"
    log_dir.mkdir(parents=True, exist_ok=True)
    # the yml's default primitives may serve another agent than they were trained for (Bar-Moving's left arm)
    yml_primitives = not args.primitive and args.env in TASKS
    allow_other = args.allow_other_agents or (
        yml_primitives and bool(hierarchical_kwargs(hyperparams(METHOD[args.modular], args.env)).get("allow_other_agents"))
    )
    wrapper = functools.partial(
        wrap,
        primitives=primitives,
        skill_interval=skill_interval,
        behavior=behavior,
        allow_other_agents=allow_other,
        **env_options(args.env, args.modular),
    )
    try:  # what the primitives refuse (another agent's, a wrong shape), said before training
        wrapper(gym.make(args.env.split(":")[-1])).close()
    except ValueError as e:
        print(str(e).replace("pass allow_other_agents=True", "give --allow-other-agents"), file=sys.stderr)
        return 2

    monitor_kwargs = {"info_keywords": ("is_success",)}
    env = make_vec_env(
        args.env, args.n_envs, args.seed, monitor_dir=str(log_dir), wrapper_class=wrapper, monitor_kwargs=monitor_kwargs
    )
    normalize = normalize_settings(args.env, args.modular)
    if normalize is not None:  # the meta input normalised by running statistics, as the reference's meta policy
        env = VecNormalize(env, **normalize)
    settings = ppo_settings(args.env, args.modular)
    settings.update({key: value for key in ("n_steps", "batch_size") if (value := getattr(args, key)) is not None})
    model = PPO(MetaPolicy, env, seed=args.seed, verbose=args.verbose, device="cpu", **settings)
    skills = {agent: [pathlib.Path(path).name for path in paths] for agent, paths in primitives.items()}
    print(f"{method} on {args.env}: skills {skills}, T_low = {skill_interval}, {args.timesteps:,} meta steps")
    model.learn(args.timesteps, callback=[ProgressLog(prefix="  training: "), *training_callbacks(args.env, args.modular)])
    model.save(log_dir / "meta_policy.zip")
    # weights and normalisation statistics only: what evaluation and the video run, and what a release ships
    meta = freeze_meta_policy(model, metadata={"env": args.env, "method": method, "seed": args.seed})
    meta.save(log_dir / "meta_policy.npz")

    print(f"evaluating {args.eval_episodes} deterministic episodes ...")
    eval_env = make_vec_env(args.env, 1, args.seed + 1000, wrapper_class=wrapper)
    result = evaluate_success(meta, eval_env, n_eval_episodes=args.eval_episodes)
    print(f"success rate: {result} (mean return {result.returns.mean():.2f})")

    charged = {method: primitive_training_steps(path for paths in primitives.values() for path in paths)}
    episodes = len(load_results(str(log_dir)))
    made = [log_dir / "meta_policy.zip", log_dir / "meta_policy.npz"]
    if episodes:
        plot_success_curves(
            {method: [log_dir]},
            log_dir / "success_curve.png",
            primitive_steps=charged,
            window=max(1, min(100, episodes // 5)),  # a curve, not one mean, when a short run has few episodes
            evaluations={method: result},
            title=args.env,
        )
        made.append(log_dir / "success_curve.png")
    else:
        print("no training episode finished: no success curve (train for more --timesteps)")
    if args.video:
        written = record_video(meta, args, wrapper, log_dir / "episode.mp4")
        made.append(log_dir / "episode.mp4")
        print(f"filmed one deterministic episode ({written})")
    print("made: " + ", ".join(str(path) for path in made) + f" (and the Monitor log of {episodes} training episodes)")
    if args.env in TASKS and not args.primitive:  # the commands below use the default primitives
        config = get_method(METHOD[args.modular]).config
        print("next:")
        print(f"  python examples/compose.py --env {args.env}{'' if args.modular else ' --modular'}   # the other method")
        print(f"  python examples/compose.py --env {args.env} --timesteps 200000 --eval-episodes 100   # longer")
        print(f"  rl_zoo3 train --algo ppo --env {args.env} -conf hyperparams/{config}   # the paper's budget, through RL Zoo")
    return 0


if __name__ == "__main__":
    sys.exit(main())
