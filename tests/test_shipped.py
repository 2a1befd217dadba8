"""Shipped primitives: the ship command, the manifest, and loading by name."""

import json
import pathlib
from collections import OrderedDict

import gymnasium as gym
import numpy as np
import pytest
import yaml
from run_folders import checkpoint, zoo_folder
from stable_baselines3.common.monitor import Monitor

import sb3_sbd
from sb3_sbd.composition import shipped
from sb3_sbd.envs.agents import get_agents
from sb3_sbd.experiments.ship import HELD_OUT_PROTOCOL, NO_LATENT, effective_env_kwargs, ship, training_seconds


@pytest.fixture
def zoo_run(tmp_path):
    """A finished RL Zoo run folder of a (barely trained) JacoPick primitive, laid out as rl_zoo3 writes it."""
    return make_zoo_run(tmp_path, diversity_coef=0.01)


def make_zoo_run(tmp_path: pathlib.Path, **kwargs) -> pathlib.Path:
    """The run folder of :func:`zoo_run`, its SACSBD built with ``kwargs``."""
    run_dir = tmp_path / "sac_sbd" / "JacoPick-v0_1"
    (run_dir / "JacoPick-v0").mkdir(parents=True)
    env = Monitor(gym.make("JacoPick-v0"), str(run_dir / "0"))
    model = sb3_sbd.SACSBD("MlpPolicy", env, learning_starts=100, seed=3, **kwargs).learn(150)
    env.close()
    model.save(run_dir / "JacoPick-v0.zip")
    args = {"env": "JacoPick-v0", "seed": 3, "env_kwargs": None, "algo": "sac_sbd"}
    (run_dir / "JacoPick-v0" / "args.yml").write_text(yaml.dump(args))
    return run_dir


def test_training_time_is_the_checkpoints_not_the_runs(tmp_path):
    lines = ['#{"t_start": 0.0, "env_id": "AntMoveUp-v0"}', "r,l,t", "1.0,200,10.0", "1.0,150,20.0", "1.0,200,35.0"]
    (tmp_path / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    assert training_seconds(tmp_path, 200) == 10.0
    assert training_seconds(tmp_path, 300) == 20.0, "the first episode that ends at or after the checkpoint"
    assert training_seconds(tmp_path, 10_000) == 35.0, "past the log's end: the run's time"
    assert training_seconds(tmp_path / "nowhere", 200) is None


def test_training_time_of_a_resumed_run_adds_the_folders_before_it(tmp_path):
    """Up to its last episode before the checkpoint the stopped folder's time counts, then the resumed folder's."""
    first = zoo_folder(tmp_path / "JacoPush-v0_1", [100, 100, 100], env_id="JacoPush-v0")  # ends at t 0, 1, 2
    resumed_from = checkpoint(first / "c.zip", 250)
    second = zoo_folder(tmp_path / "JacoPush-v0_2", [100, 100], resumed_from=resumed_from, env_id="JacoPush-v0")
    assert training_seconds(second, 400) == 1.0 + 1.0, "200 steps (t 1) before the checkpoint at 250, then 150 more"
    assert training_seconds(second, 200) == 1.0, "a target before the checkpoint: the stopped folder's time"
    assert training_seconds(first, 400) == 2.0, "the stopped folder alone: its time"


def test_ship_writes_file_and_manifest(zoo_run, tmp_path, monkeypatch):
    out = tmp_path / "primitives"
    entry = ship(zoo_run, "jaco/pick-right", episodes=2, seed=0, out_dir=out, also_on=[{"arm": "left"}])
    assert entry["env_id"] == "JacoPick-v0" and entry["diversity_coef"] == 0.01 and entry["seed"] == 3
    (left,) = entry["also_evaluated"]
    assert left["env_kwargs"] == {"arm": "left"} and left["eval_episodes"] == 2
    diversity = entry["diversity"]
    assert diversity["n_latents"] == 8 and diversity["n_starts"] == 4 and diversity["seed"] == 0
    assert np.isfinite(diversity["discriminator_bonus"]) and np.isfinite(diversity["readout_nats"])
    assert set(diversity["z_variance_share"]) == {"hand_path", "object_pose"}
    assert entry["steps"] == 150 and entry["eval_episodes"] == 2 and 0.0 <= entry["success_rate"] <= 1.0
    assert entry["training_time_s"] > 0
    assert json.loads((out / "manifest.json").read_text())["jaco/pick-right"] == entry

    monkeypatch.setattr(shipped, "PRIMITIVES_DIR", out)
    monkeypatch.setattr(shipped, "MANIFEST", out / "manifest.json")
    assert shipped.shipped_primitives() == ["jaco/pick-right"]
    primitive = shipped.load_primitive("jaco/pick-right")
    model = sb3_sbd.SACSBD.load(zoo_run / "JacoPick-v0.zip")
    obs, z = model.observation_space.sample(), np.ones(5, dtype=np.float32)
    np.testing.assert_allclose(primitive.act(obs, z), model.predict(obs, state=z, deterministic=True)[0], atol=1e-5)

    (out / "jaco" / "pick-right.npz").write_bytes(b"tampered")
    with pytest.raises(ValueError, match="checksum"):
        shipped.load_primitive("jaco/pick-right")
    with pytest.raises(KeyError, match="No shipped primitive"):
        shipped.load_primitive("jaco/fly")


def test_ship_records_the_env_kwargs_the_run_trained_with(zoo_run, tmp_path):
    # RL Zoo saves a yml entry's env_kwargs (after --env-kwargs replaced them) in config.yml, not in args.yml
    config = OrderedDict([("env_kwargs", {"stability_xy_coef": 0.0})])
    (zoo_run / "JacoPick-v0" / "config.yml").write_text(yaml.dump(config))
    entry = ship(zoo_run, "jaco/x", episodes=1, seed=0, out_dir=tmp_path)
    assert entry["env_kwargs"] == {"stability_xy_coef": 0.0}
    assert effective_env_kwargs({"env_kwargs": {"arm": "right"}}, {}) == {"arm": "right"}
    assert effective_env_kwargs({"env_kwargs": None}, {"env_kwargs": None}) == {}


def test_ship_a_checkpoint_and_record_the_demonstrations(zoo_run, tmp_path):
    model = sb3_sbd.SACSBD.load(zoo_run / "JacoPick-v0.zip")
    model.save(zoo_run / "rl_model_100_steps.zip")
    demos = {"controller": "sb3_sbd.envs.jaco.scripted.ScriptedPick", "episodes": 200, "bc_anchor_steps": 50}
    config = OrderedDict(
        [("callback", [{"sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback": demos}]), ("learning_rate", 3e-5)]
    )
    (zoo_run / "JacoPick-v0" / "config.yml").write_text(yaml.dump(config))  # tagged as RL Zoo writes it
    entry = ship(zoo_run, "jaco/x", episodes=1, seed=0, out_dir=tmp_path, checkpoint="rl_model_100_steps.zip")
    assert entry["checkpoint"] == "rl_model_100_steps.zip" and entry["demonstrations"] == demos
    with pytest.raises(FileNotFoundError, match=r"rl_model_9_steps\.zip is missing; the run's checkpoints"):
        ship(zoo_run, "jaco/x", episodes=1, seed=0, out_dir=tmp_path, checkpoint="rl_model_9_steps.zip")


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("jaco/push-left", "The recipe of jaco/push-left trains on JacoPush-v0 for agent 'left'"),
        ("jaco/pick-right-div0", "The recipe of jaco/pick-right-div0 has diversity 0.0, the run 0.01"),
    ],
)
def test_ship_refuses_a_run_that_is_not_of_the_names_recipe(zoo_run, tmp_path, name, message):
    with pytest.raises(ValueError, match=message):
        ship(zoo_run, name, episodes=1, seed=0, out_dir=tmp_path)
    assert not list(tmp_path.glob("**/*.npz")), "refused before anything was written"


def test_ship_a_primitive_without_z_records_no_diversity(tmp_path):
    run = make_zoo_run(tmp_path, latent_dim=0, diversity_coef=0.0)
    out = tmp_path / "primitives"
    with pytest.raises(ValueError, match=r"pick-right-div0 trains a primitive with a z .*-zfree\), the run has latent_dim 0"):
        ship(run, "jaco/pick-right-div0", episodes=1, seed=0, out_dir=out)
    entry = ship(run, "jaco/pick-right-zfree", episodes=2, seed=0, out_dir=out)
    assert entry["latent_dim"] == 0 and entry["diversity_coef"] == 0.0 and entry["eval_episodes"] == 2
    assert entry["diversity"] == {"measure": NO_LATENT}
    primitive = sb3_sbd.FrozenPrimitive.load(out / "jaco" / "pick-right-zfree.npz")
    model = sb3_sbd.SACSBD.load(run / "JacoPick-v0.zip")
    obs = model.observation_space.sample()
    np.testing.assert_allclose(primitive.act(obs), model.predict(obs, deterministic=True)[0], atol=1e-5)
    with pytest.raises(ValueError, match=r"trains a primitive with no z \(latent_dim 0\), the run has latent_dim 5"):
        ship(make_zoo_run(tmp_path / "with_z", diversity_coef=0.0), "jaco/pick-right-zfree", episodes=1, seed=0, out_dir=out)


def test_unfinished_run_says_so(zoo_run):
    (zoo_run / "JacoPick-v0.zip").unlink()
    with pytest.raises(FileNotFoundError, match="not finished"):
        ship(zoo_run, "x", episodes=1, seed=0, out_dir=zoo_run)
    with pytest.raises(ValueError, match="not an RL Zoo run folder"):
        ship(zoo_run.parent, "x", episodes=1, seed=0, out_dir=zoo_run)


SHIPPED = shipped.shipped_primitives()


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_primitive_loads_and_fits_its_env(name):
    primitive = sb3_sbd.load_primitive(name)
    entry = primitive.metadata["manifest"]
    assert primitive.metadata["env_id"] == entry["env_id"]
    assert primitive.latent_dim == entry["latent_dim"] and primitive.metadata["diversity_coef"] == entry["diversity_coef"]
    assert primitive.metadata["num_timesteps"] == entry["steps"]
    env = gym.make(entry["env_id"], **entry["env_kwargs"])
    (agent,) = get_agents(env)
    assert primitive.observation_space.shape == (agent.obs_dim,) == env.observation_space.shape
    assert primitive.action_space.shape == (agent.action_dim,) == env.action_space.shape
    obs, _ = env.reset(seed=0)
    action = primitive.act(obs, np.zeros(primitive.latent_dim))
    assert env.action_space.contains(action)
    assert pathlib.Path(shipped.primitive_path(name)).stat().st_size < 200_000
    if entry["latent_dim"] == 0:  # trained without z: nothing to measure
        assert entry["diversity"] == {"measure": NO_LATENT}
    elif entry["demonstrations"] is None:  # learned from scratch: shipped with its held-out diversity
        diversity = entry["diversity"]
        assert diversity["measure"] == HELD_OUT_PROTOCOL and diversity["steps"][1] > 0
        features = {"Jaco": {"hand_path", "object_pose"}, "Ant": {"speed_along", "speed_across", "heading"}}
        assert set(diversity["z_variance_share"]) == features["Jaco" if entry["env_id"].startswith("Jaco") else "Ant"]
        assert all(0.0 <= share <= 1.0 for share in diversity["z_variance_share"].values())


#: What the package ships for the paper's Jaco tasks (docs/results.md says how each was trained).
PAPER_PRIMITIVES = ("jaco/pick-right", "jaco/place-center", "jaco/place-towards-arm", "jaco/push-left")


def test_the_jaco_primitives_and_their_diversity_0_twins_are_shipped():
    manifest = shipped.read_manifest()
    for name in PAPER_PRIMITIVES:
        assert manifest[name]["diversity_coef"] == (0.01 if "pick" in name else 0.1), name
        twin = manifest[f"{name}-div0"]
        assert twin["diversity_coef"] == 0.0 and twin["env_id"] == manifest[name]["env_id"], name
        assert twin["demonstrations"] == manifest[name]["demonstrations"], "twins share the recipe but diversity"


def test_the_modular_configs_name_shipped_primitives():
    from sb3_sbd.experiments.registry import TASKS, hyperparams, primitive_available, primitive_paths

    for method in ("modular", "modular-sbd"):
        for task in TASKS:
            assert all(primitive_available(p) for p in primitive_paths(hyperparams(method, task))), (method, task)


def test_shipped_primitives_compose_on_pick_push_place():
    env = sb3_sbd.HierarchicalSkillEnv(
        gym.make("JacoPickPushPlace-v0"),
        {"right": ["jaco/pick-right", "jaco/place-center"], "left": ["jaco/push-left"]},
        skill_interval=1,
    )
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(reward)
        assert len(info["skills"]) == 2 and not terminated and not truncated
