"""The frozen primitive: a trained SACSBD actor, deterministic, in plain NumPy, for composition."""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from gymnasium import spaces
from torch import nn

from sb3_sbd.common.checks import MAX_LATENT_DIM, check_array, check_count, check_real, is_integer
from sb3_sbd.common.latent_space import append_latent
from sb3_sbd.common.normalizer import NORMALIZED_CLIP, OBS_CLIP
from sb3_sbd.common.numpy_mlp import ACTIVATIONS, mlp_forward
from sb3_sbd.common.save_util import (
    box_from_fields,
    read_npz_with_header,
    read_sacsbd_metadata,
    read_zip_weights,
    readable_data,
)
from sb3_sbd.sac_sbd.discriminator import gaussian_log_prob, gaussian_parameters

if TYPE_CHECKING:
    from sb3_sbd.sac_sbd.sac_sbd import SACSBD

_FORMAT = "sb3-sbd-primitive-2"  # 2: input normalisation; 1 (read too): none
_READABLE_FORMATS = ("sb3-sbd-primitive-1", _FORMAT)
#: The most layers a frozen network may have (the package's have 3)
MAX_LAYERS = 64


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

    def __post_init__(self) -> None:
        """Refuse statistics that would give NaN or wrong actions: NaN or infinite, a std <= 0, a clip <= 0."""
        mean = check_array(self.mean, "norm_mean (the normalisation's mean)", ndim=1)
        std = check_array(self.std, "norm_std (the normalisation's standard deviation)", shape=mean.shape, positive=True)
        for name in ("obs_clip", "normalized_clip"):  # inf: no clip
            object.__setattr__(self, name, check_real(getattr(self, name), f"the normalisation's {name}", minimum=0.0,
                                                      strict=True, allow_inf=True))  # fmt: skip
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "std", std)

    def __call__(self, x: np.ndarray, features: slice = slice(None)) -> np.ndarray:
        """Normalise ``x``, whose last axis holds the ``features`` of the statistics."""
        # np.minimum / np.maximum give np.clip's values (NaN included) without its Python wrapper, which cost more than
        # the arithmetic on one observation (the primitive normalises at every env step of composition)
        clipped = np.minimum(np.maximum(x, -self.obs_clip), self.obs_clip)
        normalized = (clipped - self.mean[features]) / self.std[features]
        return np.minimum(np.maximum(normalized, -self.normalized_clip, out=normalized), self.normalized_clip, out=normalized)


class FrozenPrimitive:
    """
    The deterministic actor of a trained SACSBD primitive, evaluated with NumPy: ``act(obs, z)`` returns the
    tanh-squashed mean action, scaled to the action space, without gradients, SB3 preprocessing or torch calls,
    because composition calls it every env step for every agent. Critics and optimizers are left behind (a frozen primitive is
    actor weights and normalisation statistics); the discriminator's weights may travel along for analysis
    (:meth:`discriminator_log_prob`). A primitive trained with input normalisation carries its statistics
    (``normalization``) and normalises its inputs as the trained policy did. A primitive trained without z
    (``latent_dim`` 0, the reference's Modular primitives) acts on the observation alone: ``act(obs)``.

    :param weights: ``[(W, b), ...]`` of the hidden layers then the mean layer, ``W`` of shape (out, in)
    :param observation_space: the environment observation space the primitive was trained on (without z)
    :param action_space: its action space
    :param latent_dim: size of the behavior embedding z (0: none, and no discriminator)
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
        source = f"{metadata['source']}: " if metadata and metadata.get("source") else "Primitive: "
        if activation not in ACTIVATIONS:
            supported = sorted(ACTIVATIONS)
            raise ValueError(f"{source}unsupported activation {activation!r}: frozen primitives support {supported}")
        for name, space in (("observation", observation_space), ("action", action_space)):
            if not isinstance(space, spaces.Box) or len(space.shape) != 1:
                raise ValueError(f"{source}its {name} space must be a flat Box, got {space}")
        if not (np.isfinite(action_space.low).all() and np.isfinite(action_space.high).all()):
            raise ValueError(
                f"{source}its action space bounds must be finite (the actor's tanh output is scaled to "
                f"them), got {action_space}"
            )
        check_count(latent_dim, "latent_dim", source, minimum=0, maximum=MAX_LATENT_DIM)
        obs_dim, act_dim = observation_space.shape[0], action_space.shape[0]
        self.weights = _checked_layers(weights, "actor", source)
        if latent_dim == 0 and discriminator:
            raise ValueError(f"{source}a primitive of latent_dim 0 has no z, so no discriminator; got discriminator weights")
        self.discriminator = _checked_layers(discriminator, "discriminator", source) if discriminator else None
        in_dim = self.weights[0][0].shape[1]
        if in_dim != obs_dim + latent_dim or self.weights[-1][0].shape[0] != act_dim:
            raise ValueError(
                f"{source}actor weights map {in_dim} -> {self.weights[-1][0].shape[0]}, but the spaces ask for "
                f"obs {obs_dim} + z {latent_dim} -> action {act_dim}"
            )
        indices = (metadata or {}).get("discriminator_obs_indices")
        if indices is not None and (
            not isinstance(indices, (list, tuple))
            or not indices
            or not all(is_integer(i) and 0 <= i < obs_dim for i in indices)
            or len(set(indices)) != len(indices)
        ):
            raise ValueError(f"{source}discriminator_obs_indices must be distinct indices in [0, {obs_dim}), got {indices!r}")
        if self.discriminator is not None:
            expected_in = len(indices) if indices is not None else obs_dim
            disc_in, disc_out = self.discriminator[0][0].shape[1], self.discriminator[-1][0].shape[0]
            if (disc_in, disc_out) != (expected_in, 2 * latent_dim):
                raise ValueError(
                    f"{source}discriminator weights map {disc_in} -> {disc_out}, but it reads {expected_in} features "
                    f"and gives the mean and log-std of z ({2 * latent_dim})"
                )
        if normalization is not None and np.shape(normalization.mean) != (in_dim,):
            raise ValueError(
                f"{source}normalisation statistics of shape {np.shape(normalization.mean)} for an input of {in_dim}"
            )
        self.observation_space = observation_space
        self.action_space = action_space
        self.latent_dim = int(latent_dim)
        self.activation = activation
        self._act_fn = ACTIVATIONS[activation]
        self.metadata = dict(metadata or {})
        self._low = action_space.low.astype(np.float64)
        self._half_range = 0.5 * (action_space.high - action_space.low).astype(np.float64)
        self.normalization = normalization

    @property
    def obs_dim(self) -> int:
        return int(self.observation_space.shape[0])

    @property
    def action_dim(self) -> int:
        return int(self.action_space.shape[0])

    def act(self, obs: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """
        Deterministic action for observation(s) and behavior embedding(s).

        :param obs: shape (obs_dim,) or (n, obs_dim), the environment observation without z
        :param z: shape (latent_dim,) or (n, latent_dim); None (or an empty z) for a primitive of latent_dim 0
        :return: action(s) in the action space's bounds, shape (action_dim,) or (n, action_dim)
        :raises ValueError: for shapes that do not fit, a missing z, or a non-empty z given to a primitive without z
        """
        if z is None:
            if self.latent_dim != 0:
                raise ValueError(f"act() needs z: this primitive takes a behavior embedding of size {self.latent_dim}")
            z = np.zeros((*np.shape(obs)[:-1], 0))
        obs_shape, z_shape = np.shape(obs), np.shape(z)
        if self.latent_dim == 0 and np.size(z) != 0:
            raise ValueError(
                f"act() got z of shape {z_shape}, but this primitive has latent_dim 0: it was trained without z "
                "(the Modular baseline's); call act(obs)"
            )
        if (
            obs_shape[-1:] != (self.obs_dim,)
            or z_shape[-1:] != (self.latent_dim,)
            or len(obs_shape) != len(z_shape)
            or len(obs_shape) not in (1, 2)
            or obs_shape[:-1] != z_shape[:-1]
        ):
            raise ValueError(
                f"act() got obs of shape {obs_shape} and z of shape {z_shape}; expected ({self.obs_dim},) and "
                f"({self.latent_dim},), or (n, {self.obs_dim}) and (n, {self.latent_dim})"
            )
        x = append_latent(obs, z, np.float64) if self.latent_dim else np.asarray(obs, dtype=np.float64)
        if self.normalization is not None:
            x = self.normalization(x)
        squashed = np.tanh(mlp_forward(x, self.weights, self._act_fn))
        return (self._low + (squashed + 1.0) * self._half_range).astype(np.float32)

    def discriminator_log_prob(self, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
        """log q_phi(z | s) of the shipped discriminator, summed over z (its layers in NumPy, then the policy's density)."""
        if self.latent_dim == 0:
            raise ValueError("This primitive has latent_dim 0: it was trained without z, so without a discriminator")
        if self.discriminator is None:
            raise ValueError("This primitive was frozen without its discriminator")
        x = np.asarray(obs, dtype=np.float64)
        if self.normalization is not None:  # the discriminator reads the normalised state; its target is the raw z
            x = self.normalization(x, slice(0, self.obs_dim))
        indices = self.metadata.get("discriminator_obs_indices")
        if indices is not None:  # the features it was trained on (SACSBDPolicy's discriminator_obs_indices)
            x = x[..., np.asarray(indices, dtype=np.int64)]
        mean, log_std = gaussian_parameters(th.from_numpy(mlp_forward(x, self.discriminator, self._act_fn)))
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
            if "obs_normalizer.std" not in state_dict:
                raise ValueError("the policy state dict has obs_normalizer.mean but no obs_normalizer.std")
            kwargs = normalizer_kwargs if isinstance(normalizer_kwargs, dict) else {}
            bounds = {k: v for k, v in kwargs.items() if k in ("obs_clip", "normalized_clip")}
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
        check_count(latent_dim, "its latent_dim", f"{path}: ", minimum=0, maximum=MAX_LATENT_DIM)
        info = {"diversity_coef": data["diversity_coef"], "num_timesteps": data.get("num_timesteps"), "source": str(path)}
        if policy_kwargs.get("discriminator_obs_indices") is not None:
            info["discriminator_obs_indices"] = policy_kwargs["discriminator_obs_indices"]
        state_dict = read_zip_weights(path)
        observation_space = box_from_fields(data.get("observation_space"), "observation_space", path)
        action_space = box_from_fields(data.get("action_space"), "action_space", path)
        activation = _activation_from_field(policy_kwargs.get("activation_fn", "ReLU"), path)
        try:
            bounds = policy_kwargs.get("normalizer_kwargs")
            return cls.from_state_dict(state_dict, observation_space, action_space, latent_dim, activation, info, bounds)
        except ValueError as e:
            message = str(e)
            raise ValueError(message if message.startswith(str(path)) else f"{path}: {message}") from None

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
        where = f"{path}: "
        arrays, header = read_npz_with_header(path, "sb3-sbd primitive file", _READABLE_FORMATS)
        n_layers = check_count(header.get("n_layers"), "its header's n_layers", where, maximum=MAX_LAYERS)
        n_disc = check_count(
            header.get("n_discriminator_layers", 0), "its header's n_discriminator_layers", where, 0, MAX_LAYERS
        )
        bounds = header.get("normalization")
        if bounds is not None and (not isinstance(bounds, dict) or not set(bounds) <= {"obs_clip", "normalized_clip"}):
            raise ValueError(f"{where}its header's normalization must hold obs_clip and normalized_clip, got {bounds!r}")
        needed = [f"{kind}{i}" for i in range(n_layers) for kind in ("w", "b")]
        needed += [f"{kind}{i}" for i in range(n_disc) for kind in ("dw", "db")]
        needed += ["obs_low", "obs_high", "act_low", "act_high"] + (["norm_mean", "norm_std"] if bounds is not None else [])
        missing = [name for name in needed if name not in arrays]
        if missing:
            raise ValueError(f"{where}it lacks the entries {missing} (its header names {n_layers} actor layers)")
        for key in ("latent_dim", "activation", "metadata"):
            if key not in header:
                raise ValueError(f"{where}its header has no {key!r}")
        if not isinstance(header["metadata"], dict):
            raise ValueError(f"{where}its header's metadata must be a JSON object, got {header['metadata']!r}")
        try:
            # the spaces as the model had them (the Jaco envs observe float64): a float32 cast would warn
            for bound in ("obs_low", "obs_high", "act_low", "act_high"):
                check_array(arrays[bound], bound, where, ndim=1, finite=False)
            spaces_ = [
                spaces.Box(arrays[f"{kind}_low"], arrays[f"{kind}_high"], dtype=arrays[f"{kind}_low"].dtype)  # type: ignore[arg-type]
                for kind in ("obs", "act")
            ]
            normalization = None if bounds is None else InputNormalization(arrays["norm_mean"], arrays["norm_std"], **bounds)
            return cls(
                [(arrays[f"w{i}"], arrays[f"b{i}"]) for i in range(n_layers)],
                spaces_[0],
                spaces_[1],
                header["latent_dim"],
                header["activation"],
                header["metadata"],
                [(arrays[f"dw{i}"], arrays[f"db{i}"]) for i in range(n_disc)] or None,
                normalization,
            )
        except (ValueError, TypeError) as e:
            message = str(e).removeprefix("Primitive: ")
            raise ValueError(message if message.startswith(str(path)) else f"{where}{message}") from None

    def __repr__(self) -> str:
        sizes = [w.shape[0] for w, _ in self.weights[:-1]]
        return f"FrozenPrimitive(obs={self.obs_dim}, z={self.latent_dim}, action={self.action_dim}, hidden={sizes})"


def _checked_layers(layers: Any, network: str, source: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """
    ``(W, b)`` of each layer as float64, checked: at least one layer, at most :data:`MAX_LAYERS`, ``W`` of shape
    (out, in) with each layer's input the previous one's output, ``b`` of shape (out,) (not a broadcast), every
    entry finite.
    """
    if not isinstance(layers, (list, tuple)) or not 1 <= len(layers) <= MAX_LAYERS:
        count = len(layers) if isinstance(layers, (list, tuple)) else type(layers).__name__
        raise ValueError(f"{source}its {network} must have 1 to {MAX_LAYERS} layers, got {count}")
    checked: list[tuple[np.ndarray, np.ndarray]] = []
    for i, layer in enumerate(layers):
        if not isinstance(layer, (list, tuple)) or len(layer) != 2:
            raise ValueError(f"{source}layer {i} of its {network} is not a (weight, bias) pair")
        try:
            w = check_array(layer[0], f"the weight of layer {i} of its {network}", ndim=2, finite=False, allow_nan=True)
            b = check_array(
                layer[1], f"the bias of layer {i} of its {network}", shape=(w.shape[0],), finite=False, allow_nan=True
            )
        except ValueError as e:
            raise ValueError(f"{source}{e}") from None
        if checked and w.shape[1] != checked[-1][0].shape[0]:
            raise ValueError(
                f"{source}layer {i} of its {network} takes {w.shape[1]} inputs, but layer {i - 1} gives "
                f"{checked[-1][0].shape[0]}"
            )
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise ValueError(f"{source}layer {i} of its {network} holds NaN or infinite weights")
        checked.append((w, b))
    return checked


def _mlp_layers(state_dict: dict[str, th.Tensor], body: str, head: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(W, b) of the linear layers of an ``nn.Sequential`` ``body`` (in order), then of the ``head`` layer."""
    indices = sorted({int(key.split(".")[-2]) for key in state_dict if key.startswith(f"{body}.") and key.endswith(".weight")})
    names = [f"{body}.{i}" for i in indices] + [head]
    missing = [f"{n}.{kind}" for n in names for kind in ("weight", "bias") if f"{n}.{kind}" not in state_dict]
    if missing:
        raise ValueError(f"the policy state dict lacks {missing}")
    return [(state_dict[f"{n}.weight"].cpu().numpy(), state_dict[f"{n}.bias"].cpu().numpy()) for n in names]


def _activation_name(activation_fn: type[nn.Module]) -> str:
    return activation_fn.__name__


def _activation_from_field(field: Any, path: pathlib.Path) -> str:
    """The activation's class name from the readable field SB3 writes for it (``"<class '...ReLU'>"``)."""
    name = str(field).removeprefix("<class '").removesuffix("'>").rsplit(".", 1)[-1]
    if name not in ACTIVATIONS:
        raise ValueError(f"{path}: unsupported activation {field!r}; frozen primitives support {sorted(ACTIVATIONS)}")
    return name


def _is_true(field: Any) -> bool:
    return field is True or field == "True"
