"""
The trained meta policies shipped with the package, one per task and modular method, loaded by name::

    meta = sb3_sbd.load_shipped_meta_policy("JacoBarMoving-v0", "modular-sbd")

Files are ``sb3_sbd/assets/meta/<task slug>/<method>.npz`` (``jaco-bar-moving/modular-sbd.npz``, weights only, see
:mod:`sb3_sbd.composition.frozen_meta`), listed in ``sb3_sbd/assets/meta/manifest.json`` with their checksum, the run they
come from and the evaluation they were shipped with (``python -m sb3_sbd ship_meta``, :mod:`sb3_sbd.experiments.ship_meta`).
"""

from __future__ import annotations

import pathlib
import re
from typing import Any

from sb3_sbd.common.save_util import read_json_manifest
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy
from sb3_sbd.composition.shipped import checked_file
from sb3_sbd.experiments.registry import METHODS, check_task, get_method

#: Folder of the shipped meta policy files and their manifest.
META_DIR = pathlib.Path(__file__).parents[1] / "assets" / "meta"
MANIFEST_NAME = "manifest.json"
#: The methods that train a meta policy over frozen primitives (PPO through RL Zoo).
MODULAR_METHODS = tuple(name for name, spec in METHODS.items() if spec.algo == "ppo")


def task_slug(task: str) -> str:
    """The folder of a task's meta policies: ``"JacoBarMoving-v0"`` -> ``"jaco-bar-moving"`` (the paper's tasks only)."""
    name = check_task(task).rsplit("-v", 1)[0]
    return re.sub(r"(?<!^)(?=[A-Z])", "-", name).lower()


def meta_key(task: str, method: str) -> str:
    """The manifest key of a task and method, also its file without ``.npz``: ``"jaco-bar-moving/modular-sbd"``."""
    get_method(method)
    if method not in MODULAR_METHODS:
        modular = ", ".join(MODULAR_METHODS)
        raise ValueError(f"{method!r} trains no meta policy over primitives; the methods that do: {modular}")
    return f"{task_slug(task)}/{method}"


def read_meta_manifest(path: pathlib.Path | None = None, missing_ok: bool = False) -> dict[str, dict[str, Any]]:
    """
    The manifest: ``"<task slug>/<method>"`` -> file, sha256, task, method, the run's seed and steps, the
    primitives by agent, and the shipped evaluation.

    :param path: the manifest (default: the package's)
    :param missing_ok: return an empty manifest when the file does not exist (``ship_meta`` starting a new folder)
    :raises FileNotFoundError: when the manifest is missing (the package's: the installation is incomplete)
    :raises ValueError: when it is not a JSON object of entries
    """
    return read_json_manifest(path or META_DIR / MANIFEST_NAME, "meta policy", "meta policies", missing_ok)


def shipped_meta_policies() -> list[tuple[str, str]]:
    """The (task, method) pairs that have a shipped meta policy."""
    return sorted((entry["task"], entry["method"]) for entry in read_meta_manifest().values())


def shipped_meta_entry(task: str, method: str) -> dict[str, Any]:
    """
    The manifest entry of a task and method.

    :raises ValueError: for a task or method that is not one of the paper's modular ones
    :raises KeyError: for a pair that has no shipped meta policy (the message lists those that do)
    """
    key = meta_key(task, method)
    manifest = read_meta_manifest()
    if key not in manifest:
        shipped = ", ".join(f"{entry['task']} {entry['method']}" for entry in manifest.values()) or "none"
        raise KeyError(f"No meta policy of {get_method(method).label} on {task} is shipped; shipped: {shipped}")
    return manifest[key]


def meta_policy_path(task: str, method: str) -> pathlib.Path:
    """Path of a shipped meta policy's ``.npz``, checked against its manifest entry (file present, checksum equal)."""
    key, entry = meta_key(task, method), shipped_meta_entry(task, method)
    return checked_file(META_DIR, entry, key, f"The meta policy {key!r}")


def load_shipped_meta_policy(task: str, method: str) -> FrozenMetaPolicy:
    """
    The shipped meta policy of a task and method, e.g. ``("JacoBarMoving-v0", "modular-sbd")``; its manifest entry
    is in ``policy.metadata["manifest"]``. It acts on :func:`sb3_sbd.make_composed_env`'s env.
    """
    path = meta_policy_path(task, method)
    policy = FrozenMetaPolicy.load(path)
    policy.metadata["manifest"] = shipped_meta_entry(task, method)
    return policy
