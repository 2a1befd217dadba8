"""The frozen primitive: a trained SACSBD actor, deterministic, in plain NumPy, for composition."""

from __future__ import annotations

import json
import pathlib
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from gymnasium import spaces
from torch import nn

from sb3_sbd.latent_space import append_latent
from sb3_sbd.policies.discriminator import gaussian_log_prob, gaussian_parameters
from sb3_sbd.policies.normalizer import NORMALIZED_CLIP, OBS_CLIP
from sb3_sbd.save_util import box_from_fields, read_sacsbd_metadata, read_zip_weights, readable_data

if TYPE_CHECKING:
    from sb3_sbd.sac_sbd import SACSBD

_ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {"ReLU": lambda x: np.maximum(x, 0.0), "Tanh": np.tanh}
_FORMAT = "sb3-sbd-primitive-2"  # 2: input normalisation; 1 (read too): none
_READABLE_FORMATS = ("sb3-sbd-primitive-1", _FORMAT)


@dataclass(frozen=True)
class InputNormalization:
    """
    The input normalisation a primitive was trained with (``ObservationNormalizer``): clip the raw input to
    ``+-obs_clip``, standardise by ``mean`` and ``std``, clip to ``+-normalized_clip``.

    :param mean: per feature of the observation with z appended
    :param std: same shape as ``mean``
    :param obs_clip: bound of the raw input
    :param normalized_clip: bound of the normalised input
    """

    mean: np.ndarray
    std: np.ndarray
    obs_clip: float = OBS_CLIP
    normalized_clip: float = NORMALIZED_CLIP

    def __call__(self, x: np.ndarray, features: slice = slice(None)) -> np.ndarray:
        """Normalise ``x``, whose last axis holds the ``features`` of the statistics."""
        clipped = np.clip(x, -self.obs_clip, self.obs_clip)
        return np.clip((clipped - self.mean[features]) / self.std[features], -self.normalized_clip, self.normalized_clip)


class FrozenPrimitive:
    """
    The deterministic actor of a trained SACSBD primitive, evaluated with NumPy: ``act(obs, z)`` returns the
    tanh-squashed mean action, scaled to the action space, without gradients, SB3 preprocessing or torch calls,
    because composition calls it every env step for every agent. Critics and optimizers are left behind (a frozen primitive is
    actor weights and normalisation statistics); the discriminator's weights may travel along for analysis
    (:meth:`discriminator_log_prob`). A primitive trained with input normalisation carries its statistics
    (``normalization``) and normalises its inputs as the trained policy did.

    :param weights: ``[(W, b), ...]`` of the hidden layers then the mean layer, ``W`` of shape (out, in)
    :param observation_space: the environment observation space the primitive was trained on (without z)
    :param action_space: its action space
    :param latent_dim: size of the behavior embedding z
    :param activation: name of the hidden activation (``"ReLU"`` or ``"Tanh"``)
    :param metadata: free-form facts about the primitive (env id, diversity coefficient, ...)
    :param discriminator: ``[(W, b), ...]`` of the discriminator's hidden layers then its head, or None
    :param normalization: the input normalisation of actor and discriminator, or None (inputs used as they are)
    """

    def __init__(
        self,
        weights: list[tuple[np.ndarray, np.ndarray]],
        observation_space: spaces.Box,
        action_space: spaces.Box,
        latent_dim: int,
        activation: str = "ReLU",
        metadata: dict[str, Any] | None = None,
        discriminator: list[tuple[np.ndarray, np.ndarray]] | None = None,
        normalization: InputNormalization | None = None,
    ) -> None:
        if activation not in _ACTIVATIONS:
            raise ValueError(f"Unsupported activation {activation!r}: frozen primitives support {sorted(_ACTIVATIONS)}")
        self.weights = _as_float64(weights)
        self.discriminator = _as_float64(discriminator) if discriminator else None
        source = f"{metadata['source']}: " if metadata and metadata.get("source") else "Primitive: "
        _check_finite(self.weights, "actor", source)
        _check_finite(self.discriminator or [], "discriminator", source)
        if not (np.isfinite(action_space.low).all() and np.isfinite(action_space.high).all()):
            raise ValueError(
                f"{source}its action space bounds must be finite (the actor's tanh output is scaled to "
                f"them), got {action_space}"
            )
        if not isinstance(latent_dim, (int, np.integer)) or isinstance(latent_dim, bool) or latent_dim < 1:
            raise ValueError(f"{source}latent_dim must be a positive integer, got {latent_dim!r}")
        self.observation_space = observation_space
        self.action_space = action_space
        self.latent_dim = int(latent_dim)
        self.activation = activation
        self._act_fn = _ACTIVATIONS[activation]
        self.metadata = dict(metadata or {})
        in_dim = self.weights[0][0].shape[1]
        obs_dim, act_dim = observation_space.shape[0], action_space.shape[0]
        if in_dim != obs_dim + self.latent_dim or self.weights[-1][0].shape[0] != act_dim:
            raise ValueError(
                f"Actor weights map {in_dim} -> {self.weights[-1][0].shape[0]}, but the spaces ask for "
                f"obs {obs_dim} + z {self.latent_dim} -> action {act_dim}"
            )
        self._low = action_space.low.astype(np.float64)
        self._half_range = 0.5 * (action_space.high - action_space.low).astype(np.float64)
        if normalization is not None and np.shape(normalization.mean) != (in_dim,):
            raise ValueError(f"Normalisation statistics of shape {np.shape(normalization.mean)} for an input of {in_dim}")
        self.normalization = normalization

    @property
    def obs_dim(self) -> int:
        return int(self.observation_space.shape[0])

    @property
    def action_dim(self) -> int:
        return int(self.action_space.shape[0])

    def act(self, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
        """
        Deterministic action for observation(s) and behavior embedding(s).

        :param obs: shape (obs_dim,) or (n, obs_dim), the environment observation without z
        :param z: shape (latent_dim,) or (n, latent_dim)
        :return: action(s) in the action space's bounds, shape (action_dim,) or (n, action_dim)
        """
        x = append_latent(obs, z, np.float64)
        if x.shape[-1] != self.obs_dim + self.latent_dim:
            raise ValueError(
                f"act() got obs of shape {np.shape(obs)} and z of shape {np.shape(z)}; expected "
                f"({self.obs_dim},) and ({self.latent_dim},)"
            )
        if self.normalization is not None:
            x = self.normalization(x)
        for w, b in self.weights[:-1]:
            x = self._act_fn(x @ w.T + b)
        w, b = self.weights[-1]
        squashed = np.tanh(x @ w.T + b)
        return (self._low + (squashed + 1.0) * self._half_range).astype(np.float32)

    def discriminator_log_prob(self, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
        """log q_phi(z | s) of the shipped discriminator, summed over z (its layers in NumPy, then the policy's density)."""
        if self.discriminator is None:
            raise ValueError("This primitive was frozen without its discriminator")
        x = np.asarray(obs, dtype=np.float64)
        if self.normalization is not None:  # the discriminator reads the normalised state; its target is the raw z
            x = self.normalization(x, slice(0, self.obs_dim))
        indices = self.metadata.get("discriminator_obs_indices")
        if indices is not None:  # the features it was trained on (SACSBDPolicy's discriminator_obs_indices)
            x = x[..., np.asarray(indices, dtype=np.int64)]
        for w, b in self.discriminator[:-1]:
            x = self._act_fn(x @ w.T + b)
        w, b = self.discriminator[-1]
        mean, log_std = gaussian_parameters(th.from_numpy(x @ w.T + b))
        return gaussian_log_prob(th.from_numpy(np.array(z, dtype=np.float64)), mean, log_std).numpy()

    # ---------------------------------------------------------------- construction

    @classmethod
    def from_state_dict(
        cls,
        state_dict: dict[str, th.Tensor],
        observation_space: spaces.Box,
        action_space: spaces.Box,
        latent_dim: int,
        activation: str = "ReLU",
        metadata: dict[str, Any] | None = None,
        normalizer_kwargs: dict[str, float] | None = None,
    ) -> FrozenPrimitive:
        """
        Build from a SACSBD policy state dict (the keys ``actor.latent_pi.*`` and ``actor.mu.*``, and
        ``obs_normalizer.mean`` and ``.std`` for a policy that normalises its inputs).

        :param normalizer_kwargs: the policy's ``normalizer_kwargs`` (its clip bounds; default the reference's)
        """
        if "actor.mu.weight" not in state_dict:
            raise ValueError("The policy state dict has no actor mean layer (actor.mu): not a SAC actor")
        actor = _mlp_layers(state_dict, "actor.latent_pi", "actor.mu")
        discriminator = (
            _mlp_layers(state_dict, "discriminator.body", "discriminator.head")
            if "discriminator.head.weight" in state_dict
            else None
        )
        normalization = None
        if "obs_normalizer.mean" in state_dict:
            bounds = {k: float(v) for k, v in (normalizer_kwargs or {}).items() if k in ("obs_clip", "normalized_clip")}
            normalization = InputNormalization(
                state_dict["obs_normalizer.mean"].cpu().numpy().astype(np.float64),
                state_dict["obs_normalizer.std"].cpu().numpy().astype(np.float64),
                **bounds,
            )
        return cls(actor, observation_space, action_space, latent_dim, activation, metadata, discriminator, normalization)

    @classmethod
    def from_model(cls, model: SACSBD, metadata: dict[str, Any] | None = None) -> FrozenPrimitive:
        """Freeze the actor of a SACSBD model (a copy: training the model further does not change it)."""
        if model.use_sde:
            raise ValueError("Frozen primitives do not support gSDE actors (use_sde=True)")
        info = {"diversity_coef": model.diversity_coef, "num_timesteps": model.num_timesteps, **(metadata or {})}
        if model.policy.discriminator_obs_indices is not None:
            info["discriminator_obs_indices"] = list(model.policy.discriminator_obs_indices)
        return cls.from_state_dict(
            {k: v.detach().clone() for k, v in model.policy.state_dict().items()},
            model.observation_space,  # type: ignore[arg-type]
            model.action_space,  # type: ignore[arg-type]
            model.latent_dim,
            _activation_name(model.policy.activation_fn),
            info,
            model.policy.normalizer_kwargs,
        )

    @classmethod
    def load(cls, path: str | pathlib.Path) -> FrozenPrimitive:
        """
        Load a primitive from a SACSBD model zip or from a file written by :meth:`save` (``.npz``). Neither runs code
        from the file: of a zip, only the JSON fields and the policy weights (``torch.load(weights_only=True)``) are
        read, and its pickled entries (schedules, classes, spaces) are skipped; the spaces are rebuilt from the
        readable fields SB3 writes beside them.
        """
        path = pathlib.Path(path)
        if path.suffix == ".npz":
            return cls._load_npz(path)
        data = readable_data(read_sacsbd_metadata(path))
        policy_kwargs = data.get("policy_kwargs") or {}
        if _is_true(data.get("use_sde")) or _is_true(policy_kwargs.get("use_sde")):
            raise ValueError(f"{path}: frozen primitives do not support gSDE actors (use_sde=True)")
        latent_dim = data["latent_dim"]
        if not isinstance(latent_dim, int) or isinstance(latent_dim, bool) or latent_dim < 1:
            raise ValueError(f"{path}: its latent_dim is {latent_dim!r}, not a positive integer")
        info = {"diversity_coef": data["diversity_coef"], "num_timesteps": data.get("num_timesteps"), "source": str(path)}
        if policy_kwargs.get("discriminator_obs_indices") is not None:
            info["discriminator_obs_indices"] = list(policy_kwargs["discriminator_obs_indices"])
        return cls.from_state_dict(
            read_zip_weights(path),
            box_from_fields(data.get("observation_space"), "observation_space", path),
            box_from_fields(data.get("action_space"), "action_space", path),
            latent_dim,
            _activation_from_field(policy_kwargs.get("activation_fn", "ReLU"), path),
            info,
            policy_kwargs.get("normalizer_kwargs"),
        )

    def save(self, path: str | pathlib.Path) -> None:
        """Write the actor weights, normalisation statistics, spaces and metadata to a small ``.npz`` (no pickles)."""
        norm = self.normalization
        header = {
            "format": _FORMAT,
            "latent_dim": self.latent_dim,
            "activation": self.activation,
            "n_layers": len(self.weights),
            "n_discriminator_layers": len(self.discriminator or []),
            "normalization": None if norm is None else {"obs_clip": norm.obs_clip, "normalized_clip": norm.normalized_clip},
            "metadata": self.metadata,
        }
        arrays: dict[str, np.ndarray] = {
            "obs_low": self.observation_space.low,
            "obs_high": self.observation_space.high,
            "act_low": self.action_space.low,
            "act_high": self.action_space.high,
        }
        for i, (w, b) in enumerate(self.weights):
            arrays[f"w{i}"], arrays[f"b{i}"] = w.astype(np.float32), b.astype(np.float32)
        for i, (w, b) in enumerate(self.discriminator or []):
            arrays[f"dw{i}"], arrays[f"db{i}"] = w.astype(np.float32), b.astype(np.float32)
        if norm is not None:  # the policy's float32 statistics, exactly
            arrays["norm_mean"], arrays["norm_std"] = norm.mean.astype(np.float32), norm.std.astype(np.float32)
        np.savez_compressed(path, header=np.array(json.dumps(header)), **arrays)  # type: ignore[arg-type]

    @classmethod
    def _load_npz(cls, path: pathlib.Path) -> FrozenPrimitive:
        try:
            with np.load(path, allow_pickle=False) as archive:
                header = json.loads(str(archive["header"]))
                if header.get("format") not in _READABLE_FORMATS:
                    raise ValueError(f"{path} is not an sb3-sbd primitive file (format {header.get('format')!r})")
                weights = [(archive[f"w{i}"], archive[f"b{i}"]) for i in range(header["n_layers"])]
                disc = [(archive[f"dw{i}"], archive[f"db{i}"]) for i in range(header.get("n_discriminator_layers", 0))]
                # the spaces as the model had them (the Jaco envs observe float64): a float32 cast would warn
                obs_space = spaces.Box(archive["obs_low"], archive["obs_high"], dtype=archive["obs_low"].dtype)
                act_space = spaces.Box(archive["act_low"], archive["act_high"], dtype=archive["act_low"].dtype)
                latent_dim, activation, metadata = header["latent_dim"], header["activation"], header["metadata"]
                bounds = header.get("normalization")
                normalization = (
                    None
                    if bounds is None
                    else InputNormalization(
                        archive["norm_mean"].astype(np.float64), archive["norm_std"].astype(np.float64), **bounds
                    )
                )
        except (OSError, EOFError, zipfile.BadZipFile, KeyError, TypeError, AttributeError, ValueError) as e:
            raise ValueError(f"{path} is not a readable sb3-sbd primitive file: {_npz_problem(e)}") from None
        try:
            return cls(weights, obs_space, act_space, latent_dim, activation, metadata, disc or None, normalization)
        except ValueError as e:
            raise ValueError(f"{path}: {str(e).removeprefix('Primitive: ')}") from None

    def __repr__(self) -> str:
        sizes = [w.shape[0] for w, _ in self.weights[:-1]]
        return f"FrozenPrimitive(obs={self.obs_dim}, z={self.latent_dim}, action={self.action_dim}, hidden={sizes})"


def _check_finite(layers: list[tuple[np.ndarray, np.ndarray]], network: str, source: str) -> None:
    for i, (w, b) in enumerate(layers):
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise ValueError(f"{source}layer {i} of its {network} holds NaN or infinite weights")


def _npz_problem(error: Exception) -> str:
    """What was wrong with an ``.npz``, without NumPy's advice to load pickles (this loader never does)."""
    if "pickle" in str(error):
        return "it holds pickled objects, which are never loaded"
    if isinstance(error, KeyError):
        return f"it lacks the entry {error}"
    return str(error) or type(error).__name__


def _as_float64(layers: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.asarray(w, dtype=np.float64), np.asarray(b, dtype=np.float64)) for w, b in layers]


def _mlp_layers(state_dict: dict[str, th.Tensor], body: str, head: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(W, b) of the linear layers of an ``nn.Sequential`` ``body`` (in order), then of the ``head`` layer."""
    indices = sorted({int(key.split(".")[-2]) for key in state_dict if key.startswith(f"{body}.") and key.endswith(".weight")})
    names = [f"{body}.{i}" for i in indices] + [head]
    return [(state_dict[f"{n}.weight"].cpu().numpy(), state_dict[f"{n}.bias"].cpu().numpy()) for n in names]


def _activation_name(activation_fn: type[nn.Module]) -> str:
    return activation_fn.__name__


def _activation_from_field(field: Any, path: pathlib.Path) -> str:
    """The activation's class name from the readable field SB3 writes for it (``"<class '...ReLU'>"``)."""
    name = str(field).removeprefix("<class '").removesuffix("'>").rsplit(".", 1)[-1]
    if name not in _ACTIVATIONS:
        raise ValueError(f"{path}: unsupported activation {field!r}; frozen primitives support {sorted(_ACTIVATIONS)}")
    return name


def _is_true(field: Any) -> bool:
    return field is True or field == "True"
