"""The front door: python -m sb3_sbd <command> reaches every command, and every command's --help works."""

import configparser
import importlib
import pathlib
import runpy
import sys

import pytest

from sb3_sbd import cli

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


@pytest.mark.parametrize(("module", "argv"), [("sb3_sbd", ["--help"]), ("sb3_sbd.ship", ["--help"])])
def test_python_dash_m(module, argv, monkeypatch, capsys):
    """``python -m sb3_sbd`` and the old ``python -m sb3_sbd.ship``, run as the interpreter runs them."""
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
