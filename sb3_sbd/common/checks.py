"""
Checks of the values that enter sb3-sbd from arguments and files: flags that must be booleans (not truthy strings),
counts, bounded numbers and arrays (shape, finiteness, sign). Each check raises ``ValueError`` with a message that
names where the value came from (a file, a class), the field and the problem.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

#: The most entries one loaded array may hold (16.8 million, 134 MB as float64): a primitive's or meta policy's layer
#: is far below it (256 x 256), and a file asking for more is refused before its array is read into memory.
MAX_ARRAY_ENTRIES = 2**24
#: The largest behavior embedding z accepted (the paper's is 5): the replay buffer and the networks' inputs grow with it.
MAX_LATENT_DIM = 1024
#: T_low, the env steps of one meta step, where neither a caller nor a yml entry gives it (the paper's Jaco setting)
DEFAULT_SKILL_INTERVAL = 1


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number (Python or NumPy), booleans excluded."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer (Python or NumPy), booleans excluded."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def check_flag(value: Any, name: str, where: str = "") -> bool:
    """
    ``value`` as a bool, refusing anything but ``True`` and ``False`` (``"false"`` is truthy: it would turn the flag
    on).

    :param value: the flag
    :param name: its name, for the message
    :param where: what it belongs to, for the message (``"HierarchicalSkillEnv: "``)
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{where}{name} must be True or False, got {value!r}")
    return bool(value)


def check_count(value: Any, name: str, where: str = "", minimum: int = 1, maximum: int | None = None) -> int:
    """
    ``value`` as an int in ``[minimum, maximum]``.

    :raises ValueError: for a non-integer (a bool or a float included) or a value out of range
    """
    if not is_integer(value) or value < minimum or (maximum is not None and value > maximum):
        bound = f" and at most {maximum}" if maximum is not None else ""
        kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise ValueError(f"{where}{name} must be {kind}{bound}, got {value!r}")
    return int(value)


def check_skill_interval(value: Any) -> int:
    """
    ``skill_interval`` (T_low, the env steps of one meta step) as an ``int``.

    :param value: the given interval
    :raises ValueError: unless it is a positive integer
    """
    if not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"skill_interval must be a positive integer, got {value!r}")
    return int(value)


def check_real(
    value: Any,
    name: str,
    where: str = "",
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    strict: bool = False,
    allow_inf: bool = False,
) -> float:
    """
    ``value`` as a float, not NaN, finite unless ``allow_inf``, and within ``[minimum, maximum]`` (or the open
    interval ``(minimum, maximum)`` with ``strict``).

    :raises ValueError: for a non-number (a bool or a string included) or a value out of range
    """
    number = float(value) if is_real(value) else math.nan
    bad = math.isnan(number) or (math.isinf(number) and not allow_inf)
    if minimum is not None:
        bad = bad or (number <= minimum if strict else number < minimum)
    if maximum is not None:
        bad = bad or (number >= maximum if strict else number > maximum)
    if bad:
        raise ValueError(f"{where}{name} must be {_range_text(minimum, maximum, strict, allow_inf)}, got {value!r}")
    return number


def _range_text(minimum: float | None, maximum: float | None, strict: bool, allow_inf: bool) -> str:
    kind = "a number" if allow_inf else "a finite number"
    low, high = (">", "<") if strict else (">=", "<=")
    if minimum is not None and maximum is not None:
        return f"{kind} in {'(' if strict else '['}{minimum:g}, {maximum:g}{')' if strict else ']'}"
    if minimum is not None:
        return f"{kind} {low} {minimum:g}"
    if maximum is not None:
        return f"{kind} {high} {maximum:g}"
    return kind


def check_array(
    value: Any,
    name: str,
    where: str = "",
    *,
    shape: tuple[int, ...] | None = None,
    ndim: int | None = None,
    finite: bool = True,
    allow_nan: bool = False,
    positive: bool = False,
    non_negative: bool = False,
) -> np.ndarray:
    """
    ``value`` as a float64 array, checked for its shape (or number of axes), size, finiteness and sign.

    :param value: the array
    :param name: the field, for the message (``"norm_std"``, ``"layer 1 bias"``)
    :param where: where it came from, for the message (``"p.npz: "``)
    :param shape: the exact shape it must have
    :param ndim: the number of axes it must have (when ``shape`` is not known)
    :param finite: refuse infinite entries
    :param allow_nan: accept NaN entries (refused by default; for a caller that reports them itself)
    :param positive: refuse entries <= 0
    :param non_negative: refuse entries < 0
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{where}{name} is not an array of numbers") from None
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{where}{name} has shape {array.shape}, expected {tuple(shape)}")
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{where}{name} has shape {array.shape}, expected {ndim} axes")
    if array.size > MAX_ARRAY_ENTRIES:
        raise ValueError(f"{where}{name} has {array.size} entries, more than the {MAX_ARRAY_ENTRIES} accepted")
    if not allow_nan and np.isnan(array).any():
        raise ValueError(f"{where}{name} holds NaN at {_first_entries(np.isnan(array))}")
    if finite and np.isinf(array).any():
        raise ValueError(f"{where}{name} holds infinite values at {_first_entries(np.isinf(array))}")
    if positive and (array <= 0).any():
        raise ValueError(f"{where}{name} must be > 0, but holds {_first_values(array, array <= 0)}")
    if non_negative and (array < 0).any():
        raise ValueError(f"{where}{name} must be >= 0, but holds {_first_values(array, array < 0)}")
    return array


def _first_entries(mask: np.ndarray, n: int = 3) -> str:
    where = np.argwhere(mask)[:n]
    entries = [int(i[0]) if len(i) == 1 else tuple(int(k) for k in i) for i in where]
    more = " ..." if int(mask.sum()) > n else ""
    return f"entr{'y' if len(entries) == 1 and not more else 'ies'} {', '.join(map(str, entries))}{more}"


def _first_values(array: np.ndarray, mask: np.ndarray, n: int = 3) -> str:
    values = ", ".join(f"{v:g}" for v in array[mask][:n])
    return f"{values}{' ...' if int(mask.sum()) > n else ''} at {_first_entries(mask, n)}"


def positive_int(text: str) -> int:
    """An ``argparse`` type: a positive integer (episodes, tries, counts), refusing 0 and negatives."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


__all__ = [
    "MAX_ARRAY_ENTRIES",
    "MAX_LATENT_DIM",
    "check_array",
    "check_count",
    "check_flag",
    "check_real",
    "is_integer",
    "is_real",
    "positive_int",
]
