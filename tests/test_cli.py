"""The front door: python -m sb3_sbd <command> reaches every command, and every command's --help works."""

import configparser
import importlib
import pathlib
import runpy
import subprocess
import sys

import pytest

from sb3_sbd.experiments import cli

ROOT = pathlib.Path(__file__).resolve().parent.parent
ALL = {**cli.COMMANDS, **cli.TOOLS}


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for name, command in ALL.items():
        assert f"  {name:18s} {command.summary}" in out


@pytest.mark.parametrize("name", ALL)
def test_each_command_help(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main([name, "--help"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: python -m sb3_sbd {name} ")


def test_arguments_reach_the_command(capsys):
    assert cli.main(["methods", "list"]) == 0
    assert "modular-sbd" in capsys.readouterr().out


def test_unknown_command_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["tabel"])
    assert exit_.value.code == 2
    assert "invalid choice: 'tabel'" in capsys.readouterr().err


@pytest.mark.parametrize(("module", "argv"), [("sb3_sbd", ["--help"]), ("sb3_sbd.experiments.ship", ["--help"])])
def test_python_dash_m(module, argv, monkeypatch, capsys):
    """``python -m sb3_sbd`` and a command's module (``python -m sb3_sbd.experiments.ship``), as the interpreter runs them."""
    monkeypatch.setattr(sys, "argv", [module, *argv])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_module(module, run_name="__main__")
    assert exit_.value.code == 0
    assert "usage: python -m sb3_sbd" in capsys.readouterr().out


def test_console_script_is_the_front_door():
    config = configparser.ConfigParser()
    config.read(ROOT / "setup.cfg")
    (script,) = [line for line in config["options.entry_points"]["console_scripts"].splitlines() if line.strip()]
    name, _, target = (part.strip() for part in script.partition("="))
    module, _, function = target.partition(":")
    assert name == "sb3-sbd" and getattr(importlib.import_module(module), function) is cli.main


def test_importing_the_package_imports_no_command_module():
    """``python -m sb3_sbd.<command>`` warns (runpy's RuntimeWarning) when ``import sb3_sbd`` already imported it."""
    modules = [command.module for command in ALL.values()]
    code = f"import sys, sb3_sbd; print([m for m in {modules!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("command", [["sb3_sbd", "methods"], ["sb3_sbd.experiments.methods"]])
def test_python_dash_m_methods_runs_without_a_warning(command):
    """The README's form, ``python -m sb3_sbd methods ...``, and the command's module, as new processes with runpy's
    warning (the module was imported before it ran) made an error."""
    run = subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", "-m", *command, "list"], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert "RuntimeWarning" not in run.stderr and "modular-sbd" in run.stdout


def test_lazy_public_names_are_the_modules_own():
    import sb3_sbd
    from sb3_sbd.experiments import composed_env, evaluate_meta, shipped_meta

    assert sb3_sbd.make_composed_env is composed_env.make_composed_env
    assert sb3_sbd.evaluate_shipped_meta is evaluate_meta.evaluate_shipped_meta
    assert sb3_sbd.shipped_meta_policies is shipped_meta.shipped_meta_policies
    assert sb3_sbd.load_shipped_meta_policy is shipped_meta.load_shipped_meta_policy
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        _ = sb3_sbd.no_such_name


def test_api_reference_is_what_the_docstrings_give():
    """docs/api.md is generated from the docstrings of sb3_sbd.__all__; regenerate it when they change."""
    from sb3_sbd.tools import api_reference

    text = api_reference.build_reference()
    import sb3_sbd

    for name in sb3_sbd.__all__:
        if name != "__version__":
            assert f"## `{name}`" in text, name
    assert "`diversity_coef`: lambda_2" in text, "the reST fields become a list"
    # the checkout's page (the installed package, which the tests import, has no docs/)
    page = pathlib.Path(__file__).resolve().parents[1] / "docs" / "api.md"
    assert page.read_text() == text, "run python -m sb3_sbd.tools.api_reference"


def test_api_reference_refuses_an_undocumented_name(monkeypatch):
    from sb3_sbd.tools import api_reference

    def undocumented(x: int) -> int:
        return x

    class Documented:
        """A class."""

        def __init__(self, size: int, other: str) -> None:
            """:param size: how big"""

    with pytest.raises(api_reference.UndocumentedError, match="has no docstring"):
        api_reference._section("undocumented", undocumented)
    with pytest.raises(api_reference.UndocumentedError, match=r"parameter\(s\) other not described"):
        api_reference._section("Documented", Documented)
