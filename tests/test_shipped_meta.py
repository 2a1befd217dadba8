"""Shipped meta policies: ship_meta of an RL Zoo run, the manifest, the composed env, and the one-line evaluation."""

from __future__ import annotations

import json
import pathlib
import pickle
import shutil
from collections.abc import Iterator

import numpy as np
import pytest
import yaml
from run_folders import checkpoint, zoo_folder
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import sb3_sbd
from sb3_sbd.analysis.evaluation import bernoulli_std
from sb3_sbd.common.safe_yaml import load_yaml
from sb3_sbd.composition import shipped
from sb3_sbd.experiments import cli, shipped_meta, zoo
from sb3_sbd.experiments.registry import METHODS, TASKS, hierarchical_kwargs, hyperparams, load_meta_run
from sb3_sbd.experiments.ship_meta import env_steps, ship_meta

TASK, METHOD, SEED = "JacoBarMoving-v0", "modular-sbd", 3
EVAL_SEED, EVAL_EPISODES = 5, 2


@pytest.fixture(scope="module")
def meta_run(tmp_path_factory) -> pathlib.Path:
    """A finished RL Zoo run of Modular-SBD on Bar-Moving (the package's entry, shipped primitives), 128 meta steps."""
    logs = tmp_path_factory.mktemp("logs")
    argv = ["--algo", "ppo", "--env", TASK, "-conf", str(METHODS[METHOD].config_path), "-n", "128", "-f", str(logs)]
    argv += ["--eval-freq", "-1", "--seed", str(SEED), "--verbose", "0"]
    zoo.train([*argv, "--hyperparams", "n_steps:64", "batch_size:32", "n_epochs:2"])
    return logs / "ppo" / f"{TASK}_1"


@pytest.fixture(scope="module")
def shipped_dir(meta_run, tmp_path_factory) -> pathlib.Path:
    out = tmp_path_factory.mktemp("meta")
    ship_meta(meta_run, episodes=EVAL_EPISODES, seed=EVAL_SEED, out_dir=out)
    return out


@pytest.fixture
def installed(shipped_dir, monkeypatch) -> Iterator[pathlib.Path]:
    """The shipped folder as the package's assets."""
    monkeypatch.setattr(shipped_meta, "META_DIR", shipped_dir)
    yield shipped_dir


def copy_run(run: pathlib.Path, tmp_path: pathlib.Path) -> pathlib.Path:
    return pathlib.Path(shutil.copytree(run, tmp_path / "ppo" / run.name))


def test_manifest_entry_matches_the_file_and_the_run(meta_run, shipped_dir) -> None:
    entry = json.loads((shipped_dir / "manifest.json").read_text())["jaco-bar-moving/modular-sbd"]
    path = shipped_dir / "jaco-bar-moving" / "modular-sbd.npz"
    assert entry["file"] == "jaco-bar-moving/modular-sbd.npz" and entry["sha256"] == shipped.file_sha256(path)
    assert path.stat().st_size < 100_000
    assert (entry["task"], entry["method"], entry["seed"], entry["checkpoint"]) == (TASK, METHOD, SEED, f"{TASK}.zip")
    assert entry["num_timesteps"] == 128 and entry["env_steps"] == 128 and entry["skill_interval"] == 1
    package = hierarchical_kwargs(hyperparams(METHOD, TASK))
    arm = ["jaco2/pick-right", "jaco2/place-towards-arm"]
    assert entry["primitives"] == package["primitives"] == {"right": arm, "left": arm}
    primitives = shipped.read_manifest()
    assert entry["primitives_sha256"] == {name: primitives[name]["sha256"] for name in package["primitives"]["right"]}
    assert entry["eval_episodes"] == EVAL_EPISODES and entry["eval_seed"] == EVAL_SEED
    assert entry["success_rate"] in (0.0, 0.5, 1.0) and entry["success_std"] == bernoulli_std([entry["success_rate"]])
    policy = sb3_sbd.load_meta_policy(path)
    assert policy.metadata == {k: entry[k] for k in policy.metadata}  # the file keeps the run's facts too
    assert policy.metadata["task"] == TASK and "source" not in policy.metadata


def test_shipped_policy_acts_as_the_runs_model(meta_run, installed) -> None:
    meta = sb3_sbd.load_shipped_meta_policy(TASK, METHOD)
    assert meta.metadata["manifest"]["sha256"] == shipped.file_sha256(installed / "jaco-bar-moving" / "modular-sbd.npz")
    model = PPO.load(meta_run / f"{TASK}.zip", device="cpu")
    with (meta_run / TASK / "vecnormalize.pkl").open("rb") as f:
        vec_normalize = pickle.load(f)
    env = sb3_sbd.make_composed_env(TASK, METHOD, meta)
    env.action_space.seed(0)
    raw = [env.reset(seed=seed)[0] for seed in range(4)]
    for _ in range(8):
        raw.append(env.step(env.action_space.sample())[0])
    raw = np.stack(raw)
    expected, _ = model.predict(vec_normalize.normalize_obs(raw), deterministic=True)
    actual, _ = meta.predict(raw)
    np.testing.assert_array_equal(actual[:, :2], expected[:, :2])  # the skill of each arm exactly
    np.testing.assert_allclose(actual[:, 2:], expected[:, 2:], atol=1e-5)


def test_evaluate_shipped_meta_is_reproducible(installed) -> None:
    entry = shipped_meta.read_meta_manifest()["jaco-bar-moving/modular-sbd"]
    at_shipping = sb3_sbd.evaluate_shipped_meta(TASK, METHOD, n_eval_episodes=EVAL_EPISODES, seed=EVAL_SEED)
    assert at_shipping.n_episodes == EVAL_EPISODES and at_shipping.mean == entry["success_rate"]
    first = sb3_sbd.evaluate_shipped_meta(TASK, METHOD, n_eval_episodes=EVAL_EPISODES, seed=11)
    again = sb3_sbd.evaluate_shipped_meta(TASK, METHOD, n_eval_episodes=EVAL_EPISODES, seed=11)
    np.testing.assert_array_equal(first.returns, again.returns)
    np.testing.assert_array_equal(first.successes, again.successes)
    assert not np.array_equal(first.returns, at_shipping.returns), "another seed, other start states"
    assert sb3_sbd.shipped_meta_policies() == [(TASK, METHOD)]


def test_tampered_file_is_refused(shipped_dir, tmp_path, monkeypatch) -> None:
    folder = pathlib.Path(shutil.copytree(shipped_dir, tmp_path / "meta"))
    monkeypatch.setattr(shipped_meta, "META_DIR", folder)
    path = folder / "jaco-bar-moving" / "modular-sbd.npz"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"modular-sbd\.npz does not match its manifest entry \(checksum differs\)"):
        sb3_sbd.evaluate_shipped_meta(TASK, METHOD, n_eval_episodes=1)
    path.unlink()
    with pytest.raises(FileNotFoundError, match="is listed in the manifest but"):
        sb3_sbd.load_shipped_meta_policy(TASK, METHOD)


def test_unknown_or_unshipped_pairs_list_what_is_shipped(installed) -> None:
    with pytest.raises(KeyError, match=f"No meta policy of Modular on {TASK} is shipped; shipped: {TASK} modular-sbd"):
        sb3_sbd.load_shipped_meta_policy(TASK, "modular")
    with pytest.raises(ValueError, match="'rl-sbd' trains no meta policy over primitives; the methods that do: modular, mod"):
        sb3_sbd.evaluate_shipped_meta(TASK, "rl-sbd")
    with pytest.raises(ValueError, match="Unknown task 'JacoBarMoving-v1'"):
        sb3_sbd.load_shipped_meta_policy("JacoBarMoving-v1", METHOD)
    with pytest.raises(ValueError, match="Unknown method 'sbd'"):
        sb3_sbd.load_shipped_meta_policy(TASK, "sbd")


def test_an_env_that_does_not_fit_the_policy_is_refused(installed) -> None:
    meta = sb3_sbd.load_shipped_meta_policy(TASK, METHOD)
    with pytest.raises(ValueError, match=r"action skill_counts \(2, 2\) \(policy\) vs \(2, 1\) \(env\)"):
        sb3_sbd.make_composed_env("JacoPickPushPlace-v0", METHOD, meta)
    with pytest.raises(ValueError, match=r"action space HybridBox\(.*\) \(policy\) vs MultiDiscrete\(\[2 2\]\) \(env\)"):
        sb3_sbd.make_composed_env(TASK, "modular", meta)
    meta.metadata["primitives_sha256"]["jaco2/place-towards-arm"] = "0" * 64  # as if the primitive had been reshipped
    with pytest.raises(ValueError, match="primitive jaco2/place-towards-arm is not the file the policy was trained with"):
        sb3_sbd.make_composed_env(TASK, METHOD, meta)


def test_unfinished_runs_are_refused(meta_run, tmp_path) -> None:
    run = copy_run(meta_run, tmp_path)
    model = PPO.load(run / f"{TASK}.zip", device="cpu")
    model._total_timesteps = 1000  # as RL Zoo saves a run stopped with Ctrl-C at 128 of 1000 steps
    model.save(run / f"{TASK}.zip")
    out = tmp_path / "out"
    with pytest.raises(ValueError, match="stopped at 128 of 1000 steps: the run was interrupted"):
        ship_meta(run, episodes=1, out_dir=out)
    assert not out.exists(), "refused before anything was written"
    (run / f"{TASK}.zip").unlink()
    with pytest.raises(FileNotFoundError, match="the run has not finished"):
        ship_meta(run, episodes=1, out_dir=out)


def test_a_run_of_another_env_is_refused(meta_run, tmp_path) -> None:
    run = copy_run(meta_run, tmp_path)
    config = load_yaml(run / TASK / "config.yml")
    config["env_wrapper"][0]["sb3_sbd.composition.HierarchicalSkillEnv"]["skill_interval"] = 2
    (run / TASK / "config.yml").write_text(yaml.safe_dump(config))
    with pytest.raises(ValueError, match=f"which is not the entry of {TASK} in ppo_modular.yml, ppo.yml"):
        ship_meta(run, episodes=1, out_dir=tmp_path / "out")


def test_a_checkpoint_is_frozen_with_its_own_statistics(meta_run, tmp_path) -> None:
    run = copy_run(meta_run, tmp_path)
    stats = run / "checkpoint_128_steps.vecnormalize.pkl"
    with stats.open("rb") as f:
        obs_rms = pickle.load(f).obs_rms
    obs_rms.mean = obs_rms.mean + 1.0  # statistics of their own, as a checkpoint taken earlier has
    vec_normalize = VecNormalize(DummyVecEnv([lambda: sb3_sbd.make_composed_env(TASK, METHOD)]), norm_reward=False)
    vec_normalize.obs_rms = obs_rms
    vec_normalize.save(stats)
    _, _, final = load_meta_run(run)
    _, _, checkpoint = load_meta_run(run, "checkpoint_128_steps.zip")
    assert checkpoint.obs_mean is not None and final.obs_mean is not None
    np.testing.assert_allclose(checkpoint.obs_mean, final.obs_mean + 1.0)


def test_the_commands(meta_run, tmp_path, monkeypatch, capsys) -> None:
    out = tmp_path / "meta"
    assert cli.main(["ship_meta", str(meta_run), "--episodes", "1", "--seed", "9", "--out", str(out)]) == 0
    entry = shipped_meta.read_meta_manifest(out / "manifest.json")["jaco-bar-moving/modular-sbd"]
    shipped_line = f"success {entry['success_rate']:.3f} +- 0.000 over 1 episodes (seed 9); run seed 3, 128 meta steps"
    assert shipped_line in capsys.readouterr().out
    monkeypatch.setattr(shipped_meta, "META_DIR", out)
    assert cli.main(["evaluate_meta", TASK, METHOD, "--episodes", "1", "--seed", "9"]) == 0
    printed = capsys.readouterr().out
    assert f"{TASK}, Modular-SBD: {entry['success_rate']:.3f} +- 0.000 over 1 episodes, seed 9" in printed
    assert f"shipped: {entry['success_rate']:.3f} +- 0.000 over 1 episodes, seed 9 (run seed 3, 128 meta steps)" in printed
    assert cli.main(["evaluate_meta", "AntPush-v0", "modular"]) == 2
    assert f"No meta policy of Modular on AntPush-v0 is shipped; shipped: {TASK} modular-sbd" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert cli.main(["ship_meta", str(tmp_path / "empty")]) == 2
    assert "is not an RL Zoo run folder" in capsys.readouterr().err


def test_env_steps_count_the_intervals_that_episodes_cut_short(tmp_path) -> None:
    lines = ["#" + json.dumps({"t_start": 0.0, "env_id": "AntPush-v0"}), "r,l,t", "1.0,200,1.0", "1.0,13,2.0"]
    (tmp_path / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "1.monitor.csv").write_text("\n".join([*lines[:2], "0.0,7,3.0"]) + "\n")
    # 100 meta steps of 5 env steps, less 2 (13 = 2 x 5 + 3) and 3 (7 = 5 + 2) that the ends of episodes cut off
    assert env_steps(tmp_path, 100, 5) == 495
    assert env_steps(tmp_path, 100, 1) == 100


def test_env_steps_of_a_resumed_run_count_the_folders_before_it(tmp_path) -> None:
    """The episodes a run took before its checkpoint are in the folder it resumed from, the later ones taken again."""
    config = {"env_wrapper": [{"sb3_sbd.composition.HierarchicalSkillEnv": {"skill_interval": 5}}]}
    # 40 + 3 + 2 meta steps end at the checkpoint (45); the episode of 52 env steps ended after it
    first = zoo_folder(tmp_path / "AntPush-v0_1", [200, 13, 7, 52], config=config)
    second = zoo_folder(tmp_path / "AntPush-v0_2", [9], resumed_from=checkpoint(first / "c.zip", 45), config=config)
    # 50 meta steps of 5 env steps, less 2 (13), 3 (7) and 1 (9) that the ends of episodes cut off
    assert env_steps(second, 50, 5) == 244


def test_task_slugs_are_distinct_and_readable() -> None:
    slugs = [shipped_meta.task_slug(task) for task in TASKS]
    assert slugs == ["jaco-pick-push-place", "jaco-bar-moving", "ant-push"]


def test_every_meta_policy_the_package_ships_fits_its_env() -> None:
    """The package's own manifest (no policy is shipped until a method has been trained): each entry loads and fits."""
    manifest = shipped_meta.read_meta_manifest()
    for key, entry in manifest.items():
        assert key == shipped_meta.meta_key(entry["task"], entry["method"]) == entry["file"].removesuffix(".npz")
        policy = sb3_sbd.load_shipped_meta_policy(entry["task"], entry["method"])
        assert policy.metadata["num_timesteps"] == entry["num_timesteps"]
        env = sb3_sbd.make_composed_env(entry["task"], entry["method"], policy)  # raises where the spaces do not fit
        # the primitives it was trained with, whichever the yml composes today (the jaco/ set's policies, jaco2/ there)
        agents, skills = env.get_wrapper_attr("agents"), env.get_wrapper_attr("skills")
        for agent, primitives in zip(agents, skills, strict=True):
            names = entry["primitives"][agent.name]
            expected = [shipped.load_primitive(name).weights for name in names]
            for ours, theirs in zip(primitives, expected, strict=True):
                np.testing.assert_array_equal(ours.weights[0][0], theirs[0][0])
    assert sorted((e["task"], e["method"]) for e in manifest.values()) == sb3_sbd.shipped_meta_policies()
