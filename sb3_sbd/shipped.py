"""The trained primitives shipped with the package, loaded by name: ``sb3_sbd.load_primitive("jaco/pick-right")``."""

from __future__ import annotations

import hashlib
import json
import pathlib
from typing import Any

from sb3_sbd.primitives import FrozenPrimitive

#: Folder of the shipped primitive files and their manifest.
PRIMITIVES_DIR = pathlib.Path(__file__).parent / "assets" / "primitives"
MANIFEST = PRIMITIVES_DIR / "manifest.json"


def file_sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_manifest(path: pathlib.Path | None = None) -> dict[str, dict[str, Any]]:
    """The manifest: primitive name -> env id, diversity coefficient, steps, seed, success rate, versions, file."""
    path = path or MANIFEST
    return json.loads(path.read_text()) if path.exists() else {}


def shipped_primitives() -> list[str]:
    """Names of the shipped primitives."""
    return sorted(read_manifest())


def primitive_path(name: str) -> pathlib.Path:
    """Path of a shipped primitive's ``.npz``, checked against its manifest entry (file present, checksum equal)."""
    return _checked(name)[0]


def _checked(name: str) -> tuple[pathlib.Path, dict[str, Any]]:
    manifest = read_manifest()
    if name not in manifest:
        raise KeyError(f"No shipped primitive {name!r}; shipped: {sorted(manifest) or 'none'}")
    path = PRIMITIVES_DIR / manifest[name]["file"]
    if not path.is_file():
        raise FileNotFoundError(f"Shipped primitive {name!r} is listed in the manifest but {path} is missing")
    if file_sha256(path) != manifest[name]["sha256"]:
        raise ValueError(f"{path} does not match its manifest entry (checksum differs): the file is corrupt or stale")
    return path, manifest[name]


def load_primitive(name: str) -> FrozenPrimitive:
    """
    Load a shipped primitive by name, e.g. ``"jaco/pick-right"`` (SBD) or ``"jaco/pick-right-div0"`` (diversity 0,
    the Modular baseline's). Its manifest entry is in ``primitive.metadata["manifest"]``.
    """
    path, entry = _checked(name)
    primitive = FrozenPrimitive.load(path)
    primitive.metadata["manifest"] = entry
    return primitive
