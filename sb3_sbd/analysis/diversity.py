"""
How much a primitive's behavior embedding z changes what it does, measured on fresh episodes.

- :func:`held_out_diversity`: the measures of the shipped manifests and of :class:`HeldOutDiversityCallback`, on
  deterministic episodes that no discriminator trained on, with z and start states the measure draws itself:
  (a) the primitive's own discriminator's mean per-step ``log q(z|s) - log p(z)``; (b) the information about z that a
  read-out fitted on some episodes recovers from the states of others, with other z and other starts (nats per step,
  a lower bound); (c) the share of the variance of behaviour features (Ant: speed along and across the direction,
  heading; Jaco: hand path, object's final pose) that z explains at fixed starts.
- :func:`probe` and :class:`Rollouts`: a few z values from the same start states, for pictures of the behaviours
  (``plot_diversity``): how far apart the final hand and object positions (Jaco) or the torso's path (Ant) land.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_sbd.analysis.callbacks import mean_pairwise_distance
from sb3_sbd.common.episodes import Episode, run_episode
from sb3_sbd.composition.frozen import FrozenPrimitive
from sb3_sbd.sac_sbd.discriminator import LOG_PROB_CLAMP, gaussian_log_prob, gaussian_parameters
from sb3_sbd.sac_sbd.sac_sbd import SACSBD

#: the part that names the torso's world position (x, y): the Ant envs report it in ``info``, not in the observation
TORSO = "torso"
#: info keys of the torso position, recorded where an env reports them (the Ant envs)
POSITION_KEYS = ("x_position", "y_position")

#: an observation slice, or :data:`TORSO`
Part = slice | str


@dataclass
class Rollouts:
    """
    Observations of deterministic episodes for every (z, start) pair.

    :param observations: shape (n_latents, n_starts, max_steps + 1, obs_dim); an episode that ends early is padded
        with its last observation
    :param successes: shape (n_latents, n_starts)
    :param start_seeds: the reset seed of each start state
    :param positions: shape (n_latents, n_starts, max_steps + 1, 2), the torso's world (x, y) from ``info`` (padded
        as ``observations``), or None for an env that does not report it
    """

    observations: np.ndarray
    successes: np.ndarray
    start_seeds: list[int] = field(default_factory=list)
    positions: np.ndarray | None = None

    def tracks(self, part: Part) -> np.ndarray:
        """Every step's values of an observation slice or of :data:`TORSO`, shape (n_latents, n_starts, steps, k)."""
        if isinstance(part, slice):
            return self.observations[..., part]
        if part != TORSO:
            raise ValueError(f"A part is an observation slice or {TORSO!r}, got {part!r}")
        if self.positions is None:
            raise ValueError(f"These rollouts hold no torso positions: their env reports no {POSITION_KEYS} in info")
        return self.positions

    def finals(self, part: Part) -> np.ndarray:
        """Final values of a part, shape (n_latents, n_starts, k)."""
        return self.tracks(part)[:, :, -1]

    def spread_across_latents(self, part: Part) -> float:
        """Mean over start states of the mean pairwise distance between the final ``part`` of the different z."""
        finals = self.finals(part)
        return float(np.mean([mean_pairwise_distance(finals[:, j]) for j in range(finals.shape[1])]))

    def trajectory_spread_across_latents(self, part: Part) -> float:
        """
        Mean over start states and steps of the mean pairwise distance between the ``part`` of the different z at
        the same step: how far apart the behaviours run, where a task pins the final state (a place's destination).
        """
        tracks = self.tracks(part)  # (n_latents, n_starts, steps, k)
        return float(
            np.mean([mean_pairwise_distance(tracks[:, j, t]) for j in range(tracks.shape[1]) for t in range(tracks.shape[2])])
        )

    def spread_across_starts(self, part: Part) -> float:
        """Mean over z of the mean pairwise distance between the final ``part`` of the different start states."""
        finals = self.finals(part)
        return float(np.mean([mean_pairwise_distance(f) for f in finals]))


def probed_parts(env: gym.Env) -> dict[str, Part] | None:
    """
    The parts the probe measures in an env: those its first agent's layout names (``env.unwrapped.agents``: a Jaco
    arm's hand and object), :data:`TORSO` for the ants of the Ant envs (``env.unwrapped.ants``, whose torso positions
    they report in ``info``), None for an env that names none.
    """
    agents = getattr(env.unwrapped, "agents", None)
    if agents and agents[0].parts:
        return dict(agents[0].parts)
    return {"torso": TORSO} if getattr(env.unwrapped, "ants", None) else None


def sample_latents(n_latents: int, latent_dim: int, seed: int = 0) -> np.ndarray:
    """``n_latents`` behavior embeddings from N(0, I), reproducible by ``seed``."""
    return np.random.default_rng(seed).standard_normal((n_latents, latent_dim))


def rollouts(primitive: FrozenPrimitive, env: gym.Env, latents: np.ndarray, seeds: list[int]) -> Rollouts:
    """
    Run ``primitive`` deterministically in ``env`` with each z of ``latents`` from each reset seed of ``seeds``.

    :param primitive: the frozen primitive
    :param env: its env, with a time limit
    :param latents: shape (n_latents, latent_dim)
    :param seeds: reset seeds, one start state each
    """
    limit = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 1000
    observations = np.zeros((len(latents), len(seeds), limit + 1, primitive.obs_dim))
    positions = np.zeros((len(latents), len(seeds), limit + 1, len(POSITION_KEYS)))
    successes = np.zeros((len(latents), len(seeds)), dtype=bool)
    reports_positions = True
    for i, z in enumerate(latents):
        for j, seed in enumerate(seeds):
            episode = run_episode(env, functools.partial(primitive.act, z=z), seed)
            observations[i, j] = _padded(episode.observations, limit + 1)
            infos = [episode.reset_info, *episode.infos]
            reports_positions &= all(key in info for info in infos for key in POSITION_KEYS)
            if reports_positions:
                positions[i, j] = _padded([[info[key] for key in POSITION_KEYS] for info in infos], limit + 1)
            successes[i, j] = episode.success
    return Rollouts(observations, successes, list(seeds), positions if reports_positions else None)


def _padded(rows: list, length: int) -> np.ndarray:
    """``rows`` as an array of ``length`` rows, the last row repeated (an episode that ended early)."""
    array = np.asarray(rows, dtype=np.float64)
    return np.concatenate([array, np.repeat(array[-1:], length - len(array), axis=0)])


def probe(primitive: FrozenPrimitive, env: gym.Env, seed: int = 0, n_latents: int = 5, n_starts: int = 5) -> Rollouts:
    """
    The probe of the shipped manifest and of ``plot_diversity``: ``n_latents`` z drawn with ``seed``, each run from
    the start states of env seeds ``seed + 100``, ``seed + 101``, ... (apart from the evaluation's seeds).
    """
    check_has_latent(primitive, "probe")
    starts = [seed + 100 + i for i in range(n_starts)]
    return rollouts(primitive, env, sample_latents(n_latents, primitive.latent_dim, seed), starts)


def check_has_latent(primitive: FrozenPrimitive, measure: str) -> None:
    """
    :param primitive: the primitive a measure of z is asked of
    :param measure: the measure's name, for the message
    :raises ValueError: for a primitive trained without z (``latent_dim`` 0), which has no z to measure
    """
    if primitive.latent_dim == 0:
        raise ValueError(
            f"{measure} measures what the behavior embedding z does, but this primitive has latent_dim 0: it was "
            "trained without z (the Modular baseline's), so there is no z to measure"
        )


# ---------------------------------------------------------------------------------------------- held-out measures

#: seeds of the held-out measure's draws, offset from its ``seed``: z and starts of the fit grid, then of the test grid
#: (apart from the evaluation's env seeds and from :func:`probe`'s starts)
_FIT_SEEDS, _TEST_SEEDS = 1000, 2000


@dataclass
class HeldOutDiversity:
    """
    What z does in a primitive, on fresh deterministic episodes (:func:`held_out_diversity`).

    :param discriminator_bonus: (a) mean per-step ``clamp(log q(z|s)) - clamp(log p(z))`` of the primitive's own
        discriminator on all the measure's episodes (nats; 0 is the prior's score), None without a discriminator
    :param readout_nats: (b) mean per-step ``log q(z|s) - log p(z)`` on the test episodes of a Gaussian read-out fitted
        on the fit episodes (other z, other starts): a lower bound on the information about z in one state (nats)
    :param readout_train_nats: the read-out's score on its own fit episodes (in-sample; the gap to ``readout_nats``
        is what it memorised)
    :param z_variance_share: (c) per behaviour feature, the share of its variance across the test grid (z by start)
        that the z explains: the between-z sum of squares over the total; 0 when z changes nothing
    :param z_variance_share_chance: what (c) is when z only scrambles the episode, as chaotic dynamics turn any
        change of the actions into an unrelated episode: (n_latents - 1) / (n_latents n_starts - 1), the share that
        independent noise in every cell gives in expectation. A z that steers lies above it.
    :param success_rate: success over all the measure's episodes
    :param n_latents: z per grid
    :param n_starts: start states per grid
    :param steps: states per grid (fit, test)
    """

    discriminator_bonus: float | None
    readout_nats: float
    readout_train_nats: float
    z_variance_share: dict[str, float]
    z_variance_share_chance: float
    success_rate: float
    n_latents: int
    n_starts: int
    steps: tuple[int, int]

    def as_dict(self) -> dict[str, Any]:
        """The figures as plain JSON values (a manifest entry)."""
        return {**asdict(self), "steps": list(self.steps)}


def behavior_features(env: gym.Env, episode: Episode) -> dict[str, np.ndarray]:
    """
    Features of one episode's behaviour that z may change, by env family: AntMove (the torso's mean speed along and
    across its direction in m/s, the mean heading as cos and sin of the torso's yaw), Jaco (the hand's position at a
    quarter, half, three quarters and the end of the episode; the object's final position and quaternion). Empty
    for another env.
    """
    core = env.unwrapped
    observations = np.asarray(episode.observations, dtype=np.float64)
    if hasattr(core, "direction") and all(key in info for info in episode.infos for key in POSITION_KEYS):
        from sb3_sbd.envs.ant.move import DIRECTIONS  # an Ant import only for Ant envs

        unit = np.asarray(DIRECTIONS[core.direction], dtype=np.float64)
        infos = [episode.reset_info, *episode.infos]
        positions = np.array([[info[key] for key in POSITION_KEYS] for info in infos], dtype=np.float64)
        velocity = (positions[-1] - positions[0]) / max(len(episode.infos) * float(getattr(core, "dt", 1.0)), 1e-9)
        w, x, y, z = (observations[:, k] for k in range(1, 5))  # the torso quaternion: qpos[3:7]
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return {
            "speed_along": np.array([velocity @ unit]),
            "speed_across": np.array([velocity @ np.array([-unit[1], unit[0]])]),
            "heading": np.array([np.cos(yaw).mean(), np.sin(yaw).mean()]),
        }
    parts = probed_parts(env) or {}
    hand, held = parts.get("hand"), parts.get("object")
    if isinstance(hand, slice) and isinstance(held, slice):
        steps = len(observations) - 1
        marks = [round(steps * fraction) for fraction in (0.25, 0.5, 0.75, 1.0)]
        return {
            "hand_path": observations[marks, hand].ravel(),
            "object_pose": observations[-1, held.start : held.stop + 4],  # position, then the quaternion that follows
        }
    return {}


def z_variance_share(features: np.ndarray) -> float:
    """
    Share of the variance of features laid out as (n_latents, n_starts, k) that the z (first axis) explain: the
    between-z sum of squares over the total, summed over the k features (0 when no feature varies).
    """
    grand = features.mean(axis=(0, 1))
    total = float(((features - grand) ** 2).sum())
    between = float(features.shape[1] * ((features.mean(axis=1) - grand) ** 2).sum())
    return between / total if total > 1e-12 else 0.0


def _clamped_bonus(primitive: FrozenPrimitive, states: np.ndarray, z: np.ndarray) -> np.ndarray:
    log_q = np.clip(primitive.discriminator_log_prob(states, z), -LOG_PROB_CLAMP, LOG_PROB_CLAMP)
    log_p = np.clip(_prior_log_prob(z), -LOG_PROB_CLAMP, LOG_PROB_CLAMP)
    return log_q - log_p


def _prior_log_prob(z: np.ndarray) -> np.ndarray:
    return -0.5 * (z**2).sum(axis=-1) - 0.5 * z.shape[-1] * math.log(2 * math.pi)


@dataclass
class _Grid:
    """The states, z and features of the episodes of every (z, start) pair."""

    states: np.ndarray  # (n, obs_dim): every state an action was taken in
    latents: np.ndarray  # (n, latent_dim): its z
    episode_ids: np.ndarray  # (n,)
    features: dict[str, np.ndarray]  # name -> (n_latents, n_starts, k)
    successes: np.ndarray  # (n_latents, n_starts)


def _run_grid(primitive: FrozenPrimitive, env: gym.Env, latents: np.ndarray, seeds: list[int], paired: bool = False) -> _Grid:
    """Every z of ``latents`` from every start of ``seeds``, or with ``paired`` the i-th z from the i-th start only."""
    pairs = list(zip(range(len(latents)), range(len(seeds)), strict=True)) if paired else None
    shape = (len(latents), 1) if paired else (len(latents), len(seeds))
    states: list[np.ndarray] = []
    zs: list[np.ndarray] = []
    ids: list[np.ndarray] = []
    features: dict[str, list[np.ndarray]] = {}
    successes = np.zeros(shape, dtype=bool)
    for i, j in pairs or [(i, j) for i in range(len(latents)) for j in range(len(seeds))]:
        z = latents[i]
        episode = run_episode(env, functools.partial(primitive.act, z=z), seeds[j])
        observations = np.asarray(episode.observations[:-1], dtype=np.float64)
        states.append(observations)
        zs.append(np.repeat(z[None], len(observations), axis=0))
        ids.append(np.full(len(observations), len(ids)))
        for name, value in behavior_features(env, episode).items():
            features.setdefault(name, []).append(value)
        successes[i, 0 if paired else j] = episode.success
    shaped = {name: np.asarray(v).reshape(*shape, -1) for name, v in features.items()}
    return _Grid(np.concatenate(states), np.concatenate(zs), np.concatenate(ids), shaped, successes)


def fit_readout(states: np.ndarray, latents: np.ndarray, groups: np.ndarray, seed: int = 0, iterations: int = 2000) -> Any:
    """
    Fit a Gaussian read-out q(z | s) to states and their z and return a function of (states, z) that gives
    ``log q(z|s) - log p(z)`` per state. A fifth of the z values (``groups``: which z each state was played with) is
    held back, and the read-out is the best on them of: a linear one (ridge regression on standardised states, with
    out-of-fold residual variances), an MLP of two hidden layers of 64 (as the discriminator, with weight decay,
    stopped early on the held-back z), each mixed with the prior at a weight of :data:`MIXTURE_WEIGHTS`, or the prior
    itself (0 everywhere) where none scores the held-back z above it. With few distinct z an MLP tends to learn the
    training z as clusters and to fail between them; the linear read-out interpolates.
    """
    generator = np.random.default_rng(seed)
    values = np.unique(groups)
    held_back = generator.choice(values, size=max(1, len(values) // 5), replace=False)
    validation = np.isin(groups, held_back)
    mean, std = states[~validation].mean(axis=0), states[~validation].std(axis=0) + 1e-6
    x = (states - mean) / std
    prior = _prior_log_prob(latents)
    candidates = [_linear_readout(x, latents, validation), _mlp_readout(x, latents, validation, seed, iterations)]
    best, best_score = None, 0.0  # the prior's score
    for candidate in candidates:
        # A read-out too sure of itself between the training z loses more than it gains: mix it with the prior,
        # log q = log(a q + (1 - a) p), with the weight that scores the held-back z best.
        log_q_held = candidate(x[validation], latents[validation])
        for weight in MIXTURE_WEIGHTS:
            held_score = float((_mixed(log_q_held, prior[validation], weight) - prior[validation]).mean())
            if held_score > best_score:
                best, best_score = (candidate, weight), held_score

    def score(new_states: np.ndarray, new_latents: np.ndarray) -> np.ndarray:
        if best is None:
            return np.zeros(len(new_states))
        candidate, weight = best
        new_prior = _prior_log_prob(new_latents)
        return _mixed(candidate((new_states - mean) / std, new_latents), new_prior, weight) - new_prior

    return score


#: the weights of the read-out in its mixture with the prior that :func:`fit_readout` chooses from
MIXTURE_WEIGHTS = (0.5, 0.9, 0.99, 1.0)


def _mixed(log_q: np.ndarray, log_p: np.ndarray, weight: float) -> np.ndarray:
    """log(weight q + (1 - weight) p) from the log-densities."""
    if weight >= 1.0:
        return log_q
    return np.logaddexp(math.log(weight) + log_q, math.log(1.0 - weight) + log_p)


def _linear_readout(x: np.ndarray, z: np.ndarray, validation: np.ndarray) -> Any:
    """
    log q(z|s) of a ridge regression of z on standardised states, fitted on the states outside ``validation``; the
    ridge and the residual variances are those of the best out-of-fold predictions over five folds of those z.
    """
    design = np.concatenate([x, np.ones((len(x), 1))], axis=1)
    rows = np.flatnonzero(~validation)
    folds = np.array_split(rows, 5)  # rows are grouped by z, so each fold holds whole z but for one at its edges
    best: tuple[float, float, np.ndarray] | None = None
    for ridge in (1e-2, 1.0, 1e2, 1e4):
        residuals = []
        for fold in folds:
            rest = np.setdiff1d(rows, fold)
            weights = _ridge(design[rest], z[rest], ridge)
            residuals.append(design[fold] @ weights - z[fold])
        variance = (np.concatenate(residuals) ** 2).mean(axis=0) + 1e-6
        score = float(_diagonal_log_prob(np.concatenate(residuals), 0.0, variance).mean())
        if best is None or score > best[0]:
            best = (score, ridge, variance)
    assert best is not None
    _, ridge, variance = best
    weights = _ridge(design[rows], z[rows], ridge)
    return lambda states, latents: _diagonal_log_prob(
        latents, np.concatenate([states, np.ones((len(states), 1))], axis=1) @ weights, variance
    )


def _ridge(design: np.ndarray, targets: np.ndarray, ridge: float) -> np.ndarray:
    return np.linalg.solve(design.T @ design + ridge * np.eye(design.shape[1]), design.T @ targets)


def _diagonal_log_prob(z: np.ndarray, mean: np.ndarray | float, variance: np.ndarray) -> np.ndarray:
    return -0.5 * (((z - mean) ** 2) / variance + np.log(2 * math.pi * variance)).sum(axis=-1)


def _mlp_readout(x: np.ndarray, latents: np.ndarray, validation: np.ndarray, seed: int, iterations: int) -> Any:
    """log q(z|s) of an MLP Gaussian fitted with weight decay, the state of the best held-back score kept."""
    generator = np.random.default_rng(seed + 1)
    inputs, z = th.as_tensor(x, dtype=th.float32), th.as_tensor(latents, dtype=th.float32)
    train_rows, valid_rows = np.flatnonzero(~validation), th.as_tensor(np.flatnonzero(validation))
    with th.random.fork_rng():
        th.manual_seed(seed)
        net = th.nn.Sequential(
            th.nn.Linear(x.shape[1], 64), th.nn.ReLU(), th.nn.Linear(64, 64), th.nn.ReLU(), th.nn.Linear(64, 2 * z.shape[1])
        )
        optimizer = th.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
        best, best_state = -np.inf, {k: v.clone() for k, v in net.state_dict().items()}
        for iteration in range(iterations):
            rows = th.as_tensor(generator.choice(train_rows, size=min(256, len(train_rows))))
            loss = -gaussian_log_prob(z[rows], *gaussian_parameters(net(inputs[rows]))).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            if iteration % 50 == 49:
                with th.no_grad():
                    score = gaussian_log_prob(z[valid_rows], *gaussian_parameters(net(inputs[valid_rows]))).mean().item()
                if score > best:
                    best, best_state = score, {k: v.clone() for k, v in net.state_dict().items()}
    net.load_state_dict(best_state)

    def log_q(states: np.ndarray, new_latents: np.ndarray) -> np.ndarray:
        with th.no_grad():
            parameters = gaussian_parameters(net(th.as_tensor(states, dtype=th.float32)))
            return gaussian_log_prob(th.as_tensor(new_latents, dtype=th.float32), *parameters).numpy().astype(np.float64)

    return log_q


def held_out_diversity(
    primitive: FrozenPrimitive,
    env: gym.Env,
    seed: int = 0,
    n_latents: int = 8,
    n_starts: int = 4,
    n_fit_episodes: int = 96,
    readout_iterations: int = 2000,
) -> HeldOutDiversity:
    """
    Measure what z does in ``primitive`` (see :class:`HeldOutDiversity`) on deterministic episodes with z from N(0,
    I): the read-out is fitted on ``n_fit_episodes`` episodes, each with its own z and its own start (so that it
    must generalise across both; fewer give a looser bound: on the shipped place-towards-arm 32 gave -0.65 nats, 96
    gave +0.15), and scored on a test grid of ``n_latents`` other z each run from the same
    ``n_starts`` other starts, on which (c) is taken too.

    :param primitive: the frozen primitive (with its discriminator for (a))
    :param env: its env, with a time limit
    :param seed: seed of the z draws, the start states (env seeds ``seed + 1000 + k`` for the fit episodes and
        ``seed + 2000 + k`` for the test grid) and the read-out's fit
    :param readout_iterations: gradient steps of the MLP read-out (:func:`fit_readout`)
    :raises ValueError: for a primitive without z (``latent_dim`` 0) or grids too small to measure
    """
    check_has_latent(primitive, "held_out_diversity")
    if n_latents < 2 or n_starts < 2 or n_fit_episodes < 5:
        raise ValueError(
            "held_out_diversity needs n_latents >= 2, n_starts >= 2 and n_fit_episodes >= 5, got "
            f"{n_latents}, {n_starts} and {n_fit_episodes}"
        )
    fit_latents = sample_latents(n_fit_episodes, primitive.latent_dim, seed + _FIT_SEEDS)
    fit = _run_grid(primitive, env, fit_latents, [seed + _FIT_SEEDS + k for k in range(n_fit_episodes)], paired=True)
    test_latents = sample_latents(n_latents, primitive.latent_dim, seed + _TEST_SEEDS)
    test = _run_grid(primitive, env, test_latents, [seed + _TEST_SEEDS + k for k in range(n_starts)])
    readout = fit_readout(fit.states, fit.latents, fit.episode_ids, seed, readout_iterations)
    bonus = None
    if primitive.discriminator is not None:
        states, latents = np.concatenate([fit.states, test.states]), np.concatenate([fit.latents, test.latents])
        bonus = float(_clamped_bonus(primitive, states, latents).mean())
    return HeldOutDiversity(
        discriminator_bonus=bonus,
        readout_nats=float(readout(test.states, test.latents).mean()),
        readout_train_nats=float(readout(fit.states, fit.latents).mean()),
        z_variance_share={name: z_variance_share(values) for name, values in test.features.items()},
        z_variance_share_chance=(n_latents - 1) / (n_latents * n_starts - 1),
        success_rate=float(np.concatenate([fit.successes.ravel(), test.successes.ravel()]).mean()),
        n_latents=n_latents,
        n_starts=n_starts,
        steps=(len(fit.states), len(test.states)),
    )


class HeldOutDiversityCallback(BaseCallback):
    """
    Every ``eval_freq`` env steps, measure :func:`held_out_diversity` of the SACSBD model's current actor and
    discriminator on fresh episodes of ``eval_env`` and log it: ``diversity/discriminator_bonus`` (a),
    ``diversity/readout_nats`` (b), ``diversity/readout_train_nats``, ``diversity/z_share_<feature>`` (c) with
    ``diversity/z_share_chance``, and ``diversity/success_rate``. SACSBD's ``train/discriminator_log_likelihood`` is
    the in-sample counterpart of (a): on the replay batches the discriminator trains on. A model without z
    (``latent_dim=0``) has nothing to measure: the callback warns once at the start of training and stays idle, so
    that the default callbacks of ``hyperparams/sac_sbd.yml`` also train such a model.

    :param eval_env: an env of the model's task (without z), or None for one made like the training env's first
    :param eval_freq: env steps between measures
    :param n_latents: z per grid of :func:`held_out_diversity`
    :param n_starts: start states per grid
    :param seed: seed of the measure (the same at every measure, so that the figures compare over training)
    :param verbose: 1 prints every measure
    :param measure_kwargs: further arguments of :func:`held_out_diversity` (``n_fit_episodes``, ``readout_iterations``)
    """

    def __init__(
        self,
        eval_env: gym.Env | None = None,
        eval_freq: int = 50_000,
        n_latents: int = 8,
        n_starts: int = 4,
        seed: int = 0,
        verbose: int = 0,
        **measure_kwargs: Any,
    ) -> None:
        super().__init__(verbose)
        if not isinstance(eval_freq, int) or isinstance(eval_freq, bool) or eval_freq < 1:
            raise ValueError(f"eval_freq must be a positive integer (env steps), got {eval_freq!r}")
        self.eval_env = eval_env
        self.eval_freq = eval_freq
        self.n_latents, self.n_starts, self.seed = n_latents, n_starts, seed
        self.measure_kwargs = measure_kwargs
        self.last: HeldOutDiversity | None = None
        self.idle = False  # a model without z: nothing to measure (set at the start of training)
        self._next = eval_freq

    def _init_callback(self) -> None:
        if not isinstance(self.model, SACSBD):
            raise TypeError(f"HeldOutDiversityCallback needs a SACSBD model, got {type(self.model).__name__}")
        self.idle = self.model.latent_dim == 0
        if self.idle:
            warnings.warn(
                "HeldOutDiversityCallback: the model has latent_dim 0 (no behavior embedding z), so there is no z to "
                "measure; the callback does nothing",
                UserWarning,
                stacklevel=2,
            )
            return
        if self.eval_env is None:
            env = self.model.get_env()
            spec = env.get_attr("spec")[0] if env is not None else None
            if spec is None:
                raise ValueError("HeldOutDiversityCallback needs an eval_env: the training env has no registered spec")
            # the spec of the training env's outer wrapper lists Monitor, which gym.make cannot recreate: the env bare
            self.eval_env = gym.make(dataclasses.replace(spec, additional_wrappers=()))
        self._next = (self.model.num_timesteps // self.eval_freq + 1) * self.eval_freq

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:  # between rollouts: the measure sees the actor that just trained
        if not self.idle and self.num_timesteps >= self._next:
            self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
            self.measure()

    def measure(self) -> HeldOutDiversity:
        """Measure now, log and return the figures."""
        assert self.eval_env is not None
        primitive = FrozenPrimitive.from_model(self.model)  # type: ignore[arg-type]
        result = held_out_diversity(primitive, self.eval_env, self.seed, self.n_latents, self.n_starts, **self.measure_kwargs)
        self.last = result
        if result.discriminator_bonus is not None:
            self.logger.record("diversity/discriminator_bonus", result.discriminator_bonus)
        self.logger.record("diversity/readout_nats", result.readout_nats)
        self.logger.record("diversity/readout_train_nats", result.readout_train_nats)
        for name, share in result.z_variance_share.items():
            self.logger.record(f"diversity/z_share_{name}", share)
        self.logger.record("diversity/z_share_chance", result.z_variance_share_chance)
        self.logger.record("diversity/success_rate", result.success_rate)
        if self.verbose:
            print(f"Held-out diversity at {self.num_timesteps} steps: {result.as_dict()}")
        return result


__all__ = [
    "TORSO",
    "HeldOutDiversity",
    "HeldOutDiversityCallback",
    "Part",
    "Rollouts",
    "behavior_features",
    "check_has_latent",
    "fit_readout",
    "held_out_diversity",
    "probe",
    "probed_parts",
    "rollouts",
    "sample_latents",
    "z_variance_share",
]
