"""
Reading the YAML files of RL Zoo run folders (``args.yml``, ``config.yml``) without constructing Python objects.

RL Zoo writes them with ``yaml.dump``, which tags ordered dicts, tuples and any object it meets with ``!!python/...``
tags, and reads them back with ``yaml.UnsafeLoader``, which imports and calls whatever a tag names. The loader here
accepts those tags as plain data: an ``OrderedDict`` becomes a dict, a tuple a tuple, and every other tagged object
a :class:`PythonTag` that records the tag and its plain content, so nothing is imported or called.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass
from typing import Any

import yaml

_PYTHON_TAG = "tag:yaml.org,2002:python/"


@dataclass(frozen=True)
class PythonTag:
    """
    A Python object a YAML file asked for and that was not constructed.

    :param tag: the tag without its prefix, e.g. ``"object/apply:numpy.core.multiarray.scalar"``
    :param value: the tagged node's content as plain data (a list, dict or string)
    """

    tag: str
    value: Any


class PlainDataLoader(yaml.SafeLoader):
    """A ``SafeLoader`` that reads ``!!python/...`` tags as plain data (see the module docstring)."""


def _construct_python_tag(loader: PlainDataLoader, suffix: str, node: yaml.Node) -> Any:
    if isinstance(node, yaml.MappingNode):
        value: Any = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)  # type: ignore[arg-type]
    if suffix == "tuple" and isinstance(value, list):
        return tuple(value)
    if suffix == "object/apply:collections.OrderedDict":
        pairs = value[0] if isinstance(value, list) and value else value
        if isinstance(pairs, list) and all(isinstance(pair, list) and len(pair) == 2 for pair in pairs):
            return {key: item for key, item in pairs}
        if isinstance(pairs, dict):
            return pairs
    return PythonTag(suffix, value)


PlainDataLoader.add_multi_constructor(_PYTHON_TAG, _construct_python_tag)


def load_yaml(source: str | pathlib.Path) -> Any:
    """
    Parse YAML text, or a file given as a ``Path``, with :class:`PlainDataLoader`.

    :raises ValueError: when the text is not valid YAML (the message names the file)
    """
    text = source.read_text() if isinstance(source, pathlib.Path) else source
    try:
        return yaml.load(text, Loader=PlainDataLoader)
    except yaml.YAMLError as e:
        where = f"{source}" if isinstance(source, pathlib.Path) else "the YAML text"
        raise ValueError(f"{where} is not valid YAML: {e}") from None
