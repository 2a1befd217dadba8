"""Checks on saved SACSBD zips, so that a corrupt or foreign file fails with a clear message."""

from __future__ import annotations

import json
import pathlib
import zipfile
from typing import Any

#: Entries a SACSBD zip must contain.
REQUIRED_ENTRIES = ("data", "policy.pth")


def read_sacsbd_metadata(path: str | pathlib.Path) -> dict[str, Any]:
    """
    Read the JSON ``data`` entry of a saved SACSBD model, checking that the file is one.

    :param path: path of the ``.zip`` (the suffix may be left out, as with SB3's ``load``)
    :return: the raw JSON dictionary (classes and spaces still serialized)
    :raises FileNotFoundError: when there is no such file
    :raises ValueError: when the file is not a zip, lacks SB3's entries, or was not saved by SACSBD
    """
    path = pathlib.Path(path)
    if not path.exists() and path.with_suffix(".zip").exists():
        path = path.with_suffix(".zip")
    if not path.is_file():
        raise FileNotFoundError(f"No saved model at {path}")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            missing = [entry for entry in REQUIRED_ENTRIES if entry not in names]
            if missing:
                raise ValueError(f"{path} is not a Stable-Baselines3 model zip: it lacks {missing}")
            try:
                data = json.loads(archive.read("data").decode())
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                raise ValueError(f"{path} is corrupt: its 'data' entry is not valid JSON ({e})") from e
    except zipfile.BadZipFile as e:
        raise ValueError(f"{path} is not a valid zip file (corrupt or not a saved model): {e}") from e
    if "latent_dim" not in data or "diversity_coef" not in data:
        module = data.get("policy_class", {}).get("__module__", "an unknown library")
        raise ValueError(f"{path} was not saved by SACSBD (its policy comes from {module}); load it with its own class")
    return data
