"""
Success rates as the paper reports them, across seeds, and learning curves of success rate against env steps.

Lee, Yang, Lim, "Learning to Coordinate Manipulation Skills via Skill Behavior Diversification", ICLR 2020, report
the success rate over 100 deterministic evaluation episodes with the Bernoulli standard deviation sqrt(p (1 - p)) of
the pooled episodes (Table 1), and plot success against env steps with the primitives' training steps charged to
the modular methods (Figure 5).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import load_results
from stable_baselines3.common.type_aliases import PolicyPredictor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_sbd.common.checks import check_count
from sb3_sbd.common.extras import needs_extra
from sb3_sbd.common.latent_space import latent_state
from sb3_sbd.composition.frozen import FrozenPrimitive
from sb3_sbd.composition.resolve import as_primitive

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def bernoulli_std(successes: Sequence[bool] | np.ndarray) -> float:
    """The paper's spread of a success rate: sqrt(p (1 - p)) of the pooled episodes, p their success rate."""
    p = float(np.mean(successes))
    return math.sqrt(p * (1.0 - p))


@dataclass(frozen=True)
class SuccessRate:
    """
    The outcome of a set of evaluation episodes.

    :param successes: ``is_success`` of each episode's last step
    :param returns: each episode's return
    :param lengths: each episode's length, in env steps when a ``Monitor`` wraps the base env (as ``make_vec_env``
        and RL Zoo place it), else in the evaluated env's own steps
    """

    successes: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray

    @property
    def n_episodes(self) -> int:
        return len(self.successes)

    @property
    def mean(self) -> float:
        """The success rate p."""
        return float(np.mean(self.successes))

    @property
    def std(self) -> float:
        """sqrt(p (1 - p)), as in the paper's Table 1."""
        return bernoulli_std(self.successes)

    def __str__(self) -> str:
        return f"{self.mean:.3f} +- {self.std:.3f} ({self.n_episodes} episodes)"


def evaluate_success(
    model: PolicyPredictor,
    env: VecEnv | gym.Env,
    n_eval_episodes: int = 100,
    deterministic: bool = True,
    on_step: Callable[[int, dict[str, Any], bool, bool], None] | None = None,
) -> SuccessRate:
    """
    Run ``n_eval_episodes`` episodes with SB3's ``evaluate_policy`` and collect ``info["is_success"]`` at their ends.

    :param model: the trained agent or anything with SB3's ``predict`` (for composition: PPO with the meta policy)
    :param env: the evaluation env (a VecEnv or a gymnasium env); it must report ``is_success`` in the info of an
        episode's last step
    :param n_eval_episodes: number of episodes (the paper: 100)
    :param deterministic: deterministic actions (the paper: argmax skill and mean z)
    :param on_step: called at every step of every env as ``on_step(env_index, info, done, counted)``: ``done``
        when an episode ended there, ``counted`` when it is one of the episodes this evaluation counts
    :raises KeyError: when an episode ends without ``is_success`` in its info
    :raises ValueError: for ``n_eval_episodes`` < 1 (SB3 would return no episodes, and a NaN success rate)
    """
    check_count(n_eval_episodes, "n_eval_episodes", "evaluate_success: ")
    successes: list[bool] = []

    def collect(locals_: dict[str, Any], _globals: dict[str, Any]) -> None:
        info = locals_["info"]
        counted = locals_["done"] and (not locals_["is_monitor_wrapped"] or "episode" in info)
        if counted:
            if "is_success" not in info:
                raise KeyError("The evaluation env does not report `is_success` in the info of an episode's last step")
            successes.append(bool(info["is_success"]))
        if on_step is not None:
            on_step(locals_["i"], info, bool(locals_["done"]), bool(counted))

    returns, lengths = evaluate_policy(
        model, env, n_eval_episodes=n_eval_episodes, deterministic=deterministic, return_episode_rewards=True, callback=collect
    )
    return SuccessRate(np.asarray(successes, dtype=bool), np.asarray(returns, dtype=float), np.asarray(lengths))


@dataclass(frozen=True)
class BehaviorUsage:
    """
    Whether a Modular-SBD meta policy uses the behavior embeddings z it chooses (the stage analysis of Lee, Yang,
    Lim, ICLR 2020): how much its z moves within an episode, and what its success becomes when every primitive
    gets z = 0 instead, and when one agent's primitives do while the others keep the chosen z (the same start
    states each time).

    :param within_episode_std: per agent, the standard deviation of the chosen z over an episode's meta steps,
        averaged over z's entries, then over the episodes
    :param mean_abs: per agent, the mean absolute value of the chosen z's entries over all meta steps
    :param success: the evaluation with the chosen z
    :param success_zero_z: the evaluation with z forced to 0
    :param success_zero_z_per_agent: per agent name, the evaluation with that agent's z forced to 0 only (empty
        when not measured, or with one agent)
    """

    within_episode_std: np.ndarray
    mean_abs: np.ndarray
    success: SuccessRate
    success_zero_z: SuccessRate
    success_zero_z_per_agent: dict[str, SuccessRate] = field(default_factory=dict)

    def __str__(self) -> str:
        spread = ", ".join(f"{s:.3f}" for s in self.within_episode_std)
        return (
            f"z spread within an episode per agent: {spread}; success {self.success.mean:.3f}, "
            f"with z = 0: {self.success_zero_z.mean:.3f}"
            + "".join(f", with {name}'s z = 0: {rate.mean:.3f}" for name, rate in self.success_zero_z_per_agent.items())
            + f" ({self.success.n_episodes} episodes each)"
        )


def behavior_usage(
    model: PolicyPredictor,
    env: VecEnv | gym.Env,
    n_eval_episodes: int = 100,
    seed: int | None = 0,
    per_agent: bool = True,
) -> BehaviorUsage:
    """
    Evaluate a Modular-SBD meta policy deterministically: as it is, recording the z it chooses (the ``z`` of
    :class:`~sb3_sbd.composition.HierarchicalSkillEnv`'s info), then with z forced to 0 (its ``set_zero_z``), then,
    with ``per_agent`` and several agents, with one agent's z forced to 0 at a time.

    :param model: the meta policy (PPO, or :func:`sb3_sbd.load_meta_policy`'s)
    :param env: the hierarchical env (``behavior=True``), or a VecEnv of them
    :param n_eval_episodes: episodes of each evaluation
    :param seed: seed of the env before each evaluation, so that both see the same start states (None: not seeded)
    :param per_agent: also evaluate with each agent's z forced to 0 alone (one more evaluation per agent)
    :raises ValueError: when the env does not report the chosen z (a Modular env, ``behavior=False``)
    """
    vec_env = env if isinstance(env, VecEnv) else DummyVecEnv([lambda: env])  # type: ignore[list-item, return-value]
    current: dict[int, list[np.ndarray]] = {}
    episodes: list[np.ndarray] = []

    def record(index: int, info: dict[str, Any], done: bool, counted: bool) -> None:
        if "z" not in info:
            raise ValueError("The env reports no chosen z in its info: evaluate a HierarchicalSkillEnv with behavior=True")
        current.setdefault(index, []).append(np.asarray(info["z"], dtype=float))
        if done:
            episode = np.stack(current.pop(index))
            if counted:
                episodes.append(episode)

    def evaluate_with_zero_z(zero_z: bool | list[str]) -> SuccessRate:
        vec_env.env_method("set_zero_z", zero_z)
        try:
            if seed is not None:
                vec_env.seed(seed)
            return evaluate_success(model, vec_env, n_eval_episodes)
        finally:
            vec_env.env_method("set_zero_z", False)

    if seed is not None:
        vec_env.seed(seed)
    success = evaluate_success(model, vec_env, n_eval_episodes, on_step=record)
    success_zero_z = evaluate_with_zero_z(True)
    names = [agent.name for agent in vec_env.get_attr("agents", [0])[0]]
    per_agent_rates = {name: evaluate_with_zero_z([name]) for name in names} if per_agent and len(names) > 1 else {}
    spread = np.mean([z.std(axis=0).mean(axis=-1) for z in episodes], axis=0)
    mean_abs = np.abs(np.concatenate(episodes)).mean(axis=(0, 2))
    return BehaviorUsage(spread, mean_abs, success, success_zero_z, per_agent_rates)


@dataclass(frozen=True)
class SeedSummary:
    """
    Success rates of several seeds (training runs) of one method on one task.

    :param per_seed: each seed's evaluation
    """

    per_seed: tuple[SuccessRate, ...]

    @property
    def rates(self) -> np.ndarray:
        return np.array([result.mean for result in self.per_seed])

    @property
    def mean(self) -> float:
        """Mean of the seeds' success rates."""
        return float(self.rates.mean())

    @property
    def std(self) -> float:
        """Standard deviation of the seeds' success rates (population std, 0 for one seed)."""
        return float(self.rates.std())

    @property
    def pooled(self) -> SuccessRate:
        """All seeds' episodes as one set, the way the paper pools its evaluation episodes."""
        return SuccessRate(
            np.concatenate([r.successes for r in self.per_seed]),
            np.concatenate([r.returns for r in self.per_seed]),
            np.concatenate([r.lengths for r in self.per_seed]),
        )

    def __str__(self) -> str:
        return f"{self.mean:.3f} +- {self.std:.3f} over {len(self.per_seed)} seeds (pooled: {self.pooled})"


def summarize_seeds(results: Iterable[SuccessRate]) -> SeedSummary:
    """Group the evaluations of several seeds; see :class:`SeedSummary`."""
    per_seed = tuple(results)
    if not per_seed:
        raise ValueError("summarize_seeds needs at least one evaluation")
    return SeedSummary(per_seed)


def primitive_training_steps(primitives: Iterable[Any]) -> int:
    """
    The env steps spent training a set of primitives, to charge to a modular method as the paper's Figure 5 does.
    A primitive listed twice (the same file on two agents, or for two tasks' skill lists) counts once.

    :param primitives: paths of saved SACSBD models or ``.npz`` primitives, SACSBD models or ``FrozenPrimitive``
    :raises ValueError: when a primitive does not record its ``num_timesteps``
    """
    total, seen = 0, set()
    for primitive in primitives:
        key = str(pathlib.Path(primitive).resolve()) if isinstance(primitive, (str, pathlib.Path)) else id(primitive)
        if key in seen:
            continue
        seen.add(key)
        steps = as_primitive(primitive).metadata.get("num_timesteps")
        if steps is None:
            raise ValueError(f"Primitive {primitive} does not record how many steps it was trained for")
        total += int(steps)
    return total


@dataclass(frozen=True)
class RunLogs:
    """
    The Monitor folders of one training run resumed into new folders (as RL Zoo's ``-i`` does), earliest first.
    Folder ``i + 1`` resumed from a checkpoint that the run saved at ``resumed_at[i]`` training steps, so the
    episodes of folder ``i`` that ended after it (those the resumed run took again) are left out. The episode a
    checkpoint fell in is in neither folder (the resumed run starts a new one): its steps are not counted.

    :param folders: the run's folders, earliest first
    :param resumed_at: the training steps (``num_timesteps``) of each checkpoint resumed from, one fewer than folders
    :param skill_interval: env steps per training step (T_low of a meta policy's run, whose Monitor under the
        hierarchical env counts env steps; 1 where training steps are env steps)
    """

    folders: tuple[pathlib.Path, ...]
    resumed_at: tuple[int, ...] = ()
    skill_interval: int = 1

    def __post_init__(self) -> None:
        if len(self.resumed_at) != len(self.folders) - 1:
            raise ValueError(f"{len(self.folders)} folders need {len(self.folders) - 1} resume points, got {self.resumed_at}")
        if list(self.resumed_at) != sorted(self.resumed_at):
            raise ValueError(f"The resume points {self.resumed_at} go back in training steps")


def has_monitor_files(folder: str | pathlib.Path) -> bool:
    """Whether a folder holds Monitor files (``*.monitor.csv``, as RL Zoo's runs name them)."""
    return any(pathlib.Path(folder).glob("*.monitor.csv"))


def training_episodes(log: str | pathlib.Path | RunLogs) -> Any:
    """
    The training episodes of a run's Monitor files, in order, as SB3's ``load_results`` reads them (a pandas
    DataFrame with ``r``, ``l``, ``t`` and the recorded info keywords); for a resumed run (:class:`RunLogs`) those of
    each of its folders that ended before the run resumed from a later checkpoint.

    :raises ImportError: without pandas (the extra ``plots``), which reads the Monitor files
    """
    with needs_extra("plots", "training_episodes"):
        import pandas as pd
    if not isinstance(log, RunLogs):
        return load_results(str(log))
    frames, start = [], 0
    for folder, until in zip(log.folders, (*log.resumed_at, None), strict=True):
        frame = load_results(str(folder))
        if until is not None:
            # training steps an episode took: ceil(l / T_low) meta steps for a meta policy's run
            taken = np.cumsum(-(-frame["l"].to_numpy() // log.skill_interval))
            frame = frame[taken <= until - start]
            start = until
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def success_curve(log_dir: str | pathlib.Path | RunLogs, window: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """
    Success rate of training episodes against env steps, from the ``Monitor`` files of a run.

    The Monitor must record ``is_success`` (``monitor_kwargs=dict(info_keywords=("is_success",))``) and wrap the
    base env, under the hierarchical env, so that episode lengths count env steps rather than meta steps.

    :param log_dir: folder holding the run's ``*.monitor.csv`` files, or the folders of a resumed run
    :param window: number of episodes of the moving average
    :return: cumulative env steps at the end of each episode, and the moving success rate there
    :raises ImportError: without pandas (the extra ``plots``), which reads the Monitor files
    """
    data = training_episodes(log_dir)
    if "is_success" not in data.columns:
        raise ValueError(
            f"The Monitor files in {log_dir} have no is_success column: record it with "
            "monitor_kwargs=dict(info_keywords=('is_success',))"
        )
    steps = np.cumsum(data["l"].to_numpy())
    success = data["is_success"].astype(float).rolling(window, min_periods=1).mean().to_numpy()
    return steps, success


def plot_success_curves(
    runs: Mapping[str, Sequence[str | pathlib.Path | RunLogs]],
    path: str | pathlib.Path,
    primitive_steps: Mapping[str, int] | None = None,
    window: int = 100,
    n_points: int = 200,
    title: str | None = None,
    evaluations: Mapping[str, SuccessRate] | None = None,
) -> Figure:
    """
    Write a PNG of training success rate against env steps: one line per method (the mean over its seeds, with a
    band of one standard deviation), each method's curve shifted right by the steps its primitives took to train.
    Training episodes act stochastically; a final deterministic evaluation can be marked at the curve's end.

    :param runs: the log folders (one per seed; a resumed run's as :class:`RunLogs`) of each method, e.g.
        ``{"Modular-SBD": [...], "Modular": [...]}``
    :param path: the PNG file to write
    :param primitive_steps: env steps charged to each method before its first step (see
        :func:`primitive_training_steps`); methods not listed are charged nothing
    :param window: episodes of the moving average of each run
    :param n_points: points of the common step grid on which seeds are averaged
    :param title: the figure's title
    :param evaluations: a deterministic evaluation of each method's final policy, drawn as a point at its end
    :return: the matplotlib figure
    :raises ImportError: without matplotlib or pandas (the extra ``plots``)
    """
    with needs_extra("plots", "plot_success_curves"):
        from matplotlib.figure import Figure

    figure = Figure(figsize=(6, 4))
    axes = figure.subplots()
    fewest = None  # episodes of the shortest run, if shorter than the window
    for method, log_dirs in runs.items():
        offset = (primitive_steps or {}).get(method, 0)
        curves = [success_curve(log_dir, window) for log_dir in log_dirs]
        curves = [(x, y) for x, y in curves if len(x) > 0]
        if not curves:
            raise ValueError(f"No finished episodes in the logs of {method}: {list(log_dirs)}")
        shortest = min(len(x) for x, _ in curves)
        if shortest < window:
            fewest = shortest if fewest is None else min(fewest, shortest)
        end = min(x[-1] for x, _ in curves)
        grid = np.linspace(min(x[0] for x, _ in curves), end, n_points)
        values = np.stack([np.interp(grid, x, y) for x, y in curves])
        mean, std = values.mean(axis=0), values.std(axis=0)
        label = method if offset == 0 else f"{method} (+{offset:,} primitive steps)"
        (line,) = axes.plot(grid + offset, mean, label=label)
        if len(curves) > 1:
            axes.fill_between(grid + offset, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        if evaluations and method in evaluations:
            result = evaluations[method]
            axes.errorbar(
                [end + offset],
                [result.mean],
                yerr=[result.std],
                fmt="o",
                color=line.get_color(),
                capsize=3,
                label=f"{method}: deterministic evaluation, {result.mean:.2f} ({result.n_episodes} episodes)",
            )
    axes.set_xlabel("environment steps")
    # the first points of a moving average (and all of a run shorter than the window) average fewer episodes
    averaged = f"moving average of {window} episodes"
    if fewest is not None:
        averaged = f"moving average of up to {window} episodes; the shortest run has {fewest}"
    axes.set_ylabel("training success rate")
    axes.set_ylim(-0.02, 1.02)
    axes.grid(alpha=0.3)
    axes.legend(loc="best")
    axes.set_title(f"{title}\n({averaged})" if title else averaged, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return figure


def format_table(results: Mapping[str, Mapping[str, SuccessRate | SeedSummary]]) -> str:
    """
    A Markdown table like the paper's Table 1: one row per method, one column per task, ``mean +- std`` cells.

    :param results: ``{method: {task: evaluation}}``; a :class:`SeedSummary` is shown by its pooled episodes
    """
    tasks = list(dict.fromkeys(task for row in results.values() for task in row))
    lines = ["| method | " + " | ".join(tasks) + " |", "| --- |" + " --- |" * len(tasks)]
    for method, row in results.items():
        cells = []
        for task in tasks:
            result = row.get(task)
            if isinstance(result, SeedSummary):
                result = result.pooled
            cells.append("" if result is None else f"{result.mean:.3f} +- {result.std:.3f}")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


class PrimitivePolicy:
    """
    A :class:`~sb3_sbd.composition.FrozenPrimitive` behind SB3's ``predict``, so that :func:`evaluate_success` (SB3's
    ``evaluate_policy``) runs it as it runs a SACSBD model: z is the recurrent state, and each episode's z is drawn
    from N(0, I) with NumPy's global generator (as ``SACSBD.predict`` draws it), so an evaluation that seeds NumPy
    sees the same z whichever of the two it runs. Nothing of a model file but the primitive's weights is used.

    :param primitive: the primitive (deterministic: it has no stochastic actions)
    """

    def __init__(self, primitive: FrozenPrimitive) -> None:
        self.primitive = primitive

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The primitive's action for a batch of observations, and the z used (pass it back as ``state``)."""
        if not deterministic:
            raise ValueError("A frozen primitive acts deterministically: evaluate it with deterministic=True")
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, self.primitive.obs_dim)
        z = latent_state(state, episode_start, obs.shape[0], self.primitive.latent_dim)
        return self.primitive.act(obs, z), z
