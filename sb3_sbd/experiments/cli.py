"""
The front door of sb3-sbd's commands: ``python -m sb3_sbd <command> [arguments]`` (or ``sb3-sbd <command> ...``, the
console script of an installed package) runs the command's ``main`` with the arguments that follow it::

    python -m sb3_sbd --help                      # the commands
    python -m sb3_sbd methods train rl-sbd AntPush-v0
    python -m sb3_sbd ship --help                 # a command's options

The commands are also modules of their own (``python -m sb3_sbd methods ...`` runs the same).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    """
    :param module: the module whose ``main(argv) -> int`` runs the command
    :param summary: one line for ``--help``
    """

    module: str
    summary: str


#: The commands that make and report results.
COMMANDS = {
    "methods": Command("sb3_sbd.experiments.methods", "train the paper's six methods on its three tasks through RL Zoo"),
    "table": Command("sb3_sbd.experiments.table", "collect finished method runs into the paper's Table 1 and learning curves"),
    "recipes": Command("sb3_sbd.experiments.recipes", "how each primitive is trained; train one through RL Zoo"),
    "ship": Command("sb3_sbd.experiments.ship", "evaluate an RL Zoo run of a primitive and ship it with the package"),
    "ship_meta": Command(
        "sb3_sbd.experiments.ship_meta", "evaluate a finished RL Zoo meta-policy run and ship it with the package"
    ),
    "evaluate_meta": Command(
        "sb3_sbd.experiments.evaluate_meta", "evaluate a shipped meta policy on its task, on seeds of your own"
    ),
}

#: Diagnostics: they read the envs' internals (sb3_sbd/tools/).
TOOLS = {
    "scripted_jaco": Command(
        "sb3_sbd.experiments.diagnostics.scripted_jaco", "success rates of the scripted Jaco controllers"
    ),
    "plot_training": Command(
        "sb3_sbd.experiments.diagnostics.plot_training", "training success of RL Zoo runs per window of env steps"
    ),
    "plot_diversity": Command(
        "sb3_sbd.experiments.diagnostics.plot_diversity", "what z changes in a primitive's episodes, plotted"
    ),
    "measure_diversity": Command(
        "sb3_sbd.experiments.diagnostics.measure_diversity", "held-out diversity of checkpoints or shipped primitives"
    ),
    "primitive_stages": Command(
        "sb3_sbd.experiments.diagnostics.primitive_stages", "which stage of a Jaco primitive fails, per model"
    ),
    "composed_stages": Command(
        "sb3_sbd.experiments.diagnostics.composed_stages", "which stage of a composed Jaco task a meta policy fails"
    ),
    "scheduled_compose": Command(
        "sb3_sbd.experiments.diagnostics.scheduled_compose", "shipped primitives under a fixed, hand-written schedule"
    ),
    "record_success": Command(
        "sb3_sbd.experiments.diagnostics.record_success", "film a successful composed episode of a meta policy"
    ),
}


def build_parser() -> argparse.ArgumentParser:
    def listing(commands: dict[str, Command]) -> str:
        return "\n".join(f"  {name:18s} {command.summary}" for name, command in commands.items())

    return argparse.ArgumentParser(
        prog="python -m sb3_sbd",
        description="Run one of sb3-sbd's commands (sb3-sbd <command> ..., the console script, is the same).",
        epilog=f"commands:\n{listing(COMMANDS)}\n\ndiagnostics:\n{listing(TOOLS)}\n\n"
        "python -m sb3_sbd <command> --help shows the options of one.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command named first in ``argv`` (default: the command line) with the arguments after it."""
    parser = build_parser()
    parser.add_argument("command", choices=[*COMMANDS, *TOOLS], metavar="command", help="one of those listed below")
    parser.add_argument("arguments", nargs=argparse.REMAINDER, help="the command's arguments")
    args = parser.parse_args(argv)
    command = {**COMMANDS, **TOOLS}[args.command]
    return importlib.import_module(command.module).main(args.arguments)


if __name__ == "__main__":
    sys.exit(main())
