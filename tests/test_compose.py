"""examples/compose.py: options, the missing-primitives message, a small run on a toy task, the default on Jaco."""

from __future__ import annotations

import importlib.util
import os
import pathlib
import subprocess
import sys

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
import pytest
import yaml
from gymnasium import spaces
from stable_baselines3 import PPO
from toy_envs import PointReach

import sb3_sbd
from sb3_sbd.analysis.evaluation import success_curve
from sb3_sbd.composition import FrozenPrimitive
from sb3_sbd.composition.meta_policy import HybridBox, MetaPolicy
from sb3_sbd.experiments import zoo
from sb3_sbd.experiments.recipes import RECIPES, PrimitiveRecipe
from sb3_sbd.experiments.registry import primitive_recipe
from sb3_sbd.sac_sbd import SACSBD

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "examples" / "compose.py"
# The checkout under test first (not an installed copy), then the toy envs.
PYTHONPATH = os.pathsep.join([str(ROOT), str(ROOT / "tests")])
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl", "PYTHONPATH": PYTHONPATH}


def load_compose():
    spec = importlib.util.spec_from_file_location("compose", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["compose"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


compose = load_compose()


def train_primitive(env: gym.Env, path: pathlib.Path, steps: int = 300, diversity_coef: float = 0.1) -> str:
    model = SACSBD("MlpPolicy", env, latent_dim=5, diversity_coef=diversity_coef, learning_starts=100, seed=0, device="cpu")
    model.learn(steps)
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    return str(path)


@pytest.fixture(scope="module")
def toy_primitives(tmp_path_factory) -> list[str]:
    """A SACSBD zip and, as a second skill, the same actor frozen to an .npz."""
    folder = tmp_path_factory.mktemp("toy_primitives")
    zip_path = train_primitive(PointReach(), folder / "reach.zip", steps=200)
    FrozenPrimitive.load(zip_path).save(folder / "reach.npz")
    return [zip_path, str(folder / "reach.npz")]


def test_help_documents_every_option() -> None:
    out = subprocess.run([sys.executable, str(SCRIPT), "--help"], env=ENV, capture_output=True, text=True, check=True).stdout
    actions = [action for action in compose.build_parser()._actions if action.dest != "help"]
    assert len(actions) == 15
    for action in actions:
        assert action.help, action.option_strings
        assert action.option_strings[0] in out
    assert "hyperparams/ppo.yml" in out and "T_low" in out
    assert "(default: None)" not in out and "(default: [])" not in out, "a default said twice, once as None"
    assert "(default: 10000)" in out, "argparse's own defaults stay"


def test_a_misspelt_primitive_names_the_close_shipped_ones(capsys) -> None:
    assert compose.main(["--primitive", "right=jaco/pick", "--primitive", "left=jaco/push-left"]) == 2
    err = capsys.readouterr().err
    assert "No such primitive: jaco/pick (neither a file nor a shipped name)" in err
    assert "jaco/pick: did you mean jaco/pick-right, jaco2/pick-right, jaco/pick-right-div0?" in err
    assert "Shipped: ant/down, " in err and "jaco/push-left-div0" in err


def test_an_agent_without_a_primitive_is_named_with_what_could_serve_it(capsys) -> None:
    assert compose.main(["--primitive", "right=jaco/pick-right"]) == 2
    err = capsys.readouterr().err
    assert "JacoPickPushPlace-v0's agents are right, left; every one needs at least one --primitive" in err
    assert "no primitive for agent left (shipped for it: jaco/push-left, jaco/push-left-div0, jaco2/push-left, " in err
    assert "--allow-other-agents also jaco/pick-right, jaco/pick-right-div0, jaco/place-towards-arm" in err
    assert "Traceback" not in err


def test_a_right_arm_primitive_on_the_left_arm_needs_allow_other_agents(tmp_path, capsys) -> None:
    argv = ["--env", "JacoBarMoving-v0", "--primitive", "right=jaco/pick-right", "--primitive", "left=jaco/pick-right"]
    assert compose.main(argv) == 2
    assert "trained for agent 'right'; give --allow-other-agents" in capsys.readouterr().err
    argv += ["--allow-other-agents", "--timesteps", "20", "--n-steps", "20", "--batch-size", "20", "--eval-episodes", "1"]
    assert compose.main([*argv, "--log-dir", str(tmp_path)]) == 0
    assert "skills {'right': ['pick-right'], 'left': ['pick-right']}" in capsys.readouterr().out


def test_a_wrong_env_id_is_one_line_with_the_close_ids(capsys) -> None:
    assert compose.main(["--env", "JacoPik-v0"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        "--env: Unknown env id 'JacoPik-v0': did you mean JacoPick-v0, JacoPush-v0, JacoPickPushPlace-v0, "
        "JacoBarMoving-v0, JacoPlaceCenter-v0?"
    )


MISSING = 'needs {module}, an optional dependency of sb3-sbd: pip install "sb3-sbd[{extra}]"'


def test_a_missing_plots_extra_is_said_before_training(tmp_path, monkeypatch, capsys, without_modules) -> None:
    monkeypatch.chdir(tmp_path)
    without_modules("pandas")  # the success curve's Monitor reader
    assert compose.main([]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "examples/compose.py (its success curve) " + MISSING.format(module="pandas", extra="plots")
    assert not list(tmp_path.iterdir()), "nothing trained, nothing written"


def test_a_missing_video_extra_is_said_before_training(tmp_path, monkeypatch, capsys, without_modules) -> None:
    monkeypatch.chdir(tmp_path)
    without_modules("imageio_ffmpeg")  # the mp4 writer
    assert compose.main(["--video"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "examples/compose.py --video " + MISSING.format(module="imageio_ffmpeg", extra="video")
    assert not list(tmp_path.iterdir()), "nothing trained, nothing written"


def test_default_without_primitives_says_how_to_make_them(tmp_path, monkeypatch, capsys, without_shipped_ants) -> None:
    monkeypatch.chdir(tmp_path)
    assert compose.main(["--env", "AntPush-v0"]) == 2
    err = capsys.readouterr().err
    assert "needs primitives that do not exist" in err
    assert "rl_zoo3 train --algo sac_sbd --env AntMoveUp-v0 -f logs/primitives/ant0-up --seed 0, then" in err
    assert compose.main(["--env", "AntPush-v0", "--modular"]) == 2
    assert "--hyperparams latent_dim:0 diversity_coef:0.0" in capsys.readouterr().err


def test_missing_primitives_are_made_by_the_recipe_table(tmp_path, monkeypatch, capsys, without_shipped_ants) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(RECIPES, "ant0/up", PrimitiveRecipe("AntMove-v0", "ant", env_kwargs={"direction": "up"}))
    assert compose.main(["--env", "AntPush-v0"]) == 2
    err = capsys.readouterr().err
    assert RECIPES["ant0/up"].command("logs/primitives/ant0-up") in err
    assert "--env AntMove-v0 --env-kwargs" in err and "--env AntMoveUp-v0 -f logs/primitives/ant0-up" not in err


def test_ant_push_composes_the_shipped_primitives(tmp_path, capsys) -> None:
    argv = ["--env", "AntPush-v0", "--timesteps", "40", "--n-steps", "40", "--batch-size", "40", "--eval-episodes", "1"]
    argv += ["--log-dir", str(tmp_path)]
    assert compose.main(argv) == 0
    out = capsys.readouterr().out
    skills = ["up", "down", "left", "right"]
    assert f"Modular-SBD on AntPush-v0: skills {dict(ant0=skills, ant1=skills)}, T_low = 5, 40 meta steps" in out
    assert "success rate:" in out and (tmp_path / "meta_policy.npz").is_file()


@pytest.mark.parametrize("modular", [False, True])
def test_small_run_on_a_toy_task(tmp_path, toy_primitives, capsys, modular) -> None:
    reach, reach2 = toy_primitives
    argv = ["--env", "toy_envs:TwoPointReach-v0", "--primitive", f"a={reach}", "--primitive", f"a={reach2}"]
    argv += ["--primitive", f"b={reach}", "--timesteps", "256", "--n-steps", "128", "--eval-episodes", "3"]
    argv += ["--skill-interval", "2", "--log-dir", str(tmp_path), "--video"]
    assert compose.main(argv + (["--modular"] if modular else [])) == 0
    out = capsys.readouterr().out
    assert "success rate:" in out and "(3 episodes)" in out
    assert "  training: 256/256 steps, " in out, "progress while it trains"
    made = ", ".join(
        str(tmp_path / name) for name in ("meta_policy.zip", "meta_policy.npz", "success_curve.png", "episode.mp4")
    )
    assert f"made: {made}" in out
    meta = sb3_sbd.load_meta_policy(tmp_path / "meta_policy.npz")
    assert meta.obs_mean is not None and meta.clip_obs == 5.0  # the yml's normalisation of the meta input
    assert meta.metadata["method"] == ("Modular" if modular else "Modular-SBD")
    model = PPO.load(tmp_path / "meta_policy.zip", device="cpu")
    assert isinstance(model.policy, MetaPolicy)
    assert model.action_space.shape == ((2,) if modular else (2 + 2 * 5,))
    assert (tmp_path / "success_curve.png").read_bytes()[:4] == b"\x89PNG"
    frames = iio.imread(tmp_path / "episode.mp4")
    fps = round(gym.make("toy_envs:TwoPointReach-v0").metadata.get("render_fps", 30) / 5)
    assert f"21 frames, one per env step, at {fps} fps: 0.2 of real time" in out
    # reset frame + 20 env steps (not 10 meta steps), then the last frame held for a second
    assert frames.shape[0] == 21 + fps and frames.shape[-1] == 3
    assert np.any(frames != frames[0])


@pytest.mark.slow
def test_default_run_on_jaco(tmp_path, monkeypatch, capsys) -> None:
    """The no-argument default, with primitives trained for a few hundred steps at the default paths."""
    monkeypatch.chdir(tmp_path)
    primitives, _ = compose.task_defaults("JacoPickPushPlace-v0", modular=False)
    for path in {path for paths in primitives.values() for path in paths}:
        if compose.primitive_available(path):
            continue  # a shipped primitive
        recipe, _ = primitive_recipe(path)
        train_primitive(gym.make(recipe.env_id, **recipe.env_kwargs), tmp_path / path)
    assert compose.main(["--timesteps", "2048", "--eval-episodes", "2", "--video"]) == 0
    log_dir = tmp_path / "logs" / "compose" / "JacoPickPushPlace-v0_Modular-SBD_seed0"
    assert (log_dir / "meta_policy.zip").is_file() and (log_dir / "episode.mp4").is_file()
    assert "success rate:" in capsys.readouterr().out


def test_zoo_config_matches_the_paper_and_the_example() -> None:
    from rl_zoo3.utils import get_class_by_name, get_wrapper_class

    for name, modular in (("ppo.yml", False), ("ppo_modular.yml", True)):
        config = yaml.safe_load((ROOT / "hyperparams" / name).read_text())
        assert set(compose.TASKS) <= set(config)
        for env_id in compose.TASKS:
            params = config[env_id]
            assert get_class_by_name(params["policy"]) is MetaPolicy
            assert params["learning_rate"] == 3e-4 and params["clip_range"] == 0.2 and params["gae_lambda"] == 0.95
            assert params["gamma"] == 0.99 and params["vf_coef"] == 0.5
            # AntPush: the reference's sign, the entropy term added to the loss (tests/test_meta_reference.py)
            assert params["ent_coef"] == (-1e-4 if env_id == "AntPush-v0" else 1e-4)
            assert params["normalize"] == {"norm_obs": True, "norm_reward": False, "clip_obs": 5.0}
            assert eval(params["monitor_kwargs"]) == {"info_keywords": ("is_success",)}
            hierarchical = params["env_wrapper"][0]["sb3_sbd.composition.HierarchicalSkillEnv"]
            assert compose.task_defaults(env_id, modular) == (hierarchical["primitives"], hierarchical["skill_interval"])
            assert hierarchical["skill_interval"] == (5 if env_id.startswith("Ant") else 1)  # the paper's T_low
            # the reference's schedule: a rollout of 1000 env steps, about 50 minibatches of about 256 per update
            assert params["n_steps"] * hierarchical["skill_interval"] == 1000
            minibatches = params["n_epochs"] * -(-params["n_steps"] // params["batch_size"])
            assert 48 <= minibatches <= 52 and 200 <= params["batch_size"] <= 256
            assert hierarchical.get("behavior", True) is not modular
            assert (len(params["env_wrapper"]) == 1) is modular  # FlatHybridAction for Modular-SBD only
            assert callable(get_wrapper_class(params))
            # the example trains what the entry does, the reference's settings of the AntPush entries included
            settings = compose.ppo_settings(env_id, modular)
            assert settings["ent_coef"] == params["ent_coef"]
            assert settings.get("normalize_advantage", True) is params.get("normalize_advantage", True)
            assert ("policy_kwargs" in settings) is ("policy_kwargs" in params)
            assert compose.env_options(env_id, modular) == {
                key: hierarchical[key] for key in ("latent_bound", "timeout_as_terminal") if key in hierarchical
            }
            assert bool(compose.training_callbacks(env_id, modular)) is (env_id == "AntPush-v0")


@pytest.mark.parametrize("modular", [False, True])
@pytest.mark.parametrize("process", ["this", pytest.param("own", marks=pytest.mark.slow)])
def test_rl_zoo_trains_the_meta_policy(tmp_path, toy_primitives, modular, process, monkeypatch) -> None:
    """
    `rl_zoo3 train --algo ppo` with the hierarchical env as env_wrapper and MetaPolicy as policy: in this process
    (sb3_sbd.experiments.zoo.train) and, slow, as the command line in a process of its own.
    """
    reach, reach2 = toy_primitives
    params = yaml.safe_load((ROOT / "hyperparams" / ("ppo_modular.yml" if modular else "ppo.yml")).read_text())["AntPush-v0"]
    params["env_wrapper"][0]["sb3_sbd.composition.HierarchicalSkillEnv"].update(
        primitives={"a": [reach, reach2], "b": [reach]}, skill_interval=2
    )
    (tmp_path / "ppo.yml").write_text(yaml.safe_dump({"TwoPointReach-v0": params}))
    argv = ["--algo", "ppo", "--env", "TwoPointReach-v0", "--gym-packages", "toy_envs", "-conf", "ppo.yml", "-n", "256"]
    argv += ["-f", "logs", "--eval-freq", "-1", "--hyperparams", "n_steps:128", "batch_size:128", "--seed", "0"]
    if process == "this":
        monkeypatch.chdir(tmp_path)
        zoo.train(argv)
    else:
        zoo_cli = [sys.executable, "-m", "rl_zoo3.cli", "train", *argv]
        result = subprocess.run(zoo_cli, cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "ppo" / "TwoPointReach-v0_1"
    model = PPO.load(run_dir / "TwoPointReach-v0.zip", device="cpu")
    assert isinstance(model.policy, MetaPolicy)
    assert isinstance(model.action_space, spaces.MultiDiscrete if modular else HybridBox)
    steps, success = success_curve(run_dir, window=10)
    assert steps[-1] >= 256 and len(steps) == len(success)  # env steps (T_low = 2), is_success recorded
