"""
The API reference, docs/api.md, built from the docstrings of the public names of ``sb3_sbd`` (its ``__all__``):
each class with its constructor's signature and the public methods it defines itself (not those it inherits from
Stable-Baselines3), each function with its signature, the reST fields (``:param x:``, ``:return:``, ``:raises E:``)
as lists. A public name without a docstring, or a class whose docstrings leave a constructor parameter undescribed,
is an error, not a gap in the page.

    python -m sb3_sbd.tools.api_reference            # writes docs/api.md
    python -m sb3_sbd.tools.api_reference --check    # exits 1 when docs/api.md is not what the docstrings give (CI)
"""

from __future__ import annotations

import argparse
import inspect
import pathlib
import re
import sys
from collections.abc import Callable, Sequence
from typing import Any

#: The page, in the source tree.
API_PAGE = pathlib.Path(__file__).resolve().parents[2] / "docs" / "api.md"

_FIELD = re.compile(r"^:(param|return|returns|raises|ivar)\s*([^:]*):\s*(.*)$")


class UndocumentedError(ValueError):
    """A public name, method or parameter has no documentation."""


def _text(docstring: str) -> str:
    """reST markup as Markdown: ``x`` and :role:`x` become `x`."""
    docstring = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", docstring)
    return docstring.replace("``", "`")


def _signature(obj: Callable[..., Any], name: str) -> str:
    """``name(a: int, b: str = 'x', *, c=None)``, annotations as written in the source (the package's are strings)."""
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return f"{name}(...)"
    parts: list[str] = []
    keyword_only = False
    for p in signature.parameters.values():
        if p.name in ("self", "cls"):
            continue
        if p.kind is inspect.Parameter.KEYWORD_ONLY and not keyword_only:
            parts.append("*")
            keyword_only = True
        prefix = "*" if p.kind is inspect.Parameter.VAR_POSITIONAL else "**" if p.kind is inspect.Parameter.VAR_KEYWORD else ""
        keyword_only = keyword_only or p.kind is inspect.Parameter.VAR_POSITIONAL
        text = prefix + p.name
        if p.annotation is not inspect.Parameter.empty:
            annotation = p.annotation if isinstance(p.annotation, str) else inspect.formatannotation(p.annotation)
            text += f": {annotation}"
        if p.default is not inspect.Parameter.empty:
            text += f" = {re.sub(r' at 0x[0-9a-f]+', '', repr(p.default))}"
        parts.append(text)
    return f"{name}({', '.join(parts)})"


def _documented_parameters(obj: Callable[..., Any]) -> list[str]:
    try:
        parameters = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        return []
    return [
        p.name
        for p in parameters
        if p.name not in ("self", "cls")
        and not p.name.startswith("_")
        and p.kind not in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    ]


def _body(docstring: str, where: str, parameters: Sequence[str] = (), check_parameters: bool = False) -> list[str]:
    """The docstring as Markdown lines: its prose, then its fields as a list; checks that every parameter is described."""
    prose: list[str] = []
    fields: list[str] = []
    described: set[str] = set()
    for line in inspect.cleandoc(docstring).splitlines():
        match = _FIELD.match(line.strip())
        if match:
            kind, name, text = match.groups()
            name = name.strip().split()[-1] if name.strip() else ""
            if kind == "param":
                described.add(name)
                fields.append(f"- `{name}`: {_text(text)}")
            elif kind in ("return", "returns"):
                fields.append(f"- returns: {_text(text)}")
            elif kind == "raises":
                fields.append(f"- raises `{name}`: {_text(text)}")
            else:
                fields.append(f"- `{name}`: {_text(text)}")
        elif fields and line.startswith(" ") and line.strip():
            fields[-1] += " " + _text(line.strip())
        else:
            prose.append(_text(line))
    if check_parameters and parameters:
        # a class may describe its constructor's parameters in the class docstring or in __init__'s
        missing = [name for name in parameters if name not in described]
        if missing:
            raise UndocumentedError(f"{where}: parameter(s) {', '.join(missing)} not described (:param name:)")
    return [*prose, *([""] if prose and fields else []), *fields]


def _own_methods(cls: type) -> list[tuple[str, Any]]:
    """Public methods and properties the class itself defines (in its module, not inherited from SB3)."""
    found = []
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        function = member.fget if isinstance(member, property) else getattr(member, "__func__", member)
        if inspect.isfunction(function) or isinstance(member, property):
            found.append((name, member))
    return found


def _section(name: str, obj: Any) -> list[str]:
    doc = inspect.getdoc(obj)
    if not doc:
        raise UndocumentedError(f"sb3_sbd.{name} has no docstring")
    module = getattr(obj, "__module__", "sb3_sbd")
    if inspect.isclass(obj):
        init_doc = obj.__init__.__doc__ if "__init__" in vars(obj) else None
        text = doc + ("\n\n" + inspect.cleandoc(init_doc) if init_doc else "")
        inherited = {p for base in obj.__bases__ for p in _documented_parameters(vars(base).get("__init__", object))}
        # the parameters of the base class's constructor are documented there (SB3's SAC, PPO, gymnasium's Wrapper)
        own = _documented_parameters(vars(obj)["__init__"]) if "__init__" in vars(obj) else []
        parameters = [p for p in own if p not in inherited]
        bases = ", ".join(
            f"`{base.__module__.split('.')[0]}.{base.__qualname__}`" for base in obj.__bases__ if base is not object
        )
        subclass = f", subclass of {bases}" if bases else ""
        lines = [f"## `{name}`", "", f"class `{module}.{obj.__qualname__}`{subclass}", ""]
        if inherited:
            lines += [f"The parameters it shares with {bases} are documented there.", ""]
        lines += ["```python", _signature(obj, name), "```", ""]
        lines += [*_body(text, f"sb3_sbd.{name}", parameters, check_parameters=True), ""]
        for method_name, member in _own_methods(obj):
            function: Any = member.fget if isinstance(member, property) else getattr(member, "__func__", member)
            method_doc = inspect.getdoc(function) or ""
            header = (
                f"`{name}.{method_name}`"
                if isinstance(member, property)
                else f"`{_signature(function, name + '.' + method_name)}`"
            )
            kind = " (property)" if isinstance(member, property) else ""
            lines += [f"### {header}{kind}", "", *_body(method_doc, f"sb3_sbd.{name}.{method_name}"), ""]
        return lines
    if callable(obj):
        lines = [f"## `{name}`", "", f"function `{module}.{name}`", "", "```python", _signature(obj, name), "```", ""]
        return [*lines, *_body(doc, f"sb3_sbd.{name}"), ""]
    return [f"## `{name}`", "", f"`{obj!r}`", "", _text(doc), ""]


def build_reference() -> str:
    """The Markdown of docs/api.md, from the docstrings of ``sb3_sbd.__all__``."""
    import sb3_sbd

    lines = [
        "# API reference",
        "",
        "The public names of `sb3_sbd` (`import sb3_sbd`; each is also importable from the module named under it),",
        "generated from their docstrings by `python -m sb3_sbd.tools.api_reference`; a test and CI check that this",
        "page is what the docstrings give. The command-line tools are listed by `python -m sb3_sbd --help`.",
        "",
        "Contents: " + ", ".join(f"[`{name}`](#{name.lower()})" for name in sorted(sb3_sbd.__all__) if name != "__version__"),
        "",
    ]
    for name in sorted((n for n in sb3_sbd.__all__ if n != "__version__"), key=lambda n: (not n[0].isupper(), n.lower())):
        lines += _section(name, getattr(sb3_sbd, name))
    return re.sub(r"\n{3,}", "\n\n", "\n".join(lines)).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd.tools.api_reference", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--check", action="store_true", help="compare with the page instead of writing it")
    parser.add_argument("--out", type=pathlib.Path, default=API_PAGE, help="the page (default: docs/api.md)")
    args = parser.parse_args(argv)
    try:
        text = build_reference()
    except UndocumentedError as e:
        print(f"api_reference: {e}", file=sys.stderr)
        return 1
    if args.check:
        if not args.out.is_file() or args.out.read_text() != text:
            print(f"{args.out} is not what the docstrings give: run python -m sb3_sbd.tools.api_reference", file=sys.stderr)
            return 1
        print(f"{args.out} is up to date")
        return 0
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
