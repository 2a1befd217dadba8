"""
Checkpoints that resume a training where it stopped: the model and its replay buffer, written together and
atomically, and the RL Zoo side of resuming from them (``rl_zoo3 train ... -i <checkpoint>.zip``).

A checkpoint is ``<prefix>_<steps>_steps.zip`` (SB3's model zip, which also records the checkpoint's step count,
training target, replay-buffer file and the z generator's state in its JSON),
``<prefix>_<steps>_steps.replay_buffer.npz`` (the buffer's arrays, no pickles; off-policy algorithms) and, for a
model trained on ``VecNormalize`` (the meta policies of ``hyperparams/ppo.yml``), ``<prefix>_<steps>_steps.vecnormalize.pkl``
(its running statistics, SB3's own format). Each file is written under a temporary name and renamed, the zip last: a
checkpoint exists once its zip does, and then its other files are complete. A process killed at any moment leaves
the previous checkpoint intact.
"""

from __future__ import annotations

import io
import json
import os
import pathlib
import pickle
import re
import warnings
from typing import Any, TypeVar

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

from sb3_sbd.common.checks import check_count, check_flag
from sb3_sbd.common.latent_env import LatentVecEnv
from sb3_sbd.common.save_util import CorruptFileError, check_zip_integrity, read_npz, read_zip_json

FORMAT = "sb3-sbd-checkpoint-1"
#: The model attribute that carries a checkpoint's record into the zip's JSON (removed again right after saving).
RECORD = "sb3_sbd_checkpoint"
#: The checkpoint zips of :class:`ResumableCheckpointCallback` with its default ``name_prefix``.
CHECKPOINT_GLOB = "checkpoint_*_steps.zip"
_BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
_BUFFER_SUFFIX = ".replay_buffer.npz"
_VECNORMALIZE_SUFFIX = ".vecnormalize.pkl"
#: ``<prefix>_<steps>_steps.zip``, the name of a checkpoint's zip
_CHECKPOINT_NAME = re.compile(r"(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip")

SelfAlgorithm = TypeVar("SelfAlgorithm", bound=BaseAlgorithm)


class ResumableCheckpointCallback(BaseCallback):
    """
    Every ``save_freq`` env steps, save the model and its replay buffer as one checkpoint (see the module docstring),
    at the start of the next rollout: then every counted step is in the buffer and the previous rollout's gradient
    steps are done, so a resumed run repeats nothing and skips nothing but the steps after the checkpoint. A kill
    loses at most ``save_freq`` steps plus one rollout (one episode with ``train_freq=(1, "episode")``). The
    callback also saves when training ends, and RL Zoo runs save one when Ctrl-C stops them (see
    :func:`zoo_learn`).

    In an RL Zoo yml (``hyperparams/sac_sbd.yml`` has it by default)::

        callback:
          - sb3_sbd.common.checkpoints.ResumableCheckpointCallback:
              save_freq: 10000

    and resume with ``rl_zoo3 train <same arguments> -i <run>/checkpoint_<steps>_steps.zip``. From Python, resume
    with :func:`load_checkpoint` and ``model.learn(target - model.num_timesteps, reset_num_timesteps=False)``.

    :param save_freq: env steps between checkpoints (``num_timesteps``, all envs together)
    :param save_path: folder of the checkpoints; RL Zoo sets it to the run folder when it is left None
    :param name_prefix: checkpoint files are ``<name_prefix>_<steps>_steps.zip`` and ``...steps.replay_buffer.npz``
    :param save_replay_buffer: whether to save the replay buffer (off-policy algorithms)
    :param keep_buffers: replay buffers of this many newest checkpoints are kept; older checkpoints keep their model
        zip only (a buffer is as large as the replay memory). With the default 2, a resume whose newest checkpoint
        is damaged falls back to the one before it, buffer included (:func:`load_checkpoint`)
    :param verbose: 1 prints every checkpoint
    """

    def __init__(
        self,
        save_freq: int,
        save_path: str | pathlib.Path | None = None,
        name_prefix: str = "checkpoint",
        save_replay_buffer: bool = True,
        keep_buffers: int = 2,
        verbose: int = 1,
    ) -> None:
        super().__init__(verbose)
        if not isinstance(save_freq, (int, np.integer)) or isinstance(save_freq, bool) or save_freq < 1:
            raise ValueError(f"save_freq must be a positive integer (env steps), got {save_freq!r}")
        check_count(keep_buffers, "keep_buffers", "ResumableCheckpointCallback: ")
        check_flag(save_replay_buffer, "save_replay_buffer", "ResumableCheckpointCallback: ")
        if not name_prefix or pathlib.Path(name_prefix).name != name_prefix:
            raise ValueError(f"name_prefix must be a plain file name prefix, got {name_prefix!r}")
        self.save_freq = int(save_freq)
        self.save_path = pathlib.Path(save_path) if save_path is not None else None
        self.name_prefix = name_prefix
        self.save_replay_buffer = save_replay_buffer
        self.keep_buffers = int(keep_buffers)
        self.last_checkpoint: pathlib.Path | None = None
        self._saved_at = -1
        self._next_save = 0

    def _init_callback(self) -> None:
        if self.save_path is None:
            raise ValueError("ResumableCheckpointCallback needs a save_path (RL Zoo sets it to the run folder)")
        self.save_path.mkdir(parents=True, exist_ok=True)
        for stale in self.save_path.glob(f"{self.name_prefix}_*.tmp"):  # left by a process killed while saving
            stale.unlink()
        self._saved_at = self.model.num_timesteps  # a resumed run does not save again what it was loaded from
        self._next_save = (self.model.num_timesteps // self.save_freq + 1) * self.save_freq

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps >= self._next_save:
            self.save()

    def _on_training_end(self) -> None:
        if self.model.num_timesteps > self._saved_at:
            self.save()

    def save(self) -> pathlib.Path:
        """Write a checkpoint of the model as it is now; return the path of its zip."""
        assert self.save_path is not None, "save() is called once the callback is initialised"
        steps = self.model.num_timesteps
        path = save_checkpoint(
            self.model, self.save_path / f"{self.name_prefix}_{steps}_steps.zip", save_replay_buffer=self.save_replay_buffer
        )
        self._prune_buffers()
        self.last_checkpoint, self._saved_at = path, steps
        self._next_save = (steps // self.save_freq + 1) * self.save_freq
        if self.verbose:
            print(f"Checkpoint at {steps} steps: {path}")
        return path

    def _prune_buffers(self) -> None:
        assert self.save_path is not None
        buffers = sorted(self.save_path.glob(f"{self.name_prefix}_*_steps{_BUFFER_SUFFIX}"), key=_steps_of)
        for old in buffers[: -self.keep_buffers]:
            old.unlink()


def _steps_of(buffer: pathlib.Path) -> int:
    try:
        return int(buffer.name.removesuffix(_BUFFER_SUFFIX).removesuffix("_steps").rsplit("_", 1)[-1])
    except ValueError:
        return -1


def checkpoint_steps(path: str | pathlib.Path) -> int:
    """The step count in a checkpoint's file name (``checkpoint_3000_steps.zip``: 3000; -1 for another name)."""
    try:
        return int(pathlib.Path(path).name.removesuffix(".zip").removesuffix("_steps").rsplit("_", 1)[-1])
    except ValueError:
        return -1


def latest_checkpoint(run_dir: str | pathlib.Path, name_prefix: str = "checkpoint") -> pathlib.Path | None:
    """
    The newest checkpoint zip of a run folder (the most steps, by its name), or None when it holds none.

    :param run_dir: the folder the checkpoints are in (an RL Zoo run folder)
    :param name_prefix: the callback's ``name_prefix``
    """
    found = [p for p in pathlib.Path(run_dir).glob(f"{name_prefix}_*_steps.zip") if checkpoint_steps(p) >= 0]
    return max(found, key=checkpoint_steps, default=None)


def save_checkpoint(model: BaseAlgorithm, path: str | pathlib.Path, save_replay_buffer: bool = True) -> pathlib.Path:
    """
    Write ``model``, (off-policy) its replay buffer and (on ``VecNormalize``) its normalisation statistics as a
    checkpoint: the buffer to ``<stem>.replay_buffer.npz``, the statistics to ``<stem>.vecnormalize.pkl``, then the
    model to ``path``, each under a temporary name first.

    :param model: the algorithm
    :param path: the checkpoint's zip
    :param save_replay_buffer: whether to write the replay buffer too
    :return: the zip's path
    """
    path = pathlib.Path(path)
    if path.suffix != ".zip":
        raise ValueError(f"A checkpoint is a .zip, got {path}")
    buffer = getattr(model, "replay_buffer", None) if save_replay_buffer else None
    buffer_path = path.with_name(path.stem + _BUFFER_SUFFIX)
    if buffer is not None:
        _write_atomically(buffer_path, lambda f: _save_buffer(buffer, model.num_timesteps, f))
    normalizer = model.get_vec_normalize_env()
    normalizer_path = path.with_name(path.stem + _VECNORMALIZE_SUFFIX)
    if normalizer is not None:
        _write_atomically(normalizer_path, lambda f: pickle.dump(normalizer, f))  # VecNormalize pickles without its env
    latent_env = _latent_env(model)
    record = {
        "format": FORMAT,
        "num_timesteps": model.num_timesteps,
        "target": model._total_timesteps,
        "buffer": buffer_path.name if buffer is not None else None,
        "vecnormalize": normalizer_path.name if normalizer is not None else None,
        "latent_rng": latent_env.get_rng_state() if latent_env is not None else None,
    }
    setattr(model, RECORD, record)
    try:
        _write_atomically(path, lambda f: model.save(f))
    finally:
        delattr(model, RECORD)
    return path


def _write_atomically(path: pathlib.Path, write: Any) -> None:
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def _save_buffer(buffer: ReplayBuffer, num_timesteps: int, f: io.BufferedWriter) -> None:
    if not isinstance(buffer, ReplayBuffer) or not isinstance(buffer.observations, np.ndarray):
        raise TypeError(f"Checkpoints save a ReplayBuffer of array observations, got {type(buffer).__name__}")
    rows = buffer.buffer_size if buffer.full else buffer.pos
    header = {
        "format": FORMAT,
        "class": type(buffer).__name__,
        "num_timesteps": int(num_timesteps),
        "pos": int(buffer.pos),
        "full": bool(buffer.full),
        "buffer_size": int(buffer.buffer_size),
        "n_envs": int(buffer.n_envs),
        "counters": _counters(buffer),
    }
    arrays = {name: getattr(buffer, name)[:rows] for name in _BUFFER_FIELDS if getattr(buffer, name, None) is not None}
    np.savez(f, header=np.array(json.dumps(header)), **arrays)  # type: ignore[arg-type]


def read_checkpoint_record(path: str | pathlib.Path) -> dict[str, Any] | None:
    """
    The checkpoint record of a model zip (read from its JSON, nothing unpickled), or None for a zip that is not a
    checkpoint of :class:`ResumableCheckpointCallback`.

    :raises ValueError: when the zip is corrupt or its record is malformed
    """
    record = read_zip_json(path).get(RECORD)
    if record is None:
        return None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ValueError(f"{path}: its checkpoint record is not one this version of sb3-sbd reads ({FORMAT})")
    for key, what in (("buffer", "replay buffer"), ("vecnormalize", "normalisation statistics")):
        name = record.get(key)
        if name is not None and (not isinstance(name, str) or pathlib.Path(name).name != name):
            raise ValueError(f"{path}: its checkpoint names the {what} {name!r}, not a file beside it")
    if not isinstance(record.get("num_timesteps"), int):
        raise ValueError(f"{path}: its checkpoint record has no step count")
    return record


def load_checkpoint(
    algo_class: type[SelfAlgorithm],
    path: str | pathlib.Path,
    env: Any = None,
    load_replay_buffer: bool = True,
    fall_back: bool = True,
    **kwargs: Any,
) -> SelfAlgorithm:
    """
    Load a checkpoint of :class:`ResumableCheckpointCallback` to resume training: the model (SB3's ``load``, which
    unpickles parts of the zip: for files you trust only), the replay buffer the checkpoint names (never another
    file) and, for a SACSBD model, the state of its z generator, so that the resumed run draws on where the
    checkpoint stopped. Continue with ``model.learn(target - model.num_timesteps, reset_num_timesteps=False)``: the
    step count carries on, so ``learning_starts`` does not apply again.

    Every file of the checkpoint is checked first (a truncated zip, an entry that fails its CRC-32 checksum): with
    ``fall_back``, a damaged checkpoint is replaced by the newest older checkpoint of the same name prefix in its
    folder that loads, with a warning that names both.

    :param algo_class: the algorithm class (e.g. ``SACSBD``)
    :param path: the checkpoint's zip
    :param env: the training env (needed to train on)
    :param load_replay_buffer: whether to load the checkpoint's replay buffer
    :param fall_back: resume from an older checkpoint when this one is damaged
    :param kwargs: passed on to ``algo_class.load``
    :raises CorruptFileError: when the checkpoint is damaged and no older one loads (the message names each tried)
    :raises ValueError: when the zip is not a checkpoint, or its buffer does not belong to it
    :raises FileNotFoundError: when the checkpoint's buffer was removed (by ``keep_buffers``)
    """
    path = pathlib.Path(path)
    try:
        return _load_checkpoint(algo_class, path, env, load_replay_buffer, **kwargs)
    except CorruptFileError as error:
        if not fall_back:
            raise
        damage = str(error)
    tried = []
    for older in older_checkpoints(path):
        try:
            model = _load_checkpoint(algo_class, older, env, load_replay_buffer, **kwargs)
        except (CorruptFileError, FileNotFoundError) as error:
            tried.append(f"{older.name}: {error}")
            continue
        warnings.warn(
            f"Checkpoint {path.name} is damaged ({damage}); resuming from {older.name}, the newest older checkpoint "
            f"that loads ({model.num_timesteps} steps)",
            stacklevel=2,
        )
        return model
    others = "; ".join(tried) if tried else f"there is no older checkpoint of its prefix in {path.parent}"
    raise CorruptFileError(f"Checkpoint {path.name} is damaged ({damage}), and no older one replaces it: {others}")


def older_checkpoints(path: str | pathlib.Path) -> list[pathlib.Path]:
    """The checkpoints of the same folder and name prefix as ``path`` (``<prefix>_<steps>_steps.zip``) with fewer
    steps, newest first; none for a zip not named as a checkpoint."""
    path = pathlib.Path(path)
    match = _CHECKPOINT_NAME.fullmatch(path.name)
    if match is None:
        return []
    found = []
    for other in path.parent.glob(f"{match['prefix']}_*_steps.zip"):
        other_match = _CHECKPOINT_NAME.fullmatch(other.name)
        if other_match and other_match["prefix"] == match["prefix"] and int(other_match["steps"]) < int(match["steps"]):
            found.append((int(other_match["steps"]), other))
    return [other for _, other in sorted(found, reverse=True)]


def is_checkpoint(path: str | pathlib.Path) -> bool:
    """Whether ``path`` is a checkpoint of :class:`ResumableCheckpointCallback`; a damaged zip is one when it is
    named as one (``<prefix>_<steps>_steps.zip``), so that resuming from it can fall back."""
    try:
        return read_checkpoint_record(path) is not None
    except CorruptFileError:
        return _CHECKPOINT_NAME.fullmatch(pathlib.Path(path).name) is not None


def _load_checkpoint(
    algo_class: type[SelfAlgorithm], path: pathlib.Path, env: Any, load_replay_buffer: bool, **kwargs: Any
) -> SelfAlgorithm:
    check_zip_integrity(path)  # before SB3's load, which reads a damaged entry as "not a zip-file"
    record = read_checkpoint_record(path)
    if record is None:
        raise ValueError(f"{path} is not a checkpoint of ResumableCheckpointCallback (its JSON has no {RECORD!r})")
    buffer_path = path.with_name(record["buffer"]) if record["buffer"] else None
    if load_replay_buffer and buffer_path is not None and not buffer_path.is_file():
        raise FileNotFoundError(
            f"The replay buffer of checkpoint {path.name} is missing: {buffer_path} (only the newest keep_buffers "
            "checkpoints keep theirs); resume from a newer checkpoint, or without its buffer (load_replay_buffer=False)"
        )
    model = algo_class.load(path, env=env, **kwargs)
    model.__dict__.pop(RECORD, None)
    if model.num_timesteps != record["num_timesteps"]:
        raise ValueError(f"{path}: the model is at {model.num_timesteps} steps, its record says {record['num_timesteps']}")
    if load_replay_buffer and buffer_path is not None:
        load_replay_buffer_file(model, buffer_path, record["num_timesteps"])
    if record.get("vecnormalize"):
        load_normalization_file(model, path.with_name(record["vecnormalize"]))
    latent_env = _latent_env(model)
    if latent_env is not None and record.get("latent_rng") is not None:
        latent_env.set_rng_state(record["latent_rng"])
    return model


def load_replay_buffer_file(model: BaseAlgorithm, path: str | pathlib.Path, num_timesteps: int | None = None) -> None:
    """
    Fill ``model.replay_buffer`` from a checkpoint's ``.replay_buffer.npz`` (read without pickles).

    :param model: an off-policy model whose buffer has the checkpoint's size and shapes
    :param path: the buffer file
    :param num_timesteps: the step count the buffer must have been saved at (None: not checked)
    :raises ValueError: when the file is not such a buffer or does not fit the model's
    """
    path = pathlib.Path(path)
    buffer = getattr(model, "replay_buffer", None)
    if not isinstance(model, OffPolicyAlgorithm) or buffer is None:
        raise ValueError(f"{type(model).__name__} has no replay buffer to load {path} into")
    content = read_npz(path, "replay buffer of a checkpoint", max_entries=None)  # names a truncated or damaged file
    try:
        header = json.loads(str(content["header"]))
    except (KeyError, json.JSONDecodeError) as e:
        raise ValueError(f"{path} is not a readable replay buffer of a checkpoint ({type(e).__name__})") from None
    arrays = {name: content[name] for name in _BUFFER_FIELDS if name in content}
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ValueError(f"{path} is not a replay buffer of an sb3-sbd checkpoint")
    if num_timesteps is not None and header.get("num_timesteps") != num_timesteps:
        raise ValueError(
            f"{path} was saved at {header.get('num_timesteps')} steps, not at the checkpoint's {num_timesteps}: "
            "it belongs to another checkpoint"
        )
    if (header.get("buffer_size"), header.get("n_envs")) != (buffer.buffer_size, buffer.n_envs):
        raise ValueError(
            f"{path} holds a buffer of size {header.get('buffer_size')} for {header.get('n_envs')} envs; the model's "
            f"is {buffer.buffer_size} for {buffer.n_envs} (resume with the same buffer_size and n_envs)"
        )
    rows = buffer.buffer_size if header["full"] else header["pos"]
    for name in _BUFFER_FIELDS:
        target = getattr(buffer, name, None)
        if target is None:
            continue
        if name not in arrays or arrays[name].shape != (rows, *target.shape[1:]):
            shape = arrays[name].shape if name in arrays else None
            raise ValueError(f"{path}: its {name} have shape {shape}, the model's buffer needs {(rows, *target.shape[1:])}")
        target[:rows] = arrays[name]
    buffer.pos, buffer.full = int(header["pos"]), bool(header["full"])
    for name, value in (header.get("counters") or {}).items():
        if name in _counters(buffer):
            setattr(buffer, name, int(value))


def load_normalization_file(model: BaseAlgorithm, path: str | pathlib.Path) -> None:
    """
    Put the running statistics of a checkpoint's ``.vecnormalize.pkl`` (unpickled: a file you trust) into the
    ``VecNormalize`` of the model's env, so that a resumed run normalises as the checkpointed one did.

    :raises FileNotFoundError: when the file was removed
    :raises ValueError: when the model's env has no ``VecNormalize``, or the statistics do not fit it
    """
    path = pathlib.Path(path)
    target = model.get_vec_normalize_env()
    if target is None:
        raise ValueError(
            f"{path.name} holds VecNormalize statistics but the env of the resumed model has no VecNormalize: resume "
            "with the normalisation the run trained with"
        )
    if not path.is_file():
        raise FileNotFoundError(f"The normalisation statistics of the checkpoint are missing: {path}")
    try:
        with open(path, "rb") as f:
            saved = pickle.load(f)
    except Exception as e:  # a truncated or damaged file
        raise CorruptFileError(f"{path} is not readable VecNormalize statistics, truncated or damaged ({e!r})") from None
    if not isinstance(saved, VecNormalize):
        raise ValueError(f"{path} holds a {type(saved).__name__}, not VecNormalize statistics")
    if _statistics_shapes(saved.obs_rms) != _statistics_shapes(target.obs_rms):
        raise ValueError(
            f"{path}: statistics of observations of shape {_statistics_shapes(saved.obs_rms)}, the env's are "
            f"{_statistics_shapes(target.obs_rms)}"
        )
    target.obs_rms, target.ret_rms = saved.obs_rms, saved.ret_rms


def _statistics_shapes(statistics: Any) -> Any:
    """The shape of running statistics (a dict of shapes for a Dict observation space)."""
    if isinstance(statistics, dict):
        return {key: np.shape(value.mean) for key, value in statistics.items()}
    return np.shape(statistics.mean)


def _counters(buffer: ReplayBuffer) -> dict[str, int]:
    """
    The buffer's integer state besides its arrays, ``pos`` and its sizes (a subclass's count of rows it has still to
    process, say), so that a resumed buffer carries on exactly.
    """
    fixed = {"pos", "buffer_size", "n_envs", "action_dim", "obs_shape"}
    names = {name for klass in type(buffer).__mro__ for name in vars(klass) if not name.startswith("_")} | set(vars(buffer))
    return {
        name: int(value)
        for name in sorted(names - fixed)
        if isinstance(value := getattr(buffer, name, None), (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    }


def _latent_env(model: BaseAlgorithm) -> LatentVecEnv | None:
    """The model's LatentVecEnv (a SACSBD training env), or None."""
    env = model.env
    while isinstance(env, VecEnvWrapper):
        if isinstance(env, LatentVecEnv):
            return env
        env = env.venv
    return None


# ---------------------------------------------------------------- RL Zoo


class _LearnOn:
    """A model whose ``learn(n)`` trains on from its step count for ``remaining`` steps (RL Zoo calls ``learn(n)``)."""

    def __init__(self, model: BaseAlgorithm, remaining: int) -> None:
        self._model = model
        self._remaining = remaining

    def learn(self, total_timesteps: int, **kwargs: Any) -> BaseAlgorithm:
        return self._model.learn(self._remaining, reset_num_timesteps=False, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)


def zoo_load_pretrained(manager: Any, hyperparams: dict[str, Any], env: Any) -> BaseAlgorithm:
    """
    ``ExperimentManager._load_pretrained_agent`` for sb3-sbd's algorithms and for every checkpoint of
    :class:`ResumableCheckpointCallback`: a checkpoint comes back with its own replay buffer and z generator (see
    :func:`load_checkpoint`); RL Zoo's ``replay_buffer.pkl`` beside the file is never loaded, since nothing says
    which model it belongs to. The run then trains on to its target (:func:`zoo_learn`).
    """
    from rl_zoo3.utils import ALGOS

    print("Loading pretrained agent")
    hyperparams = {k: v for k, v in hyperparams.items() if k not in ("policy", "policy_kwargs")}  # fixed by the file
    kwargs = dict(
        env=env,
        seed=manager.seed,
        tensorboard_log=manager.tensorboard_log,
        verbose=manager.verbose,
        device=manager.device,
        **hyperparams,
    )
    path = pathlib.Path(manager.trained_agent)
    algo_class = ALGOS[manager.algo]
    if is_checkpoint(path):
        model = load_checkpoint(algo_class, path, **kwargs)  # a damaged checkpoint falls back to an older one
    else:
        model = algo_class.load(path, **kwargs)
        stray = path.parent / "replay_buffer.pkl"
        if stray.exists():
            print(
                f"Not loading {stray}: nothing ties it to {path.name}. Resume from a checkpoint of "
                "sb3_sbd.common.checkpoints.ResumableCheckpointCallback to resume with its replay buffer."
            )
    manager._sb3_sbd_resumed = True
    return model


def zoo_learn(original_learn: Any, manager: Any, model: BaseAlgorithm) -> None:
    """
    ``ExperimentManager.learn`` for sb3-sbd: a resumed run (:func:`zoo_load_pretrained`) trains on from its step
    count to the run's target (``-n``, or the yml's ``n_timesteps``) instead of starting its count again, and a run
    stopped by Ctrl-C (which RL Zoo catches, then saves the model as if finished) gets a last checkpoint from its
    :class:`ResumableCheckpointCallback` and a message saying how far it got.
    """
    if getattr(manager, "_sb3_sbd_resumed", False):
        target = int(manager.n_timesteps)
        remaining = max(0, target - model.num_timesteps)
        print(
            f"Resuming {manager.trained_agent} at step {model.num_timesteps}: -n (or the yml's n_timesteps) is the "
            f"run's total, so {remaining} steps are left to the target of {target}"
            + ("" if remaining else "; pass a larger -n to train on")
            + f". The resumed run writes to {manager.save_path} (RL Zoo gives every run a new folder)"
        )
        original_learn(manager, _LearnOn(model, remaining))
    else:
        original_learn(manager, model)
    if model.num_timesteps >= model._total_timesteps:
        return
    checkpoints = [cb for cb in manager.callbacks if isinstance(cb, ResumableCheckpointCallback) and cb.model is model]
    saved = [cb.save() if cb._saved_at < model.num_timesteps else cb.last_checkpoint for cb in checkpoints]
    where = f"; resume with -i {saved[0]}" if saved and saved[0] is not None else ""
    print(f"Training stopped at {model.num_timesteps} of {model._total_timesteps} steps: the saved model is unfinished{where}")


def zoo_set_checkpoint_paths(manager: Any) -> None:
    """Give the run's :class:`ResumableCheckpointCallback` s without a ``save_path`` the run folder."""
    for callback in manager.callbacks:
        if isinstance(callback, ResumableCheckpointCallback) and callback.save_path is None:
            callback.save_path = pathlib.Path(manager.save_path)
