"""The recipe table (sb3_sbd.experiments.recipes): it covers what the configs compose, agrees with the shipped manifest, and is
what the recipe command, the recipe script and the method runner train."""

import dataclasses
import os
import pathlib
import subprocess

import pytest
import yaml

from sb3_sbd.composition import read_manifest
from sb3_sbd.experiments import methods, recipes, registry
from sb3_sbd.experiments.recipes import DEMOS_CONFIG, RECIPES, PrimitiveRecipe, find_recipe
from sb3_sbd.experiments.registry import TASKS, hyperparams, primitive_paths, primitive_recipe
from sb3_sbd.experiments.zoo import hyperparams_dir

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_every_primitive_the_modular_configs_name_has_a_recipe():
    for method in ("modular", "modular-sbd"):
        for task in TASKS:
            for name in primitive_paths(hyperparams(method, task)):
                recipe = find_recipe(name)
                assert recipe is not None, name
                assert recipe.diversity_coef == (0.0 if name.endswith(recipes.SUFFIXES) else None), name
                assert (recipe.latent_dim == 0) is name.endswith(recipes.ZFREE), name
                assert primitive_recipe(name) == (recipe, pathlib.Path("logs", "primitives", name.replace("/", "-")))


def test_a_run_path_in_the_recipe_layout_has_the_recipe_of_its_folder():
    run = "logs/primitives/ant-up-div0/sac_sbd/AntMoveUp-v0_1/AntMoveUp-v0.zip"
    recipe, folder = primitive_recipe(run)
    assert (recipe.env_id, recipe.diversity_coef, folder) == ("AntMoveUp-v0", 0.0, pathlib.Path("logs/primitives/ant-up-div0"))
    assert registry.primitive_command(run) == recipe.command(folder), "a path is trained there, nothing to ship"
    assert primitive_recipe("models/mine.zip") is None


DEMONSTRATIONS = "sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback"


@pytest.mark.parametrize("name", sorted(read_manifest()))
def test_the_shipped_primitives_were_trained_by_their_recipe(name):
    entry, recipe = read_manifest()[name], find_recipe(name)
    assert recipe is not None
    config = yaml.safe_load((hyperparams_dir() / recipe.config).read_text())[recipe.env_id]
    # RL Zoo trains with --env-kwargs where given, else with the yml entry's env_kwargs
    trained_kwargs = recipe.env_kwargs or config.get("env_kwargs", {})
    assert (entry["env_id"], entry["agent"], entry["env_kwargs"]) == (recipe.env_id, recipe.agent, trained_kwargs)
    assert name.endswith(recipes.SUFFIXES) is (entry["diversity_coef"] == 0.0)
    if name.startswith(("ant0/", "ant1/")):  # the Ant Push sets: each ant's run has its recipe's seed
        assert entry["seed"] == recipe.seed
    # the rule python -m sb3_sbd ship applies (z only where the name has one, the recipe's diversity)
    recipes.check_run(name, entry["env_id"], entry["agent"], entry["diversity_coef"], entry["latent_dim"])
    demonstrations = [c[DEMONSTRATIONS] for c in config["callback"] if isinstance(c, dict) and DEMONSTRATIONS in c]
    assert entry["demonstrations"] == (demonstrations[0] if demonstrations else None)
    assert (recipe.config == DEMOS_CONFIG) is bool(demonstrations)


def test_every_recipe_has_its_env_in_its_config():
    for name, recipe in RECIPES.items():
        assert recipe.env_id in yaml.safe_load((hyperparams_dir() / recipe.config).read_text()), name


def test_recipe_command_trains_by_the_table(monkeypatch, capsys):
    trained: list[list[str]] = []
    monkeypatch.setattr(recipes, "train", trained.append)
    argv = ["train", "jaco/push-left-div0", "-f", "runs/x", "-n", "10", "--hyperparams", "gradient_steps:5"]
    assert recipes.main(argv) == 0
    # the paper's recipe is the default config of --algo sac_sbd: no -conf
    expected = ["--algo", "sac_sbd", "--env", "JacoPush-v0", "--hyperparams", "diversity_coef:0.0"]
    assert trained == [[*expected, "gradient_steps:5", "-f", "runs/x", "--seed", "0", "-n", "10"]]
    assert capsys.readouterr().out.startswith("rl_zoo3 train --algo sac_sbd --env JacoPush-v0 --hyperparams ")
    assert recipes.main(["train", "ant/left"]) == 0
    assert trained[-1][-4:] == ["-f", "logs/primitives/ant-left", "--seed", "0"], "the layout ppo.yml names"
    assert recipes.main(["train", "jaco/fly"]) == 2
    assert "No recipe for 'jaco/fly'" in capsys.readouterr().err
    assert recipes.main([]) == 0
    listing = capsys.readouterr().out
    assert all(f"{name}[-div0|-zfree]" in listing for name in RECIPES)


def test_a_zfree_name_is_its_recipe_without_z(monkeypatch):
    recipe = find_recipe("ant/up-zfree")
    assert (recipe.env_id, recipe.diversity_coef, recipe.latent_dim) == ("AntMoveUp-v0", 0.0, 0)
    assert find_recipe("ant/up-div0").latent_dim is None and find_recipe("ant/up").latent_dim is None
    trained: list[list[str]] = []
    monkeypatch.setattr(recipes, "train", trained.append)
    assert recipes.main(["train", "jaco/push-left-zfree", "-n", "10"]) == 0
    hyperparams = ["--hyperparams", "latent_dim:0", "diversity_coef:0.0"]
    folder = "logs/primitives/jaco-push-left-zfree"
    assert trained == [["--algo", "sac_sbd", "--env", "JacoPush-v0", *hyperparams, "-f", folder, "--seed", "0", "-n", "10"]]
    recipes.check_run("jaco/push-left-zfree", "JacoPush-v0", "left", 0.0, 0)
    with pytest.raises(ValueError, match=r"diversity 0\.0, the run 0\.1"):
        recipes.check_run("jaco/push-left-zfree", "JacoPush-v0", "left", 0.1, 0)


def test_the_second_ants_set_is_the_same_recipe_with_its_own_seed(monkeypatch, capsys):
    assert find_recipe("ant1/up") == dataclasses.replace(find_recipe("ant0/up"), seed=1)
    assert find_recipe("ant1/up-zfree").seed == 1 and find_recipe("ant1/up-zfree").latent_dim == 0
    trained: list[list[str]] = []
    monkeypatch.setattr(recipes, "train", trained.append)
    assert recipes.main(["train", "ant1/left-zfree"]) == 0
    assert recipes.main(["train", "ant1/left", "--seed", "7"]) == 0
    assert [argv[-4:] for argv in trained] == [
        ["-f", "logs/primitives/ant1-left-zfree", "--seed", "1"],
        ["-f", "logs/primitives/ant1-left", "--seed", "7"],
    ]
    assert recipes.main([]) == 0
    assert "ant1/up[-div0|-zfree]" in (listing := capsys.readouterr().out) and "agent ant, seed 1," in listing


def test_method_runner_trains_missing_primitives_by_the_table(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    trained: list[list[str]] = []
    monkeypatch.setattr(methods, "zoo_train", trained.append)
    monkeypatch.setattr(registry, "shipped_primitives", lambda: [])  # as if none were shipped
    monkeypatch.setitem(RECIPES, "ant0/up", PrimitiveRecipe("AntMove-v0", "ant", env_kwargs={"direction": "up"}))
    assert methods.main(["primitives", "modular", "AntPush-v0", "--hyperparams", "gradient_steps:5"]) == 0
    up = trained[0]
    assert up[:4] == ["--algo", "sac_sbd", "--env", "AntMove-v0"] and up[4:6] == ["--env-kwargs", "direction:'up'"]
    assert up[6:10] == ["--hyperparams", "latent_dim:0", "diversity_coef:0.0", "gradient_steps:5"]
    assert up[-4:] == ["-f", "logs/primitives/ant0-up-zfree", "--seed", "0"]
    assert [argv[3] for argv in trained[1:4]] == ["AntMoveDown-v0", "AntMoveLeft-v0", "AntMoveRight-v0"]
    assert [argv[-1] for argv in trained[4:]] == ["1"] * 4, "the second ant's set: its own seed"


def test_recipe_script_trains_through_the_recipe_command(tmp_path):
    """examples/train_primitives.sh asks `python -m sb3_sbd recipes train` (a name without a recipe fails there)."""
    env = {**os.environ, "LOG": str(tmp_path), "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    script = ROOT / "examples" / "train_primitives.sh"
    result = subprocess.run(["bash", str(script), "fly"], env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "fly failed: No recipe for 'jaco/fly'" in result.stderr


@pytest.mark.parametrize(
    ("settings", "expected"),
    [({}, []), ({"STEPS": "30000", "SAVE_FREQ": "5000"}, ["-n", "30000", "--save-freq", "5000"])],
)
def test_recipe_script_takes_the_recipes_budget_unless_told(tmp_path, settings, expected):
    """Without STEPS the run takes the recipe's n_timesteps (300k); CONF comes last, so that rl_zoo3 takes it."""
    stub = tmp_path / "bin" / "python"  # stands in for python: prints the arguments the script gives it
    stub.parent.mkdir()
    stub.write_text('#!/usr/bin/env bash\necho "$@"\n')
    stub.chmod(0o755)
    log = tmp_path / "log"
    env = {**os.environ, **settings, "LOG": str(log), "CONF": "my.yml", "PATH": f"{stub.parent}:{os.environ['PATH']}"}
    env = {key: value for key, value in env.items() if key in settings or key not in ("STEPS", "SAVE_FREQ")}
    script = ROOT / "examples" / "train_primitives.sh"
    result = subprocess.run(["bash", str(script), "push-left-div0"], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    argv = (log / "push-left-div0.log").read_text().split()
    start = ["-m", "sb3_sbd", "recipes", "train", "jaco/push-left-div0", "-f", f"{log}/push-left-div0", "--seed", "0"]
    assert argv == [*start, "--eval-freq", "20000", "--eval-episodes", "10", *expected, "-conf", "my.yml"]
    assert result.stdout.startswith("push-left-div0 done (")
