"""
A trained meta policy as a small weights-only file: the deterministic actor of a PPO :class:`MetaPolicy` and the
statistics of its observation normalisation, run in NumPy.

A shipped meta policy is evaluated without training and without unpickling anything::

    meta = sb3_sbd.load_meta_policy("pick_push_place_modular_sbd.npz")
    print(sb3_sbd.evaluate_success(meta, hierarchical_env, n_eval_episodes=100))

``predict`` takes the raw meta observation (what :class:`~sb3_sbd.composition.HierarchicalSkillEnv` returns),
normalises it as ``VecNormalize`` did in training, and returns what ``PPO.predict(obs, deterministic=True)``
returns on the normalised observation: the argmax skill of each agent and the mean z (the paper's evaluation),
clipped to the action space's bound when z has one. A meta policy with a state-dependent log-std is frozen the same
way: only the logits and means of its action net are kept.
"""

from __future__ import annotations

import itertools
import json
import pathlib
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from torch import nn

from sb3_sbd.common.checks import MAX_LATENT_DIM, check_array, check_count, check_real
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.common.numpy_mlp import ACTIVATIONS, mlp_forward
from sb3_sbd.common.save_util import read_npz_with_header
from sb3_sbd.composition.meta_policy import HybridDistribution

if TYPE_CHECKING:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

_FORMAT = "sb3-sbd-meta-policy-1"
#: The most layers a frozen meta policy may have (the package's have 3), and the most skills of one agent
MAX_LAYERS, MAX_SKILLS = 64, 10_000


class FrozenMetaPolicy:
    """
    The deterministic actor of a meta policy, in NumPy: ``predict`` as SB3's, for :func:`sb3_sbd.evaluate_success`.

    :param weights: ``(W, b)`` of each hidden layer of the actor, then of its action net
    :param activation: ``"ReLU"`` or ``"Tanh"``
    :param observation_space: the meta observation space (raw, before normalisation)
    :param action_space: a :class:`HybridBox` (Modular-SBD) or a ``MultiDiscrete`` (Modular)
    :param obs_mean: running mean of the normalisation (None: observations are used as they are)
    :param obs_var: running variance of the normalisation
    :param clip_obs: bound of normalised observations
    :param epsilon: added to the variance, as ``VecNormalize`` does
    :param metadata: JSON-serialisable facts (task, method, seed, steps)
    """

    def __init__(
        self,
        weights: list[tuple[np.ndarray, np.ndarray]],
        activation: str,
        observation_space: spaces.Box,
        action_space: HybridBox | spaces.MultiDiscrete,
        obs_mean: np.ndarray | None = None,
        obs_var: np.ndarray | None = None,
        clip_obs: float = 10.0,
        epsilon: float = 1e-8,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        where = "Meta policy: "
        if activation not in ACTIVATIONS:
            raise ValueError(f"{where}unsupported activation {activation!r}; supported: {', '.join(ACTIVATIONS)}")
        if not isinstance(action_space, (HybridBox, spaces.MultiDiscrete)):
            raise ValueError(f"{where}a meta policy acts on a HybridBox or a MultiDiscrete, got {action_space}")
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(f"{where}the observation space must be a flat Box, got {observation_space}")
        self.obs_dim = int(observation_space.shape[0])
        if not isinstance(weights, (list, tuple)) or not 1 <= len(weights) <= MAX_LAYERS:
            raise ValueError(f"{where}the actor must have 1 to {MAX_LAYERS} layers, got {len(weights)}")
        n_out = _n_outputs(action_space)
        self.weights = []
        inputs = self.obs_dim
        for i, (w, b) in enumerate(weights):
            w = check_array(w, f"the weight of layer {i} (w{i})", where, ndim=2)
            b = check_array(b, f"the bias of layer {i} (b{i})", where, shape=(w.shape[0],))
            if w.shape[1] != inputs:
                raise ValueError(f"{where}layer {i}: weight of shape {w.shape}, expected {(len(b), inputs)}")
            self.weights.append((w.astype(np.float32), b.astype(np.float32)))
            inputs = w.shape[0]
        if inputs != n_out:
            raise ValueError(f"{where}the action net has {inputs} outputs, the action space {action_space} needs {n_out}")
        if (obs_mean is None) != (obs_var is None):
            raise ValueError(f"{where}give both obs_mean and obs_var, or neither")
        shape = (self.obs_dim,)
        self.obs_mean = None if obs_mean is None else check_array(obs_mean, "obs_mean", where, shape=shape)
        self.obs_var = None if obs_var is None else check_array(obs_var, "obs_var", where, shape=shape, non_negative=True)
        self.clip_obs = check_real(clip_obs, "clip_obs", where, minimum=0.0, strict=True)
        self.epsilon = check_real(epsilon, "epsilon", where, minimum=0.0)
        if self.obs_var is not None and (self.obs_var + self.epsilon <= 0).any():
            raise ValueError(f"{where}obs_var + epsilon must be > 0 (it divides the observation), got obs_var 0 and epsilon 0")
        self.activation = activation
        self.observation_space = observation_space
        self.action_space = action_space
        self.metadata = dict(metadata or {})

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The observation as the policy saw it in training (``VecNormalize.normalize_obs``)."""
        if self.obs_mean is None or self.obs_var is None:
            return obs
        return np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """
        The most likely skill of each agent and the mean z for a raw meta observation or a batch of them.

        :raises ValueError: for ``deterministic=False`` (the frozen policy keeps no sampling distribution) or an
            observation of the wrong size
        """
        if not deterministic:
            raise ValueError("A frozen meta policy acts deterministically: evaluate it with deterministic=True")
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            raise ValueError(f"The meta policy observes {self.obs_dim} entries, got shape {obs.shape}")
        if not np.isfinite(obs).all():
            raise ValueError(f"The meta observation holds NaN or infinite values: {obs}")
        x = self.normalize(obs.reshape(-1, self.obs_dim)).astype(np.float32)
        out = mlp_forward(x, self.weights, ACTIVATIONS[self.activation])
        actions = _mode(out, self.action_space)
        return (actions[0] if single else actions), None

    def save(self, path: str | pathlib.Path) -> None:
        """Write weights, normalisation statistics, spaces and metadata to a small ``.npz`` (no pickles)."""
        space = self.action_space
        header = {
            "format": _FORMAT,
            "activation": self.activation,
            "n_layers": len(self.weights),
            "action_space": (
                {
                    "type": "HybridBox",
                    "skill_counts": list(space.skill_counts),
                    "latent_dim": space.latent_dim,
                    "latent_bound": space.latent_bound if space.latent_bounded else None,  # None: unbounded
                }
                if isinstance(space, HybridBox)
                else {"type": "MultiDiscrete", "nvec": space.nvec.tolist()}
            ),
            "normalization": None if self.obs_mean is None else {"clip_obs": self.clip_obs, "epsilon": self.epsilon},
            "metadata": self.metadata,
        }
        arrays = {"obs_low": self.observation_space.low, "obs_high": self.observation_space.high}
        for i, (w, b) in enumerate(self.weights):
            arrays[f"w{i}"], arrays[f"b{i}"] = w, b
        if self.obs_mean is not None and self.obs_var is not None:
            arrays["obs_mean"], arrays["obs_var"] = self.obs_mean, self.obs_var
        np.savez_compressed(path, header=np.array(json.dumps(header)), **arrays)  # type: ignore[arg-type]

    @classmethod
    def load(cls, path: str | pathlib.Path) -> FrozenMetaPolicy:
        """
        Read a file of :meth:`save`; nothing in it is unpickled. Every array is checked (shape, finiteness, the
        variance's sign) and every header field, with a message that names the file and the field.
        """
        where = f"{path}: "
        arrays, header = read_npz_with_header(path, "sb3-sbd meta policy file", (_FORMAT,))
        n_layers = check_count(header.get("n_layers"), "its header's n_layers", where, maximum=MAX_LAYERS)
        norm = header.get("normalization")
        if norm is not None and (not isinstance(norm, dict) or not set(norm) <= {"clip_obs", "epsilon"}):
            raise ValueError(f"{where}its header's normalization must hold clip_obs and epsilon, got {norm!r}")
        needed = [f"{kind}{i}" for i in range(n_layers) for kind in ("w", "b")] + ["obs_low", "obs_high"]
        needed += ["obs_mean", "obs_var"] if norm is not None else []
        missing = [name for name in needed if name not in arrays]
        if missing:
            raise ValueError(f"{where}it lacks the entries {missing} (its header names {n_layers} layers)")
        for key in ("activation", "action_space", "metadata"):
            if key not in header:
                raise ValueError(f"{where}its header has no {key!r}")
        if not isinstance(header["metadata"], dict):
            raise ValueError(f"{where}its header's metadata must be a JSON object, got {header['metadata']!r}")
        for bound in ("obs_low", "obs_high"):
            check_array(arrays[bound], bound, where, ndim=1, finite=False)
        obs_space = spaces.Box(arrays["obs_low"], arrays["obs_high"], dtype=arrays["obs_low"].dtype)  # type: ignore[arg-type]
        action_space = _action_space(header["action_space"], where)
        mean, var = (arrays["obs_mean"], arrays["obs_var"]) if norm is not None else (None, None)
        weights = [(arrays[f"w{i}"], arrays[f"b{i}"]) for i in range(n_layers)]
        try:
            return cls(weights, header["activation"], obs_space, action_space, mean, var, **(norm or {}),
                       metadata=header["metadata"])  # fmt: skip
        except (ValueError, TypeError) as e:
            message = str(e).removeprefix("Meta policy: ")
            raise ValueError(message if message.startswith(str(path)) else f"{where}{message}") from None


def _action_space(described: Any, where: str) -> HybridBox | spaces.MultiDiscrete:
    """The action space of a meta policy file's header, its counts and bounds checked."""
    if not isinstance(described, dict) or described.get("type") not in ("HybridBox", "MultiDiscrete"):
        raise ValueError(f"{where}its header's action_space must be a HybridBox or a MultiDiscrete, got {described!r}")
    key = "skill_counts" if described["type"] == "HybridBox" else "nvec"
    counts = described.get(key)
    if not isinstance(counts, list) or not counts or len(counts) > MAX_LAYERS:
        raise ValueError(f"{where}its action_space's {key} must be a non-empty list of skill counts, got {counts!r}")
    for count in counts:
        check_count(count, f"each of its action_space's {key}", where, maximum=MAX_SKILLS)
    if described["type"] == "MultiDiscrete":
        return spaces.MultiDiscrete(counts)
    latent_dim = check_count(described.get("latent_dim"), "its action_space's latent_dim", where, maximum=MAX_LATENT_DIM)
    bound = described.get("latent_bound")
    if bound is not None:  # None: an unbounded z (files written before it existed always hold a number)
        bound = check_real(bound, "its action_space's latent_bound", where, minimum=0.0, strict=True)
    return HybridBox(counts, latent_dim, bound)


def _n_outputs(space: HybridBox | spaces.MultiDiscrete) -> int:
    if isinstance(space, HybridBox):
        return sum(space.skill_counts) + space.n_agents * space.latent_dim
    return int(np.sum(space.nvec))


def _mode(out: np.ndarray, space: HybridBox | spaces.MultiDiscrete) -> np.ndarray:
    """The most likely action of the distributions the action net's outputs parametrise (SB3's ``mode``)."""
    counts = space.skill_counts if isinstance(space, HybridBox) else tuple(int(n) for n in space.nvec)
    bounds = np.cumsum((0, *counts))
    skills = np.stack([out[:, lo:hi].argmax(axis=1) for lo, hi in itertools.pairwise(bounds)], axis=1)
    if not isinstance(space, HybridBox):
        return skills.astype(np.int64)
    means = out[:, bounds[-1] :]
    # PPO.predict clips Box actions to their bounds: the skill entries are in range, the means are clipped
    return np.clip(np.concatenate([skills.astype(np.float32), means], axis=1), space.low, space.high)


def freeze_meta_policy(
    model: PPO, vec_normalize: VecNormalize | None = None, metadata: dict[str, Any] | None = None
) -> FrozenMetaPolicy:
    """
    The deterministic actor of a PPO meta policy (with the normalisation statistics of its ``VecNormalize``).

    :param model: PPO with a :class:`~sb3_sbd.composition.MetaPolicy` (or another MLP ``ActorCriticPolicy``)
    :param vec_normalize: the training env's ``VecNormalize`` (default: the model's env, where it is one)
    :param metadata: facts to keep with the weights (task, method, seed)
    :raises ValueError: for a policy that is not a plain MLP on a HybridBox or MultiDiscrete action space
    """
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from stable_baselines3.common.vec_env import VecNormalize, unwrap_vec_normalize

    policy = model.policy
    if not isinstance(policy, ActorCriticPolicy) or not isinstance(policy.pi_features_extractor, FlattenExtractor):
        raise ValueError("freeze_meta_policy needs an ActorCriticPolicy with the default FlattenExtractor")
    modules = [*policy.mlp_extractor.policy_net.children(), policy.action_net]
    layers = [m for m in modules if isinstance(m, nn.Linear)]
    activations = {type(m).__name__ for m in modules if isinstance(m, (nn.ReLU, nn.Tanh))}
    if len(layers) + sum(isinstance(m, (nn.ReLU, nn.Tanh)) for m in modules) != len(modules) or len(activations) > 1:
        raise ValueError("freeze_meta_policy needs an MLP actor of Linear layers and one activation (ReLU or Tanh)")
    weights = [(m.weight.detach().cpu().numpy(), m.bias.detach().cpu().numpy()) for m in layers]
    distribution = policy.action_dist
    if isinstance(distribution, HybridDistribution) and distribution.state_dependent_log_std:
        # the deterministic actor needs the logits and the means only: the log-std outputs (the last block) stay behind
        kept = distribution.n_outputs - distribution.latent_size
        weights[-1] = (weights[-1][0][:kept], weights[-1][1][:kept])
    env = model.get_env()
    if vec_normalize is None and env is not None:
        vec_normalize = unwrap_vec_normalize(env)
    stats: dict[str, Any] = {}
    if isinstance(vec_normalize, VecNormalize) and vec_normalize.norm_obs:
        rms = vec_normalize.obs_rms
        if not isinstance(rms, RunningMeanStd):
            raise ValueError("freeze_meta_policy needs a flat (Box) observation normalisation")
        stats = {
            "obs_mean": rms.mean,
            "obs_var": rms.var,
            "clip_obs": vec_normalize.clip_obs,
            "epsilon": vec_normalize.epsilon,
        }
    observation_space = model.observation_space
    action_space = model.action_space
    if not isinstance(observation_space, spaces.Box) or not isinstance(action_space, (HybridBox, spaces.MultiDiscrete)):
        raise ValueError(
            f"freeze_meta_policy needs a Box observation and a HybridBox or MultiDiscrete action, got {action_space}"
        )
    info = {"num_timesteps": int(model.num_timesteps), **(metadata or {})}
    return FrozenMetaPolicy(
        weights, activations.pop() if activations else "ReLU", observation_space, action_space, **stats, metadata=info
    )


def save_meta_policy(
    model: PPO, path: str | pathlib.Path, vec_normalize: VecNormalize | None = None, metadata: dict[str, Any] | None = None
) -> pathlib.Path:
    """
    Write the deterministic actor of a PPO meta policy and its normalisation statistics as a small ``.npz`` (see
    :func:`freeze_meta_policy`), for :func:`load_meta_policy`.
    """
    path = pathlib.Path(path)
    freeze_meta_policy(model, vec_normalize, metadata).save(path)
    return path


def load_meta_policy(path: str | pathlib.Path) -> FrozenMetaPolicy:
    """A meta policy written by :func:`save_meta_policy`, ready for ``evaluate_success`` on the raw hierarchical env."""
    return FrozenMetaPolicy.load(path)
