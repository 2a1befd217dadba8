"""The trained primitives shipped with the package, loaded by name: ``sb3_sbd.load_primitive("jaco/pick-right")``."""

from __future__ import annotations

import difflib
import hashlib
import pathlib
from typing import Any

from sb3_sbd.common.save_util import read_json_manifest
from sb3_sbd.composition.frozen import FrozenPrimitive

#: Folder of the shipped primitive files and their manifest.
PRIMITIVES_DIR = pathlib.Path(__file__).parents[1] / "assets" / "primitives"
MANIFEST = PRIMITIVES_DIR / "manifest.json"


def file_sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_manifest(path: pathlib.Path | None = None, missing_ok: bool = False) -> dict[str, dict[str, Any]]:
    """
    The manifest: primitive name -> env id, agent, diversity coefficient, steps, seed, success rate, versions, file.

    :param path: the manifest (default: the package's)
    :param missing_ok: return an empty manifest when the file does not exist (``ship`` starting a new folder)
    :raises FileNotFoundError: when the manifest is missing (the package's: the installation is incomplete)
    :raises ValueError: when it is not a JSON object of entries
    """
    return read_json_manifest(path or MANIFEST, "primitive", "primitives", missing_ok)


def shipped_primitives() -> list[str]:
    """
    Names of the shipped primitives: ``jaco/<skill>-<arm>`` or ``jaco/<skill>`` and ``ant/<direction>``, each with a
    ``-div0`` twin trained without the diversity bonus (the Modular baseline's). Each is trained for one agent (its
    manifest's ``agent``). The right-arm ``jaco/pick-right`` and ``jaco/place-towards-arm`` (and twins) serve the left
    arm too, under the same names: give them to ``HierarchicalSkillEnv(..., allow_other_agents=True)``, as the
    Bar-Moving entries of ``hyperparams/ppo.yml`` do (``examples/compose.py --allow-other-agents``); their manifest's
    ``also_evaluated`` holds their success on ``arm="left"``. The Ant primitives serve either ant.
    """
    return sorted(read_manifest())


def served_agents(name: str) -> dict[str, float]:
    """
    The agents a shipped primitive was evaluated for and its held-out success on each: its own agent, then every arm
    of its manifest's ``also_evaluated`` (``{"right": 0.85, "left": 0.85}`` for ``jaco/pick-right``). An agent
    other than its own needs ``allow_other_agents=True``; a success of 0 means it does not serve that agent.
    """
    entry = read_manifest()[name]
    served = {str(entry.get("agent")): float(entry.get("success_rate", 0.0))}
    for other in entry.get("also_evaluated") or []:
        arm = (other.get("env_kwargs") or {}).get("arm")
        if arm is not None:
            served.setdefault(str(arm), float(other.get("success_rate", 0.0)))
    return served


def close_primitive_names(name: str, n: int = 4) -> list[str]:
    """The shipped names closest to ``name`` (a typo's likely meaning), closest first."""
    names = shipped_primitives()
    close = difflib.get_close_matches(name, names, n=n, cutoff=0.6)
    prefixed = [other for other in names if other.startswith(name) and other not in close]
    return (close + prefixed)[:n]


def primitive_path(name: str) -> pathlib.Path:
    """Path of a shipped primitive's ``.npz``, checked against its manifest entry (file present, checksum equal)."""
    return _checked(name)[0]


def _checked(name: str) -> tuple[pathlib.Path, dict[str, Any]]:
    manifest = read_manifest()
    if name not in manifest:
        close = close_primitive_names(name) if manifest else []
        hint = f"did you mean {', '.join(close)}? " if close else ""
        raise KeyError(f"No shipped primitive {name!r}; {hint}shipped: {sorted(manifest) or 'none'}")
    entry = manifest[name]
    return checked_file(PRIMITIVES_DIR, entry, name, f"Shipped primitive {name!r}"), entry


def checked_file(folder: pathlib.Path, entry: dict[str, Any], key: str, label: str) -> pathlib.Path:
    """
    The file a manifest entry names (shipped primitives, meta policies), checked: inside ``folder``, present, and
    with the entry's checksum.

    :param folder: the folder of the shipped files the manifest describes
    :param entry: the manifest entry (its ``file`` and ``sha256``)
    :param key: the entry's key in the manifest, for the messages
    :param label: how a message names the shipped thing (``"Shipped primitive 'jaco/pick-right'"``)
    :raises ValueError: for an entry without file or checksum, a file outside ``folder`` or a checksum that differs
    :raises FileNotFoundError: when the file is missing
    """
    if not isinstance(entry.get("file"), str) or not isinstance(entry.get("sha256"), str):
        raise ValueError(f"The manifest entry of {key!r} lacks its file or sha256")
    root = folder.resolve()
    path = (root / entry["file"]).resolve()
    if not path.is_relative_to(root):
        raise ValueError(f"The manifest entry of {key!r} names {entry['file']!r}, which is outside {root}")
    if not path.is_file():
        raise FileNotFoundError(f"{label} is listed in the manifest but {path} is missing")
    if file_sha256(path) != entry["sha256"]:
        raise ValueError(f"{path} does not match its manifest entry (checksum differs): the file is corrupt or stale")
    return path


def load_primitive(name: str) -> FrozenPrimitive:
    """
    Load a shipped primitive by name, e.g. ``"jaco/pick-right"`` (SBD) or ``"jaco/pick-right-div0"`` (diversity 0,
    the Modular baseline's). Its manifest entry is in ``primitive.metadata["manifest"]``.
    """
    path, entry = _checked(name)
    primitive = FrozenPrimitive.load(path)
    primitive.metadata["manifest"] = entry
    if entry.get("agent") is not None:
        primitive.metadata.setdefault("agent", entry["agent"])
    return primitive
