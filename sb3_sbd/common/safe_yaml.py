"""
Reading the YAML files of RL Zoo run folders (``args.yml``, ``config.yml``) and the Python expressions of RL Zoo
hyperparameter files (``policy_kwargs: "dict(...)"``) without constructing Python objects or running code.

RL Zoo writes them with ``yaml.dump``, which tags ordered dicts, tuples and any object it meets with ``!!python/...``
tags, and reads them back with ``yaml.UnsafeLoader``, which imports and calls whatever a tag names. The loader here
accepts those tags as plain data: an ``OrderedDict`` becomes a dict, a tuple a tuple, and every other tagged object
a :class:`PythonTag` that records the tag and its plain content, so nothing is imported or called.
"""

from __future__ import annotations

import ast
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import yaml
from torch import nn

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


def read_python_value(text: str, names: Mapping[str, Any] | None = None) -> Any:
    """
    The value of a Python expression of an RL Zoo hyperparameter file, such as
    ``"dict(net_arch=dict(pi=[64, 64]), activation_fn=nn.ReLU)"``, which ``rl_zoo3 train`` passes to ``eval``. Read
    here without running it: literals (numbers, strings, lists, tuples, dicts, True/False/None), ``dict(key=...)``
    calls and ``torch.nn`` modules named ``nn.<Module>``; with ``names``, also the classes those names (and their
    attributes, ``th.optim.Adam``) are, never a function or any other object.

    :param text: the expression
    :param names: the names an expression may use, e.g. those of the module where rl_zoo3 evaluates it
    :raises ValueError: for any other expression (a function call, a name, an operation), naming it
    """
    try:
        return _python_value(ast.parse(text.strip(), mode="eval").body, names or {})
    except SyntaxError as e:
        raise ValueError(f"{text!r} is not a Python expression: {e.msg}") from None
    except ValueError as e:
        allowed = "literals, dict(key=...), nn.<Module> and classes" if names else "literals, dict(key=...) and nn.<Module>"
        raise ValueError(f"{text!r}: {e}; only {allowed} are read (rl_zoo3 train runs any expression)") from None


def _python_value(node: ast.expr, names: Mapping[str, Any]) -> Any:
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        if any(keyword.arg is None for keyword in node.keywords):
            raise ValueError("dict(**...) is not read")
        return {keyword.arg: _python_value(keyword.value, names) for keyword in node.keywords}
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn" and "nn" not in names:
        module = getattr(nn, node.attr, None)
        if not (isinstance(module, type) and issubclass(module, nn.Module)):
            raise ValueError(f"nn.{node.attr} is not a torch.nn module")
        return module
    if isinstance(node, (ast.Name, ast.Attribute)) and names and _root_name(node) in names:
        return _named_class(node, names)
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_python_value(item, names) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict) and None not in node.keys:  # (a None key is a ** entry, refused below)
        pairs = zip(node.keys, node.values, strict=True)
        return {_python_value(key, names): _python_value(value, names) for key, value in pairs}  # type: ignore[arg-type]
    try:
        return ast.literal_eval(node)  # numbers (also negative), strings, sets, ...
    except ValueError:
        raise ValueError(f"{ast.unparse(node)!r} is not a literal") from None


def _root_name(node: ast.expr) -> str | None:
    while isinstance(node, ast.Attribute):
        node = node.value
    return node.id if isinstance(node, ast.Name) else None


def _named_class(node: ast.expr, names: Mapping[str, Any]) -> type:
    """The class a name or attribute chain (``RMSpropTFLike``, ``th.optim.Adam``) is; looked up, nothing called."""
    if isinstance(node, ast.Name):
        value = names[node.id]
    else:
        assert isinstance(node, ast.Attribute)
        value = getattr(_named_value(node.value, names), node.attr, None)
    if not isinstance(value, type):
        raise ValueError(f"{ast.unparse(node)!r} is not a class")
    return value


def _named_value(node: ast.expr, names: Mapping[str, Any]) -> Any:
    if isinstance(node, ast.Name):
        return names[node.id]
    if isinstance(node, ast.Attribute):
        return getattr(_named_value(node.value, names), node.attr, None)
    raise ValueError(f"{ast.unparse(node)!r} is not a name")
