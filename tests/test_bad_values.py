"""No silent wrong results: NaN, infinite or fractional values, misplaced primitives and unfinished runs are refused."""

from __future__ import annotations

import importlib
import json
import pathlib
import warnings

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv
from toy_envs import PointReach, Poisoned, StopAt, TwoPointReach

from sb3_sbd import SACSBD, FrozenPrimitive, HierarchicalSkillEnv
from sb3_sbd.analysis.evaluation import evaluate_success
from sb3_sbd.common.latent_env import LatentVecEnv
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition import FlatHybridAction
from sb3_sbd.composition.frozen import InputNormalization
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy, load_meta_policy
from sb3_sbd.envs.ant.move import AntMoveEnv
from sb3_sbd.envs.ant.push import AntPushEnv
from sb3_sbd.envs.jaco.pick import JacoPickEnv
from sb3_sbd.experiments.registry import load_meta_run
from sb3_sbd.experiments.ship import ship
from sb3_sbd.experiments.zoo import read_run
from sb3_sbd.sac_sbd.sac_sbd import TrainingDivergedError


@pytest.mark.parametrize(("what", "value"), [("obs", np.nan), ("obs", np.inf), ("reward", np.nan), ("reward", -np.inf)])
def test_latent_wrapper_refuses_non_finite_env_output(what, value):
    env = LatentVecEnv(DummyVecEnv([lambda: Poisoned(what, value)]), latent_dim=2, seed=0)
    env.reset()
    for _ in range(2):
        env.step(np.zeros((1, 2), dtype=np.float32))
    label = "observation" if what == "obs" else "reward"
    with pytest.raises(ValueError, match=rf"NaN or infinite {label} from step\(\) \(env index \[0\]\)"):
        env.step(np.zeros((1, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="NaN or infinite"):
        SACSBD("MlpPolicy", Poisoned(what, value), latent_dim=2, learning_starts=10).learn(20)


def primitive(weight: float = 0.0, low: float = -1.0, obs_low: float = -2.0, agent: str | None = None) -> FrozenPrimitive:
    """A linear primitive of TwoPointReach's agents (gymnasium's Box itself refuses NaN bounds)."""
    return FrozenPrimitive(
        [(np.full((2, 6), weight), np.zeros(2))],
        spaces.Box(obs_low, 2, (4,), dtype=np.float32),
        spaces.Box(low, 1, (2,), dtype=np.float32),
        latent_dim=2,
        metadata={"agent": agent} if agent else None,
    )


def test_primitive_refuses_non_finite_weights_and_bounds(tmp_path):
    with pytest.raises(ValueError, match="layer 0 of its actor holds NaN or infinite weights"):
        primitive(weight=np.nan)
    with pytest.raises(ValueError, match="action space bounds must be finite"):
        primitive(low=-np.inf)
    assert primitive(obs_low=-np.inf).obs_dim == 4, "unbounded observations are fine"
    path = tmp_path / "p.npz"
    primitive().save(path)
    with np.load(path) as archive:
        arrays = dict(archive)
    arrays["w0"][0, 0] = np.inf
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=r"p\.npz: layer 0 of its actor holds NaN or infinite weights"):
        FrozenPrimitive.load(path)


def test_hierarchical_env_refuses_nan_z_and_non_integer_skills():
    env = HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(), primitive()], "b": [primitive()]})
    env.reset(seed=0)
    z = np.zeros((2, 2), dtype=np.float32)
    env.step({"skill": np.array([1, 0]), "z": z})
    env.step({"skill": np.array([1.0, 0.0]), "z": z})  # integral floats are indices
    for skill in ([np.nan, 0], [1.5, 0], [np.inf, 0]):
        with pytest.raises(ValueError, match="Skill indices must be integers"):
            env.step({"skill": np.array(skill), "z": z})
    with pytest.raises(ValueError, match="behavior embeddings z of the meta action hold NaN"):
        env.step({"skill": np.array([1, 0]), "z": np.full((2, 2), np.nan, dtype=np.float32)})
    flat = FlatHybridAction(env)
    with pytest.raises(ValueError, match="flat meta action holds NaN"):
        flat.step(np.array([np.nan, 0, 0, 0, 0, 0], dtype=np.float32))


def test_primitive_of_another_agent_is_refused_unless_asked_for():
    with pytest.raises(ValueError, match="trained for agent 'b'; pass allow_other_agents=True"):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="b")], "b": [primitive(agent="b")]})
    HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="b")], "b": [primitive()]}, allow_other_agents=True)
    # an agent the env does not have (a single-ant primitive in a two-ant env) fits any agent
    HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="ant")], "b": [primitive(agent="ant")]})


def test_shipped_left_arm_primitive_is_refused_on_the_right_arm():
    with pytest.raises(ValueError, match="Agent 'right', skill 0 \\(push-left\\): the primitive was trained for agent 'left'"):
        HierarchicalSkillEnv(gym.make("JacoPickPushPlace-v0"), {"right": ["jaco/push-left"], "left": ["jaco/push-left"]})


@pytest.mark.parametrize("coef", ["0.1", None, [0.1], True])
def test_diversity_coef_of_the_wrong_type(coef):
    with pytest.raises(ValueError, match="diversity_coef must be a"):
        SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=coef)


def test_interrupted_run_is_refused_by_ship_and_the_methods(tmp_path):
    """A final model short of its target (RL Zoo saves one on Ctrl-C) is no finished run."""
    run = tmp_path / "sac_sbd" / "PointReach-v0_1"
    (run / "PointReach-v0").mkdir(parents=True)
    (run / "PointReach-v0" / "args.yml").write_text(yaml.dump({"env": "PointReach-v0", "seed": 0}))
    model = SACSBD("MlpPolicy", PointReach(), latent_dim=2, learning_starts=10, batch_size=16)
    model.learn(100, callback=StopAt(30))
    model.save(run / "PointReach-v0.zip")
    found = read_run(run)
    assert (found.reached, found.target, found.finished) == (30, 100, False)
    for refuse in (lambda: ship(run, "toy/x", 1, 0, tmp_path / "out"), lambda: load_meta_run(run)):
        with pytest.raises(ValueError, match="stopped at 30 of 100 steps: the run was interrupted"):
            refuse()
    entry = ship(run, "toy/x", 1, 0, tmp_path / "out", checkpoint="PointReach-v0.zip")  # named: shipped as it is
    assert entry["steps"] == 30 and entry["agent"] is None


def normalized_primitive() -> FrozenPrimitive:
    """A primitive of TwoPointReach's agents with input normalisation (6 inputs: obs 4 + z 2)."""
    return FrozenPrimitive(
        [(np.full((3, 6), 0.1), np.zeros(3)), (np.full((2, 3), 0.1), np.zeros(2))],
        spaces.Box(-2, 2, (4,), dtype=np.float32),
        spaces.Box(-1, 1, (2,), dtype=np.float32),
        latent_dim=2,
        normalization=InputNormalization(np.zeros(6), np.ones(6)),
    )


def rewritten_npz(tmp_path, arrays: dict | None = None, header: dict | None = None, drop: str | None = None):
    """The file of :func:`normalized_primitive`, some of its arrays or header fields replaced."""
    path = tmp_path / "p.npz"
    normalized_primitive().save(path)
    with np.load(path) as archive:
        content = dict(archive)
    content.update(arrays or {})
    content["header"] = np.array(json.dumps({**json.loads(str(content["header"])), **(header or {})}))
    content.pop(drop, None)
    np.savez(path, **content)
    return path


@pytest.mark.parametrize(
    ("arrays", "header", "message"),
    [
        ({"norm_mean": np.array([np.nan, 0, 0, 0, 0, 0])}, None, r"norm_mean \(the normalisation's mean\) holds NaN"),
        ({"norm_std": np.zeros(6)}, None, r"norm_std \(the normalisation's standard deviation\) must be > 0"),
        ({"norm_std": np.full(6, -1.0)}, None, "norm_std .* must be > 0, but holds -1"),
        ({"norm_std": np.full(6, np.inf)}, None, "norm_std .* holds infinite values"),
        ({"norm_std": np.ones(1)}, None, r"norm_std .* has shape \(1,\), expected \(6,\)"),
        ({"norm_mean": np.zeros(1), "norm_std": np.ones(1)}, None, r"statistics of shape \(1,\) for an input of 6"),
        (None, {"normalization": {"obs_clip": float("nan"), "normalized_clip": 5.0}}, "obs_clip must be a number > 0"),
        (None, {"normalization": {"obs_clip": 200.0, "normalized_clip": -1}}, "normalized_clip must be a number > 0"),
        ({"b0": np.zeros(1)}, None, r"the bias of layer 0 of its actor has shape \(1,\), expected \(3,\)"),
        ({"w1": np.zeros((2, 4))}, None, "layer 1 of its actor takes 4 inputs, but layer 0 gives 3"),
        (None, {"n_layers": 0}, "its header's n_layers must be a positive integer"),
        (None, {"n_layers": 3}, r"it lacks the entries \['w2', 'b2'\]"),
        (None, {"latent_dim": 10**12}, "latent_dim must be an integer >= 0 and at most 1024"),
        (None, {"latent_dim": -1}, "latent_dim must be an integer >= 0 and at most 1024"),
    ],
)
def test_primitive_file_values_are_checked(tmp_path, arrays, header, message):
    path = rewritten_npz(tmp_path, arrays, header)
    with pytest.raises(ValueError, match=message) as error:
        FrozenPrimitive.load(path)
    assert str(error.value).startswith(f"{path}: ")


def test_primitive_file_without_a_bias_names_it(tmp_path):
    with pytest.raises(ValueError, match=r"p\.npz: it lacks the entries \['b1'\]"):
        FrozenPrimitive.load(rewritten_npz(tmp_path, drop="b1"))
    assert FrozenPrimitive.load(rewritten_npz(tmp_path)).act(np.zeros(4), np.zeros(2)).shape == (2,)


def test_primitive_zip_without_a_bias_names_it(tmp_path):
    model = SACSBD("MlpPolicy", PointReach(), latent_dim=2, policy_kwargs=dict(net_arch=[8]))
    state = model.policy.state_dict()
    del state["actor.mu.bias"]
    with pytest.raises(ValueError, match=r"the policy state dict lacks \['actor\.mu\.bias'\]"):
        FrozenPrimitive.from_state_dict(state, model.observation_space, model.action_space, 2)


def test_act_refuses_observations_and_z_of_the_wrong_size():
    p = primitive()
    for obs, z in ((np.zeros(4), np.zeros(3)), (np.zeros(3), np.zeros(2)), (np.zeros(4), np.zeros((2, 2)))):
        with pytest.raises(ValueError, match=r"act\(\) got obs of shape .* expected \(4,\) and \(2,\)"):
            p.act(obs, z)
    assert p.act(np.zeros((3, 4)), np.zeros((3, 2))).shape == (3, 2)


def meta_file(tmp_path, **replace) -> pathlib.Path:
    """A small meta policy of two agents (skills 2 and 1, z of 2), with normalisation, its arrays replaced."""
    weights = [(np.full((4, 8), 0.1, dtype=np.float32), np.zeros(4, dtype=np.float32))]
    weights.append((np.full((7, 4), 0.1, dtype=np.float32), np.zeros(7, dtype=np.float32)))
    meta = FrozenMetaPolicy(weights, "ReLU", spaces.Box(-np.inf, np.inf, (8,)), HybridBox([2, 1], 2), np.zeros(8), np.ones(8))
    path = tmp_path / "meta.npz"
    meta.save(path)
    with np.load(path) as archive:
        content = {**dict(archive), **replace}
    np.savez(path, **content)
    return path


@pytest.mark.parametrize(
    ("replace", "message"),
    [
        ({"w0": np.full((4, 8), np.nan, dtype=np.float32)}, r"the weight of layer 0 \(w0\) holds NaN"),
        ({"b1": np.array([0, 0, 0, 0, 0, 0, np.inf], dtype=np.float32)}, r"the bias of layer 1 \(b1\) holds infinite"),
        ({"b1": np.zeros(1, dtype=np.float32)}, r"the bias of layer 1 \(b1\) has shape \(1,\), expected \(7,\)"),
        ({"obs_mean": np.full(8, np.nan)}, "obs_mean holds NaN"),
        ({"obs_var": np.full(8, -1.0)}, "obs_var must be >= 0"),
        ({"obs_var": np.ones(1)}, r"obs_var has shape \(1,\), expected \(8,\)"),
    ],
)
def test_meta_policy_file_values_are_checked(tmp_path, replace, message):
    path = meta_file(tmp_path, **replace)
    with pytest.raises(ValueError, match=message) as error:
        load_meta_policy(path)
    assert str(error.value).startswith(f"{path}: ")


@pytest.mark.parametrize(
    ("normalization", "action_space", "message"),
    [
        ({"clip_obs": float("nan"), "epsilon": 1e-8}, None, "clip_obs must be a finite number > 0"),
        ({"clip_obs": 10.0, "epsilon": -1.0}, None, "epsilon must be a finite number >= 0"),
        (None, {"type": "HybridBox", "skill_counts": [2, 1], "latent_dim": 2, "latent_bound": 0}, "latent_bound must be"),
        (None, {"type": "HybridBox", "skill_counts": [2, 0], "latent_dim": 2, "latent_bound": 3}, "skill_counts must be"),
        (None, {"type": "MultiDiscrete", "nvec": [1e20]}, "nvec must be a positive integer"),
    ],
)
def test_meta_policy_header_values_are_checked(tmp_path, normalization, action_space, message):
    path = meta_file(tmp_path)
    with np.load(path) as archive:
        content = dict(archive)
    header = json.loads(str(content["header"]))
    header["normalization"] = normalization or header["normalization"]
    header["action_space"] = action_space or header["action_space"]
    content["header"] = np.array(json.dumps(header))
    np.savez(path, **content)
    with pytest.raises(ValueError, match=message) as error:
        load_meta_policy(path)
    assert str(error.value).startswith(f"{path}: ")


def test_meta_policy_refuses_nan_observations(tmp_path):
    meta = load_meta_policy(meta_file(tmp_path))
    assert meta.predict(np.zeros(8))[0].shape == (6,)
    with pytest.raises(ValueError, match="meta observation holds NaN or infinite values"):
        meta.predict(np.full(8, np.nan))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"policy_kwargs": {"net_arch": [0]}}, r"net_arch must be a list of positive layer sizes, got \[0\]"),
        ({"policy_kwargs": {"net_arch": {"pi": [64], "qf": [-1]}}}, r"net_arch\['qf'\] must be a list of positive"),
        ({"policy_kwargs": {"net_arch": {"pi": [64], "vf": [64]}}}, "net_arch as a dict holds 'pi'"),
        ({"policy_kwargs": {"discriminator_arch": []}}, "discriminator_arch must be a non-empty list of positive"),
        ({"policy_kwargs": {"normalize_observations": "no"}}, "normalize_observations must be True or False"),
        ({"gamma": 1.5}, r"gamma must be a number in \[0, 1\], got 1.5"),
        ({"gamma": 1.0}, r"gamma must be < 1 with clamp_target_q=True"),
        ({"buffer_size": 0}, "buffer_size must be a positive integer, got 0"),
        ({"buffer_size": -5}, "buffer_size must be a positive integer, got -5"),
        ({"batch_size": 0}, "batch_size must be a positive integer, got 0"),
        ({"buffer_size": 1e6}, "buffer_size must be a positive integer, got 1000000.0"),
        ({"ent_coef": -0.5}, "ent_coef must be a finite number >= 0"),
        ({"ent_coef": "auto_-1"}, "The initial value of ent_coef must be greater than 0"),
        ({"latent_dim": 10**12}, r"latent_dim must be an integer in \[0, 1024\]"),
        ({"on_divergence": "ignore"}, "on_divergence must be 'raise' or 'warn'"),
    ],
)
def test_sac_hyperparameters_sb3_accepts_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SACSBD("MlpPolicy", PointReach(), **kwargs)


def test_good_sac_hyperparameters_still_build():
    model = SACSBD("MlpPolicy", PointReach(), gamma=1.0, clamp_target_q=False, buffer_size=1000, ent_coef="auto_0.1",
                   policy_kwargs={"net_arch": {"pi": [8], "qf": [8]}, "discriminator_arch": [8]})  # fmt: skip
    assert model.replay_buffer.buffer_size == 1000 and model.gamma == 1.0


def test_load_refuses_another_latent_dim(tmp_path):
    path = tmp_path / "m.zip"
    SACSBD("MlpPolicy", PointReach(), latent_dim=2, policy_kwargs={"net_arch": [8]}).save(path)
    with pytest.raises(ValueError, match=r"holds a model of latent_dim 2; load\(latent_dim=3\) would change"):
        SACSBD.load(path, latent_dim=3)
    assert SACSBD.load(path, latent_dim=2).latent_dim == 2
    with pytest.raises(ValueError, match=r"gamma must be a number in \[0, 1\]"):
        SACSBD.load(path, env=PointReach(), gamma=2.0)


def diverging_model(**kwargs) -> SACSBD:
    """A reward of 1e30 at the third step of each episode, without the target clamp: the critic's loss overflows."""
    return SACSBD("MlpPolicy", Poisoned("reward", 1e30), latent_dim=2, batch_size=16, clamp_target_q=False,
                  policy_kwargs={"net_arch": [8]}, seed=0, **kwargs)  # fmt: skip


def test_a_diverging_training_stops_naming_the_loss_and_the_step():
    with pytest.raises(TrainingDivergedError, match=r"diverged at step \d+ \(gradient step \d+\): .*train/critic_loss = inf"):
        diverging_model().learn(200)


def test_a_diverging_training_can_warn_once_and_go_on():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = diverging_model(on_divergence="warn").learn(200)
    diverged = [w for w in caught if "training diverged" in str(w.message)]
    assert model.num_timesteps == 200 and len(diverged) == 1 and diverged[0].category is RuntimeWarning


def test_a_clamp_that_pins_most_targets_warns_once():
    def learn(env) -> list[str]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            SACSBD("MlpPolicy", env, latent_dim=2, batch_size=16, policy_kwargs={"net_arch": [8]}, seed=0).learn(100)
        return [str(w.message) for w in caught if "lie at the clamp" in str(w.message)]

    pinned = learn(gym.wrappers.TransformReward(PointReach(), lambda r: r + 1000.0))  # every target is >= 1000
    assert len(pinned) == 1 and "of the critics' targets of the last batch lie at the clamp +-100" in pinned[0]
    assert learn(PointReach()) == [], "rewards of the clamp's scale: no warning"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"allow_other_agents": "false"}, "allow_other_agents must be True or False, got 'false'"),
        ({"behavior": "False"}, "behavior must be True or False, got 'False'"),
        ({"zero_z": 1}, r"zero_z must be True, False or a list of agent names of \['a', 'b'\], got 1"),
        ({"zero_z": "a"}, r"zero_z must be True, False or a list of agent names of \['a', 'b'\], got 'a'"),
        ({"zero_z": ["a", "c"]}, r"zero_z names unknown agent\(s\) \['c'\]; the env's agents are \['a', 'b'\]"),
        ({"timeout_as_terminal": "yes"}, "timeout_as_terminal must be True or False, got 'yes'"),
        ({"latent_bound": 0}, "latent_bound must be a number > 0, got 0"),
        ({"latent_bound": float("nan")}, "latent_bound must be a number > 0"),
    ],
)
def test_hierarchical_env_flags_are_booleans(kwargs, message):
    with pytest.raises(ValueError, match=message):
        HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(agent="b")], "b": [primitive()]}, **kwargs)


def test_hierarchical_env_refuses_skills_and_z_out_of_shape_or_range():
    env = HierarchicalSkillEnv(TwoPointReach(), {"a": [primitive(), primitive()], "b": [primitive()]})
    env.reset(seed=0)
    z = np.zeros((2, 2), dtype=np.float32)
    with pytest.raises(ValueError, match=r"Skill indices \[1e\+20, 0\.0\] outside the skill counts \[2, 1\]"):
        env.step({"skill": np.array([1e20, 0.0]), "z": z})
    with pytest.raises(ValueError, match=r"holds 3 skill indices, expected 2 \(one per agent\)"):
        env.step({"skill": np.array([0, 0, 0]), "z": z})
    with pytest.raises(ValueError, match=r"z has shape \(3,\), expected \(2, 2\)"):
        env.step({"skill": np.array([0, 0]), "z": np.zeros(3)})
    with pytest.raises(ValueError, match=r"zero_z must be True, False or a list of agent names"):
        env.set_zero_z("yes")


def test_ship_confines_the_name_to_its_folder_before_writing(tmp_path):
    out = tmp_path / "deep" / "out"
    for name in ("../../x", "/tmp/x", "jaco//x", "jaco/./x", ""):
        with pytest.raises(ValueError, match="must be a relative path of plain names"):
            ship(tmp_path / "no-run", name, 1, 0, out)  # refused before the run folder is read
    assert not (tmp_path / "x.npz").exists() and not out.exists()


@pytest.mark.parametrize(
    ("env_class", "kwargs", "message"),
    [
        (AntMoveEnv, {"ctrl_cost_weight": float("nan")}, "AntMoveEnv: ctrl_cost_weight must be a finite number >= 0"),
        (AntMoveEnv, {"success_distance": -1}, "success_distance must be a finite number > 0, got -1"),
        (AntMoveEnv, {"action_noise": "no"}, "action_noise must be True or False"),
        (AntMoveEnv, {"reset_noise_scale": float("nan")}, "reset_noise_scale must be a finite number >= 0"),
        (AntPushEnv, {"success_distance": -1}, "success_distance must be a finite number > 0"),
        (AntPushEnv, {"success_cos": 2.0}, r"success_cos must be a finite number in \[-1, 1\]"),
        (JacoPickEnv, {"stability_xy_coef": float("nan")}, "stability_xy_coef must be a finite number >= 0"),
    ],
)
def test_env_arguments_are_checked(env_class, kwargs, message):
    with pytest.raises(ValueError, match=message):
        env_class(**kwargs)


@pytest.mark.parametrize(
    ("main", "argv"),
    [
        ("sb3_sbd.experiments.evaluate_meta", ["JacoBarMoving-v0", "modular-sbd", "--episodes", "-3"]),
        ("sb3_sbd.experiments.evaluate_meta", ["JacoBarMoving-v0", "modular-sbd", "--episodes", "0"]),
        ("sb3_sbd.experiments.ship", ["run", "--name", "jaco/x", "--episodes", "0"]),
        ("sb3_sbd.experiments.ship_meta", ["run", "--episodes", "-1"]),
        ("sb3_sbd.experiments.methods", ["train", "modular", "JacoBarMoving-v0", "--eval-episodes", "0"]),
        ("sb3_sbd.experiments.table", ["runs", "--window", "0"]),
        ("sb3_sbd.experiments.diagnostics.record_success", ["run", "--out", "x.mp4", "--tries", "0"]),
    ],
)
def test_commands_refuse_counts_below_one(main, argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        importlib.import_module(main).main(argv)
    assert exit_.value.code == 2 and "expected a positive integer" in capsys.readouterr().err


def test_evaluate_success_refuses_no_episodes():
    with pytest.raises(ValueError, match="n_eval_episodes must be a positive integer, got -3"):
        evaluate_success(None, PointReach(), n_eval_episodes=-3)
