"""
How each primitive that the paper's tasks compose is trained: its name -> the env it learns on (id, arguments, the
agent it acts for) and the RL Zoo hyperparameter file of its settings (the file's entry for that env). The one table
that ``python -m sb3_sbd recipes train`` (and through it examples/train_primitives.sh), the method runner's commands
for missing primitives and ``python -m sb3_sbd ship`` read. A name ending in ``-div0`` (``jaco/pick-right-div0``)
is the same recipe with diversity 0, the Modular baseline's primitive as the package ships it (z still appended);
a name ending in ``-zfree`` (``jaco/pick-right-zfree``) the same recipe without z (``latent_dim`` 0, diversity 0), the
Modular baseline's primitive as the reference trains it (``--diayn False``).

    python -m sb3_sbd recipes                                     # the table
    python -m sb3_sbd recipes train ant/up                        # into logs/primitives/ant-up
    python -m sb3_sbd recipes train jaco/push-left-div0 -f runs/primitives/push-left-div0 -n 30000
    python -m sb3_sbd recipes train ant/up-zfree                  # without z, into logs/primitives/ant-up-zfree

``train`` runs ``rl_zoo3 train`` in this process; arguments it does not know go to rl_zoo3 (the last of a repeated
option wins there, so ``-conf hyperparams/sac_sbd.yml`` replaces the recipe's file).
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from sb3_sbd.experiments.zoo import hyperparams_dir, train

#: The suffix of a primitive trained with diversity 0 (the Modular baseline's).
DIV0 = "-div0"
#: The suffix of a primitive trained without z (``latent_dim`` 0, diversity 0: the reference's Modular primitives).
ZFREE = "-zfree"
SUFFIXES = (DIV0, ZFREE)
#: The default config of ``rl_zoo3 train --algo sac_sbd`` (sb3_sbd.experiments.zoo.default_config), the paper's recipe.
PAPER_CONFIG = "sac_sbd.yml"
#: The first implementation's recipe: the paper's plus scripted demonstrations (docs/sac_sbd.md).
DEMOS_CONFIG = "sac_sbd_demos.yml"


@dataclass(frozen=True)
class PrimitiveRecipe:
    """
    How one primitive is trained: ``sac_sbd`` through RL Zoo on ``env_id`` with the settings of its entry in
    ``config``.

    :param env_id: the env it learns on
    :param agent: the agent of that env it acts for (the name ``ship`` records and composition checks)
    :param config: the hyperparameter file in ``hyperparams/`` that holds its settings
    :param env_kwargs: arguments of the env beyond its defaults
    :param diversity_coef: the diversity coefficient, or None for the config's
    :param latent_dim: the size of z, or None for the config's (0: no z)
    :param seed: the seed its shipped run was trained with, the default of ``recipes train``: the Ant Push sets of
        the two ants (``ant0/up``, ``ant1/up``) are the same recipe trained with other seeds, as the reference trains
        a separate run per ant
    """

    env_id: str
    agent: str
    config: str = PAPER_CONFIG
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    diversity_coef: float | None = None
    latent_dim: int | None = None
    seed: int = 0

    def train_argv(
        self, log_folder: str | pathlib.Path, seed: int | None = None, hyperparams: Sequence[str] = ()
    ) -> list[str]:
        """
        The arguments of ``rl_zoo3 train`` that train it into ``<log_folder>/sac_sbd/<env_id>_<n>/``.

        :param seed: the run's seed (default: the recipe's)
        :param hyperparams: more ``--hyperparams`` entries (``key:value``), after the recipe's: rl_zoo3 keeps only
            the last ``--hyperparams`` option, so they must be given here rather than after these arguments
        """
        argv = ["--algo", "sac_sbd", "--env", self.env_id]
        if self.config != PAPER_CONFIG:  # the default config of --algo sac_sbd needs no -conf
            argv += ["-conf", str(hyperparams_dir() / self.config)]
        if self.env_kwargs:
            argv += ["--env-kwargs", *(f"{key}:{value!r}" for key, value in self.env_kwargs.items())]
        entries = [
            *([f"latent_dim:{self.latent_dim}"] if self.latent_dim is not None else []),
            *([f"diversity_coef:{self.diversity_coef}"] if self.diversity_coef is not None else []),
            *hyperparams,
        ]
        if entries:
            argv += ["--hyperparams", *entries]
        return [*argv, "-f", str(log_folder), "--seed", str(self.seed if seed is None else seed)]

    def command(self, log_folder: str | pathlib.Path, seed: int | None = None) -> str:
        """The ``rl_zoo3 train`` command line, as a shell takes it."""
        return command_line(self.train_argv(log_folder, seed))


ANT_DIRECTIONS = ("up", "down", "left", "right")
#: the place starts of the jaco2 set: held states of jaco2/pick-right's episodes (sb3_sbd.experiments.place_starts)
JACO2_STARTS = "place_starts_jaco2.npz"

#: The primitives of hyperparams/ppo.yml and ppo_modular.yml, by name (without ``-div0`` or ``-zfree``).
RECIPES = {
    "jaco/pick-right": PrimitiveRecipe("JacoPick-v0", "right"),  # arm="right" is the env's default
    "jaco/place-center": PrimitiveRecipe("JacoPlaceCenter-v0", "right"),
    "jaco/place-towards-arm": PrimitiveRecipe("JacoPlaceTowardsArm-v0", "right"),
    "jaco/push-left": PrimitiveRecipe("JacoPush-v0", "left"),  # arm="left" is the env's default
    # The Jaco set trained with the reference's semantics (the time limit terminal, near-zero output layers), the
    # place primitives starting from the states of the shipped SBD pick jaco2/pick-right's successful episodes
    "jaco2/pick-right": PrimitiveRecipe("JacoPick-v0", "right"),
    "jaco2/place-center": PrimitiveRecipe("JacoPlaceCenter-v0", "right", env_kwargs={"start_states": JACO2_STARTS}),
    "jaco2/place-towards-arm": PrimitiveRecipe("JacoPlaceTowardsArm-v0", "right", env_kwargs={"start_states": JACO2_STARTS}),
    "jaco2/push-left": PrimitiveRecipe("JacoPush-v0", "left"),
    **{f"ant/{d}": PrimitiveRecipe(f"AntMove{d.capitalize()}-v0", "ant") for d in ANT_DIRECTIONS},
    # Ant Push's primitives: a set per ant, each its own run (the reference's ant-1 and ant-2 runs)
    **{f"ant{i}/{d}": PrimitiveRecipe(f"AntMove{d.capitalize()}-v0", "ant", seed=i) for i in (0, 1) for d in ANT_DIRECTIONS},
}


def command_line(argv: Sequence[str]) -> str:
    """``rl_zoo3 train`` with these arguments, as a shell takes it."""
    return "rl_zoo3 train " + shlex.join(argv)


def find_recipe(name: str) -> PrimitiveRecipe | None:
    """
    The recipe of a primitive name (``-div0``: with diversity 0; ``-zfree``: without z and with diversity 0), or None
    for a name the table does not hold.
    """
    suffix = next((suffix for suffix in SUFFIXES if name.endswith(suffix)), "")
    recipe = RECIPES.get(name.removesuffix(suffix) if suffix else name)
    if recipe is None or not suffix:
        return recipe
    return dataclasses.replace(recipe, diversity_coef=0.0, latent_dim=0 if suffix == ZFREE else None)


def log_folder(name: str) -> pathlib.Path:
    """Where ``recipes train`` puts a primitive's runs by default: ``logs/primitives/ant-up``."""
    return pathlib.Path("logs") / "primitives" / name.replace("/", "-")


def name_of_folder(folder: str) -> str:
    """The primitive name of a folder of :func:`log_folder` (``ant-up-div0`` -> ``ant/up-div0``)."""
    return folder.replace("-", "/", 1)


def check_run(name: str, env_id: str, agent: str | None, diversity_coef: float, latent_dim: int) -> None:
    """
    :raises ValueError: when a run of ``env_id`` for ``agent`` with ``diversity_coef`` and ``latent_dim`` is not one
        of the recipe of ``name``: a run without z only under a ``-zfree`` name, and one with z never under it
        (nothing is checked for a name without a recipe)
    """
    recipe = find_recipe(name)
    if recipe is None:
        return
    if (env_id, agent) != (recipe.env_id, recipe.agent):
        raise ValueError(
            f"The recipe of {name} trains on {recipe.env_id} for agent {recipe.agent!r} (experiments.recipes), but the run "
            f"is of {env_id} for agent {agent!r}"
        )
    if recipe.diversity_coef is not None and diversity_coef != recipe.diversity_coef:
        raise ValueError(f"The recipe of {name} has diversity {recipe.diversity_coef}, the run {diversity_coef}")
    if (recipe.latent_dim == 0) != (latent_dim == 0):
        needs = "no z (latent_dim 0)" if recipe.latent_dim == 0 else f"a z (latent_dim >= 1; without z: {ZFREE})"
        raise ValueError(f"The recipe of {name} trains a primitive with {needs}, the run has latent_dim {latent_dim}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd recipes",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command")
    commands.add_parser("list", help="the table (the default)")
    run = commands.add_parser("train", help="train one primitive through RL Zoo (other arguments go to rl_zoo3 train)")
    run.add_argument("name", help=f"one of {', '.join(RECIPES)}, each also with {DIV0} or {ZFREE}")
    run.add_argument("-f", "--log-folder", help="where the run goes (default: logs/primitives/<name with - for />)")
    run.add_argument("--seed", type=int, help="the run's seed (default: the recipe's, 0 but for ant1/*)")
    run.add_argument("-params", "--hyperparams", nargs="+", default=[], help="key:value settings, after the recipe's")
    args, zoo_args = parser.parse_known_args(argv)
    if args.command != "train":
        if zoo_args:
            parser.error(f"unrecognized arguments: {' '.join(zoo_args)}")
        for name, recipe in RECIPES.items():
            kwargs = f" {recipe.env_kwargs}" if recipe.env_kwargs else ""
            seed = f", seed {recipe.seed}" if recipe.seed else ""
            print(
                f"{name + '[-div0|-zfree]':38s} {recipe.env_id}{kwargs}, agent {recipe.agent}{seed}, "
                f"hyperparams/{recipe.config}"
            )
        return 0
    chosen = find_recipe(args.name)
    if chosen is None:
        suffixes = f"each also with {DIV0} or {ZFREE}"
        print(f"No recipe for {args.name!r}; recipes: {', '.join(RECIPES)} ({suffixes})", file=sys.stderr)
        return 2
    zoo_argv = [*chosen.train_argv(args.log_folder or log_folder(args.name), args.seed, args.hyperparams), *zoo_args]
    print(command_line(zoo_argv))
    train(zoo_argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
