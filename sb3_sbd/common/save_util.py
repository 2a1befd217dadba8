"""
Reading saved SB3 zips without running code: checks that a corrupt or foreign file fails with a clear message, and
the readable part of a zip (its JSON without pickled entries, its weights as plain tensors) for everything that only
needs a primitive or a run's step counts.

SB3's own ``load`` unpickles the ``:serialized:`` entries of the zip's ``data`` (learning-rate schedules, spaces,
classes), which runs whatever code the file's author put there: use it for files you trust only.
"""

from __future__ import annotations

import io
import json
import pathlib
import zipfile
import zlib
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces

from sb3_sbd.common.checks import MAX_ARRAY_ENTRIES

#: Entries a SACSBD zip must contain.
REQUIRED_ENTRIES = ("data", "policy.pth")
_ZIP_MAGIC = b"PK\x03\x04"


class CorruptFileError(ValueError):
    """A file that was damaged after it was written: truncated, or an entry that fails its CRC-32 checksum."""


_BOX_TYPES = ("<class 'gymnasium.spaces.box.Box'>", "<class 'gym.spaces.box.Box'>")


def _zip_path(path: str | pathlib.Path) -> pathlib.Path:
    path = pathlib.Path(path)
    if not path.exists() and path.with_suffix(".zip").exists():
        path = path.with_suffix(".zip")
    if not path.is_file():
        raise FileNotFoundError(f"No saved model at {path}")
    return path


def open_zip(path: pathlib.Path) -> zipfile.ZipFile:
    """
    Open a zip that sb3-sbd, SB3 or NumPy wrote (they start their first entry at the file's first byte), refusing a
    truncated one: a zip cut short has lost its directory, and the last directory left in it is that of a
    ``.pth`` stored inside (torch writes those as zips too), whose entries would be read in its place.

    :raises CorruptFileError: for a truncated file
    :raises ValueError: for a file that is not a zip
    """
    with open(path, "rb") as f:
        start = f.read(4)
    if start != _ZIP_MAGIC:
        what = "an empty file" if not start else "not a zip archive (it does not start as one)"
        raise ValueError(f"{path} is {what}")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, EOFError) as e:
        raise CorruptFileError(f"{path} is a truncated zip: it starts as one but its directory is missing ({e})") from None
    infos = archive.infolist()
    if infos and min(info.header_offset for info in infos) != 0:
        archive.close()
        raise CorruptFileError(
            f"{path} is a truncated zip: its own directory is missing, and the one found belongs to an archive stored "
            f"inside it ({infos[0].filename!r} ...)"
        )
    return archive


def check_zip_integrity(path: str | pathlib.Path) -> None:
    """
    Read every entry of a zip and check it against its CRC-32 checksum (a flipped byte anywhere fails).

    :raises CorruptFileError: for a truncated zip or an entry that fails its checksum
    :raises ValueError: for a file that is not a zip
    """
    path = _zip_path(path)
    with open_zip(path) as archive:
        for info in archive.infolist():
            try:
                with archive.open(info) as entry:
                    while entry.read(1 << 20):
                        pass
            except zipfile.BadZipFile as e:  # "Bad CRC-32 for file ..."
                raise CorruptFileError(f"{path} is corrupt: its entry {info.filename!r} fails its checksum ({e})") from None
            except (EOFError, OSError, zlib.error) as e:
                raise CorruptFileError(f"{path} is corrupt: its entry {info.filename!r} cannot be read ({e})") from None


def read_npz(path: str | pathlib.Path, kind: str, max_entries: int | None = MAX_ARRAY_ENTRIES) -> dict[str, np.ndarray]:
    """
    The arrays of an ``.npz`` (``np.savez``), read without pickles and with clear messages: each array's header is
    read first, so that an object array (a pickle) or one larger than ``max_entries`` is refused before its data is
    read into memory.

    :param path: the file
    :param kind: what the file should be, for the messages (``"sb3-sbd primitive file"``)
    :param max_entries: the most entries one array may hold (None: no bound, for replay buffers)
    :raises FileNotFoundError: when there is no such file
    :raises CorruptFileError: for a truncated file or an entry that fails its checksum
    :raises ValueError: for a file that is not an ``.npz`` of plain arrays
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"No {kind} at {path}")
    try:
        archive = open_zip(path)
    except CorruptFileError:
        raise
    except ValueError as e:
        raise ValueError(f"{path} is not a readable {kind}: {str(e).removeprefix(f'{path} is ')} (an .npz is a zip)") from None
    arrays: dict[str, np.ndarray] = {}
    with archive:
        for info in archive.infolist():
            name = info.filename.removesuffix(".npy")
            try:
                with archive.open(info) as entry:
                    version = np.lib.format.read_magic(entry)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(entry)
                    else:
                        shape, _, dtype = np.lib.format.read_array_header_2_0(entry)
                    if dtype.hasobject:
                        raise ValueError(f"its entry {name!r} holds pickled objects, which are never loaded")
                    size = int(np.prod(shape, dtype=np.float64))
                    if max_entries is not None and size > max_entries:
                        raise ValueError(
                            f"its entry {name!r} has shape {shape} ({size} entries), more than the {max_entries} accepted"
                        )
                with archive.open(info) as entry:
                    arrays[name] = np.lib.format.read_array(entry, allow_pickle=False)
            except zipfile.BadZipFile as e:
                raise CorruptFileError(f"{path} is corrupt: its entry {name!r} fails its checksum ({e})") from None
            except (EOFError, OSError, zlib.error) as e:
                raise CorruptFileError(f"{path} is corrupt: its entry {name!r} cannot be read ({e})") from None
            except ValueError as e:
                try:  # a damaged header: the checksum says so
                    archive.read(info)
                except zipfile.BadZipFile as crc:
                    raise CorruptFileError(f"{path} is corrupt: its entry {name!r} fails its checksum ({crc})") from None
                message = str(e) if str(e).startswith("its entry") else f"its entry {name!r} is not a NumPy array ({e})"
                raise ValueError(f"{path} is not a readable {kind}: {message}") from None
    return arrays


def read_npz_with_header(
    path: str | pathlib.Path, kind: str, formats: tuple[str, ...]
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """
    The arrays of an sb3-sbd ``.npz`` (:func:`read_npz`) and its JSON ``header`` entry, whose ``format`` must be one of
    ``formats``.

    :param path: the file
    :param kind: what the file should be, for the messages (``"sb3-sbd primitive file"``)
    :param formats: the header formats this version reads
    :raises ValueError: for a file without a header, a header that is not JSON, or another format
    """
    arrays = read_npz(path, kind)
    try:
        header = json.loads(str(arrays["header"]))
    except KeyError:
        raise ValueError(f"{path} is not an {kind}: it has no header entry") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is not a readable {kind}: its header is not JSON ({e})") from None
    if not isinstance(header, dict) or header.get("format") not in formats:
        found = header.get("format") if isinstance(header, dict) else None
        raise ValueError(f"{path} is not an {kind} (format {found!r})")
    return arrays, header


def read_zip_json(path: str | pathlib.Path, required: tuple[str, ...] = ("data",)) -> dict[str, Any]:
    """
    The JSON ``data`` entry of a saved SB3 model, as written (pickled entries still serialized, never unpickled).

    :param path: path of the ``.zip`` (the suffix may be left out, as with SB3's ``load``)
    :param required: entries the zip must contain
    :raises FileNotFoundError: when there is no such file
    :raises ValueError: when the file is not a zip, lacks the entries or its data is not JSON
    """
    path = _zip_path(path)
    try:
        with open_zip(path) as archive:
            names = set(archive.namelist())
            missing = [entry for entry in required if entry not in names]
            if missing:
                raise ValueError(f"{path} is not a Stable-Baselines3 model zip: it lacks {missing}")
            raw = archive.read("data")
    except zipfile.BadZipFile as e:
        raise CorruptFileError(f"{path} is corrupt: its 'data' entry fails its checksum ({e})") from None
    except (EOFError, OSError) as e:
        raise ValueError(f"{path} is not a valid zip file (corrupt or not a saved model): {e}") from e
    try:
        data = json.loads(raw.decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path} is corrupt: its 'data' entry is not valid JSON ({e})") from e
    if not isinstance(data, dict):
        raise ValueError(f"{path} is corrupt: its 'data' entry is not a JSON object")
    return data


def read_sacsbd_metadata(path: str | pathlib.Path) -> dict[str, Any]:
    """
    Read the JSON ``data`` entry of a saved SACSBD model, checking that the file is one.

    :param path: path of the ``.zip`` (the suffix may be left out, as with SB3's ``load``)
    :return: the raw JSON dictionary (classes and spaces still serialized)
    :raises FileNotFoundError: when there is no such file
    :raises ValueError: when the file is not a zip, lacks SB3's entries, or was not saved by SACSBD
    """
    data = read_zip_json(path, REQUIRED_ENTRIES)
    if "latent_dim" not in data or "diversity_coef" not in data:
        policy_class = data.get("policy_class")
        module = policy_class.get("__module__") if isinstance(policy_class, dict) else None
        module = module or "an unknown library"
        raise ValueError(f"{path} was not saved by SACSBD (its policy comes from {module}); load it with its own class")
    return data


def readable_data(data: dict[str, Any]) -> dict[str, Any]:
    """
    ``data`` with every pickled payload dropped: an entry SB3 had to pickle keeps only the readable fields SB3 wrote
    beside it (``:type:`` and the object's first-level attributes, as JSON or as their ``str``).
    """
    return {
        key: {k: v for k, v in value.items() if k != ":serialized:"} if isinstance(value, dict) else value
        for key, value in data.items()
    }


def box_from_fields(fields: Any, what: str, path: str | pathlib.Path) -> spaces.Box:
    """
    Rebuild a gymnasium ``Box`` from the readable fields SB3 writes beside its pickled copy (``dtype``, ``_shape``,
    ``low`` and ``high`` as NumPy prints them). NumPy prints at most 8 decimals, so bounds with more digits come back
    rounded to them; bounds such as +-1, +-2 or +-inf come back exactly.

    :param fields: the readable fields of the space's entry (see :func:`readable_data`)
    :param what: which space, for messages (``"observation_space"``)
    :param path: the file, for messages
    :raises ValueError: when the entry is not a Box or its fields cannot be read
    """
    if not isinstance(fields, dict) or fields.get(":type:") not in _BOX_TYPES:
        kind = fields.get(":type:") if isinstance(fields, dict) else type(fields).__name__
        raise ValueError(f"{path}: its {what} is not a gymnasium Box ({kind}); primitives need Box spaces")
    try:
        shape = tuple(int(n) for n in fields["_shape"])
        dtype = np.dtype(str(fields["dtype"]))
        bounds = [_printed_array(fields[key], shape) for key in ("low", "high")]
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: the readable fields of its {what} cannot be read back ({e})") from e
    if any(np.isnan(bound).any() for bound in bounds):
        raise ValueError(f"{path}: the bounds of its {what} hold NaN")
    return spaces.Box(bounds[0].astype(dtype), bounds[1].astype(dtype), shape=shape, dtype=dtype)  # type: ignore[arg-type]


def _printed_array(text: Any, shape: tuple[int, ...]) -> np.ndarray:
    """An array from the way ``str(ndarray)`` prints it (numbers in nested brackets)."""
    if isinstance(text, (int, float)):
        return np.full(shape, float(text))
    if not isinstance(text, str):
        raise TypeError(f"expected the printed array, got {type(text).__name__}")
    if "..." in text:
        raise ValueError("NumPy summarized the array when it was saved (over 1000 entries)")
    values = np.array([float(token) for token in text.replace("[", " ").replace("]", " ").split()], dtype=np.float64)
    if values.size != int(np.prod(shape)):
        raise ValueError(f"{values.size} values for shape {shape}")
    return values.reshape(shape)


def read_zip_weights(path: str | pathlib.Path, entry: str = "policy.pth") -> dict[str, th.Tensor]:
    """
    A state dict of a saved SB3 zip, read with ``torch.load(weights_only=True)``: plain tensors only, no objects.

    :param path: the zip
    :param entry: the ``.pth`` entry (``policy.pth``: the policy's networks)
    :raises ValueError: when the entry is missing or holds anything but tensors
    """
    path = _zip_path(path)
    try:
        with open_zip(path) as archive:
            raw = archive.read(entry)
    except KeyError as e:
        raise ValueError(f"{path} has no {entry} entry") from e
    except zipfile.BadZipFile as e:
        raise CorruptFileError(f"{path} is corrupt: its {entry} entry fails its checksum ({e})") from None
    except (EOFError, OSError) as e:
        raise ValueError(f"{path} is not a valid zip file (corrupt or not a saved model): {e}") from e
    try:
        state_dict = th.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises UnpicklingError, RuntimeError, EOFError... with advice to unpickle anyway
        raise ValueError(f"{path}: its {entry} is not a plain tensor file ({type(e).__name__}); it was not loaded") from None
    if not isinstance(state_dict, dict) or not all(isinstance(v, th.Tensor) for v in state_dict.values()):
        raise ValueError(f"{path}: its {entry} is not a state dict of tensors")
    return state_dict


def training_progress(path: str | pathlib.Path) -> tuple[int | None, int | None]:
    """
    The env steps a saved model reached and the target of the ``learn`` call that saved it (``num_timesteps`` and
    ``_total_timesteps`` of its JSON data, read without unpickling anything); None where the file does not say.
    A model saved after an interrupted ``learn`` (RL Zoo saves one on Ctrl-C) has reached < target.
    """
    data = read_zip_json(path)
    reached, target = data.get("num_timesteps"), data.get("_total_timesteps")
    return (
        reached if isinstance(reached, int) and not isinstance(reached, bool) else None,
        target if isinstance(target, int) and not isinstance(target, bool) else None,
    )


def read_json_manifest(path: pathlib.Path, kind: str, kinds: str, missing_ok: bool = False) -> dict[str, dict[str, Any]]:
    """
    A manifest of shipped files (primitives, meta policies): a JSON object of entries.

    :param path: the manifest
    :param kind: what its entries are, for the messages (``"primitive"``, ``"meta policy"``)
    :param kinds: the plural of ``kind``
    :param missing_ok: return an empty manifest when the file does not exist (a ship command starting a new folder)
    :raises FileNotFoundError: when the manifest is missing (the package's: the installation is incomplete)
    :raises ValueError: when it is not a JSON object of entries
    """
    if not path.is_file():
        if missing_ok:
            return {}
        raise FileNotFoundError(f"The manifest of the shipped {kinds} is missing: {path} (reinstall sb3-sbd)")
    try:
        manifest = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"The manifest {path} is not valid JSON: {e}") from None
    if not isinstance(manifest, dict) or not all(isinstance(entry, dict) for entry in manifest.values()):
        raise ValueError(f"The manifest {path} is not a JSON object of {kind} entries")
    return manifest


def write_manifest_entry(path: pathlib.Path, key: str, entry: dict[str, Any], kind: str, kinds: str) -> None:
    """Add (or replace) one entry of a manifest (:func:`read_json_manifest`), written with its keys sorted."""
    manifest = read_json_manifest(path, kind, kinds, missing_ok=True)
    manifest[key] = entry
    path.write_text(json.dumps(dict(sorted(manifest.items())), indent=2) + "\n")
