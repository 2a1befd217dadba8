"""The non-modular baselines (MARL policy, joint two-level RL-SBD / MARL-SBD) and the runner of all six methods."""

from __future__ import annotations

import contextlib
import io
import json
import pathlib
import shutil
import signal
import zipfile
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper
from toy_envs import TwoPointReach

from sb3_sbd import SACSBD, FrozenPrimitive
from sb3_sbd.composition import shipped
from sb3_sbd.composition.meta_policy import META_NET_ARCH
from sb3_sbd.envs import get_meta_obs_indices
from sb3_sbd.experiments import cli, methods
from sb3_sbd.experiments.methods import main
from sb3_sbd.experiments.recipes import find_recipe
from sb3_sbd.experiments.registry import METHODS, TASKS, hyperparams, load_meta_run, primitive_paths
from sb3_sbd.joint_sbd.joint_sbd import JointSBD
from sb3_sbd.joint_sbd.policies import MARLPolicy, MARLSBDPolicy
from sb3_sbd.sac_sbd.policies import PAPER_NET_ARCH

TOY = "TwoPointReach-v0"
LAYOUT = [{"name": a.name, "obs_indices": a.obs_indices, "action_indices": a.action_indices} for a in TwoPointReach().agents]


def other_indices(own: np.ndarray, size: int) -> np.ndarray:
    return np.setdiff1d(np.arange(size), own)


def actions_of(policy, obs: np.ndarray) -> np.ndarray:
    with th.no_grad():
        return policy.actor(th.as_tensor(obs), deterministic=True).numpy()


# ---------------------------------------------------------------------------------------------------------- MARL


@pytest.fixture(scope="module")
def marl() -> SAC:
    return SAC(MARLPolicy, TOY, policy_kwargs={"agents": TOY}, learning_starts=50, gradient_steps=2, seed=0)


def test_marl_actor_sees_only_its_agent(marl: SAC) -> None:
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (16, 8)).astype(np.float32)
    base = actions_of(marl.policy, obs)
    for agent in marl.policy.agents:
        perturbed = obs.copy()
        perturbed[:, other_indices(agent.obs_indices, 8)] += rng.normal(0, 1, (16, 4)).astype(np.float32)
        moved = actions_of(marl.policy, perturbed)
        np.testing.assert_array_equal(moved[:, agent.action_indices], base[:, agent.action_indices])
        own = obs.copy()
        own[:, agent.obs_indices] += 0.5
        assert not np.allclose(actions_of(marl.policy, own)[:, agent.action_indices], base[:, agent.action_indices])


def test_marl_critic_sees_joint_observation_and_action(marl: SAC) -> None:
    obs = th.rand(32, 8, requires_grad=True)
    action = th.rand(32, 4, requires_grad=True)
    q1, q2 = marl.policy.critic(obs, action)
    (q1.sum() + q2.sum()).backward()
    assert (obs.grad.abs().sum(dim=0) > 0).all() and (action.grad.abs().sum(dim=0) > 0).all()


def test_marl_joint_entropy_and_networks(marl: SAC) -> None:
    assert marl.target_entropy == -4.0 and marl.log_ent_coef.numel() == 1
    obs = th.rand(5, 8)
    th.manual_seed(0)
    actions, log_prob = marl.policy.actor.action_log_prob(obs)
    assert actions.shape == (5, 4) and log_prob.shape == (5,)
    th.manual_seed(0)  # the same draws, agent by agent
    per_agent = [actor.action_log_prob(obs) for actor in marl.policy.actor.actors]
    assert th.allclose(log_prob, per_agent[0][1] + per_agent[1][1])
    for (agent_actions, _), agent in zip(per_agent, marl.policy.agents, strict=True):
        assert th.allclose(actions[:, agent.action_indices.tolist()], agent_actions)
    linear = [m.out_features for m in marl.policy.actor.actors[0].latent_pi if isinstance(m, th.nn.Linear)]
    assert linear == PAPER_NET_ARCH["pi"]
    assert [m.out_features for m in marl.policy.critic.qf0 if isinstance(m, th.nn.Linear)] == [128, 128, 1]


def test_marl_layout_from_dicts_learns_and_reloads(tmp_path: pathlib.Path) -> None:
    model = SAC(MARLPolicy, TOY, policy_kwargs={"agents": LAYOUT}, learning_starts=40, gradient_steps=2, seed=1)
    model.learn(80)
    obs = np.random.default_rng(1).uniform(-1, 1, (4, 8)).astype(np.float32)
    model.save(tmp_path / "marl.zip")
    loaded = SAC.load(tmp_path / "marl.zip")
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


def test_marl_bad_layouts() -> None:
    with pytest.raises(ValueError, match="needs the agent layout"):
        SAC(MARLPolicy, TOY)
    with pytest.raises(ValueError, match="every action entry must belong to one agent"):
        SAC(MARLPolicy, TOY, policy_kwargs={"agents": LAYOUT[:1]})
    with pytest.raises(ValueError, match="does not support gSDE"):
        SAC(MARLPolicy, TOY, use_sde=True, policy_kwargs={"agents": TOY})


def test_marl_sbd_actor_reads_own_z_and_discriminators_are_per_agent() -> None:
    model = SACSBD(MARLSBDPolicy, TOY, latent_dim=4, policy_kwargs={"agents": TOY}, seed=0)
    policy = model.policy
    rng = np.random.default_rng(2)
    obs = rng.uniform(-1, 1, (8, 12)).astype(np.float32)
    base = actions_of(policy, obs)
    for i, agent in enumerate(policy.agents):
        other_z = 8 + 2 * (1 - i) + np.arange(2)
        perturbed = obs.copy()
        perturbed[:, other_z] += 1.0
        np.testing.assert_array_equal(actions_of(policy, perturbed)[:, agent.action_indices], base[:, agent.action_indices])
        own_z = obs.copy()
        own_z[:, 8 + 2 * i : 10 + 2 * i] += 1.0
        assert not np.allclose(actions_of(policy, own_z)[:, agent.action_indices], base[:, agent.action_indices])
    states, z = th.as_tensor(obs[:, :8]), th.as_tensor(obs[:, 8:])
    disc = model.discriminator
    expected = sum(
        d.log_prob(states[:, a.obs_indices], z[:, 2 * i : 2 * i + 2])
        for i, (d, a) in enumerate(zip(disc.discriminators, policy.agents, strict=True))
    )
    assert th.allclose(disc.log_prob(states, z), expected)
    with pytest.raises(ValueError, match="must be n_agents"):
        SACSBD(MARLSBDPolicy, TOY, latent_dim=5, policy_kwargs={"agents": TOY})
    with pytest.raises(ValueError, match=r"latent_dim must be >= 1, got 0; a policy without z is MARLPolicy"):
        SACSBD(MARLSBDPolicy, TOY, latent_dim=0, diversity_coef=0.0, policy_kwargs={"agents": TOY})


# ---------------------------------------------------------------------------------------------------------- joint


class RewardRecorder(gym.Wrapper):
    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.rewards: list[float] = []

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.rewards.append(float(reward))
        return obs, reward, terminated, truncated, info


def joint(policy: str = "MlpPolicy", latent_dim: int = 2, env=None, **kwargs) -> JointSBD:
    policy_kwargs = {"agents": TOY} if policy == "MARLSBDPolicy" else None
    defaults = {
        "learning_starts": 30,
        "train_freq": (1, "episode"),
        "gradient_steps": 2,
        "batch_size": 32,
        "meta_kwargs": {"n_steps": 7, "batch_size": 7},
    }
    return JointSBD(policy, env or TOY, latent_dim=latent_dim, policy_kwargs=policy_kwargs, seed=0, **{**defaults, **kwargs})


def test_joint_needs_a_z_for_its_meta_policy_to_choose():
    with pytest.raises(ValueError, match="JointSBD's meta policy outputs the behavior embedding z"):
        joint(latent_dim=0, diversity_coef=0.0)


@pytest.mark.parametrize(("policy", "latent_dim"), [("MlpPolicy", 2), ("MARLSBDPolicy", 4)])
def test_joint_low_level_receives_meta_z(policy: str, latent_dim: int) -> None:
    model = joint(policy, latent_dim, skill_interval=3, meta_kwargs={"n_steps": 100, "batch_size": 50}, learning_starts=200)
    model.learn(40)
    z = model.replay_buffer.observations[:40, 0, -latent_dim:]
    meta_actions = model.meta.rollout_buffer.actions[: model.meta.num_timesteps, 0]
    chosen = np.clip(meta_actions, -3, 3)
    # Episodes of 20 steps: meta steps of 3, 3, 3, 3, 3, 3, 2 env steps, then a new episode.
    lengths = [3, 3, 3, 3, 3, 3, 2] * 2
    np.testing.assert_allclose(z, np.repeat(chosen, lengths, axis=0), rtol=1e-6)
    assert isinstance(model.meta, PPO) and model.meta.action_space.shape == (latent_dim,)


def test_joint_meta_reward_is_interval_sum_and_both_levels_train_every_episode() -> None:
    env = RewardRecorder(TwoPointReach(max_steps=30, terminate_at=20))
    model = joint(env=env, skill_interval=4, meta_kwargs={"n_steps": 5, "batch_size": 5, "n_epochs": 3}, diversity_coef=0.0)
    rollouts, train = [], model.meta.train

    def spy() -> None:
        rollouts.append(model.meta.rollout_buffer.rewards[:, 0].copy())
        train()

    model.meta.train = spy
    model.learn(60)
    assert model.meta.num_timesteps == 15 and model.meta._n_updates == 3 * 3  # one PPO update per episode
    assert model._n_updates == 2 * 2  # SAC: after every episode from learning_starts on (episodes 2 and 3)
    # Each rollout is one episode: 5 meta steps of 4 env steps each, terminated (no bootstrap).
    expected = np.asarray(env.rewards).reshape(3, 5, 4).sum(axis=2)
    np.testing.assert_allclose(np.stack(rollouts), expected, rtol=1e-5)


def test_joint_predict_uses_meta_mean_and_keeps_z_for_t_low(tmp_path: pathlib.Path) -> None:
    model = joint(skill_interval=3)
    model.learn(50)
    obs = np.random.default_rng(3).uniform(-1, 1, 8).astype(np.float32)
    action, state = model.predict(obs, deterministic=True)
    z, _ = model.meta.predict(obs, deterministic=True)
    np.testing.assert_allclose(state, [*z, 1.0], rtol=1e-6)
    np.testing.assert_allclose(action, model.policy.predict(np.concatenate([obs, z]), deterministic=True)[0], rtol=1e-6)
    other = -obs
    _, kept = model.predict(other, state=state, deterministic=True)
    _, kept = model.predict(other, state=kept, deterministic=True)
    _, renewed = model.predict(other, state=kept, deterministic=True)
    np.testing.assert_allclose(kept, [*z, 3.0], rtol=1e-6)
    np.testing.assert_allclose(renewed, [*model.meta.predict(other, deterministic=True)[0], 1.0], rtol=1e-6)
    model.save(tmp_path / "joint.zip")
    loaded = JointSBD.load(tmp_path / "joint.zip")
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], action, rtol=1e-6)


def test_joint_trains_the_meta_policy_every_n_steps_meta_steps_from_its_own_rollout_loop() -> None:
    env = RewardRecorder(TwoPointReach())  # episodes of 20 steps: 7 meta steps of 3, 3, 3, 3, 3, 3, 2 env steps
    model = joint(env=env, skill_interval=3, meta_kwargs={"n_steps": 5, "batch_size": 5, "n_epochs": 1})
    assert isinstance(model.env, DummyVecEnv), "no wrapper: the algorithm runs the meta level"
    at, train = [], model.meta.train

    def spy() -> None:
        at.append((len(env.rewards), model.meta.num_timesteps))
        train()

    model.meta.train = spy
    model.learn(100)

    def end_of_meta_step(m: int) -> int:  # the env step at which meta step m (from 1) ends
        episode, j = divmod(m - 1, 7)
        return 20 * episode + min(3 * (j + 1), 20)

    assert model.meta.num_timesteps == 35
    assert at == [(end_of_meta_step(m), m) for m in range(5, 36, 5)], "one PPO update per 5 meta steps, when they end"
    assert model.meta.rollout_buffer.pos == 0, "the buffer is emptied after each update"


def test_joint_meta_policy_chooses_in_eval_mode_after_every_ppo_update() -> None:
    """The meta level sets eval mode only where training mode is on (PPO's train turns it on): every choice is in eval."""
    model = joint(skill_interval=3, meta_kwargs={"n_steps": 5, "batch_size": 5, "n_epochs": 1})
    modes, choose = [], model.meta_controller._choose

    def spy(obs: np.ndarray, episode_start: np.ndarray) -> None:
        choose(obs, episode_start)
        modes.append([module.training for module in model.meta.policy.modules()])

    model.meta_controller._choose = spy  # type: ignore[method-assign]
    model.learn(100)
    assert model.meta._n_updates == 7, "PPO trained (and turned training mode on) in between"
    assert len(modes) > 30 and not any(any(mode) for mode in modes)


def test_joint_save_load_round_trips_both_levels(tmp_path: pathlib.Path) -> None:
    model = joint("MARLSBDPolicy", 4, skill_interval=2)
    model.learn(60)
    model.save(tmp_path / "joint.zip")
    loaded = JointSBD.load(tmp_path / "joint.zip")
    assert (loaded.skill_interval, loaded.latent_dim, loaded.meta_kwargs) == (2, 4, model.meta_kwargs)
    for name in ("policy", "meta.policy"):
        saved, restored = model.get_parameters()[name], loaded.get_parameters()[name]
        assert saved.keys() == restored.keys()
        for key in saved:
            th.testing.assert_close(restored[key], saved[key], rtol=0, atol=0)
    adam = loaded.meta.policy.optimizer.state_dict()["state"]
    assert adam and all(
        th.equal(adam[i]["exp_avg"], v["exp_avg"]) for i, v in model.meta.policy.optimizer.state_dict()["state"].items()
    )
    obs = np.random.default_rng(4).uniform(-1, 1, (5, 2, 8)).astype(np.float32)
    state = restored_state = None
    for batch in obs:  # both levels: z chosen at the start and every 2 calls, actions on it
        action, state = model.predict(batch, state=state, deterministic=True)
        restored_action, restored_state = loaded.predict(batch, state=restored_state, deterministic=True)
        np.testing.assert_array_equal(restored_action, action)
        np.testing.assert_array_equal(restored_state, state)


@pytest.mark.parametrize(("poison", "problem"), [("mean", "its parameters hold NaN"), ("std", "it sampled z")])
def test_joint_refuses_a_non_finite_meta_z(poison: str, problem: str) -> None:
    model = joint()
    with th.no_grad():
        if poison == "mean":
            model.meta.policy.action_net.bias.fill_(float("nan"))
        else:
            model.meta.policy.log_std.fill_(float("inf"))
    with pytest.raises(ValueError, match=f"finite behavior embedding z at meta step 0: {problem}"):
        model.learn(10)


def test_joint_refuses_several_envs() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    with pytest.raises(ValueError, match="one env"):
        joint(env=make_vec_env(TOY, n_envs=2))


# ---------------------------------------------------------------------------------------------------------- runner

DEFAULT_RUNS = {  # one fast end-to-end run per method in the default suite; every task appears twice
    "rl": "JacoPickPushPlace-v0",
    "marl": "JacoBarMoving-v0",
    "rl-sbd": "AntPush-v0",
    "marl-sbd": "JacoPickPushPlace-v0",
    "modular": "AntPush-v0",
    "modular-sbd": "JacoBarMoving-v0",
}
SMALL = {  # a few hundred steps, a little learning
    "sac": ["--hyperparams", "learning_starts:100", "gradient_steps:5", "batch_size:64"],
    "joint_sbd": ["--hyperparams", "learning_starts:100", "gradient_steps:5", "batch_size:64"],
    "ppo": ["--hyperparams", "n_steps:64", "batch_size:32", "n_epochs:2"],
}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Iterator[pathlib.Path]:
    """
    An empty working directory, with the shipped primitives in a temporary shipped folder; the names the modular
    methods' yml files give that are not shipped are added there, untrained.
    """
    folder = tmp_path_factory.mktemp("runs")
    shipped_dir = tmp_path_factory.mktemp("shipped")
    manifest = shipped.read_manifest()
    for entry in manifest.values():
        (shipped_dir / entry["file"]).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(shipped.PRIMITIVES_DIR / entry["file"], shipped_dir / entry["file"])
    for method in ("modular", "modular-sbd"):
        for task in TASKS:
            for name in primitive_paths(hyperparams(method, task)):
                if name in manifest:
                    continue
                recipe = find_recipe(name)
                assert recipe is not None, f"{name}: the yml files name shipped primitives, each with a recipe"
                file = shipped_dir / f"{name}.npz"
                file.parent.mkdir(parents=True, exist_ok=True)
                diversity = 0.1 if recipe.diversity_coef is None else recipe.diversity_coef
                model = SACSBD("MlpPolicy", recipe.env_id, diversity_coef=diversity)
                FrozenPrimitive.from_model(model).save(file)
                manifest[name] = {"env_id": recipe.env_id, "agent": recipe.agent, "file": f"{name}.npz"}
                manifest[name]["sha256"] = shipped.file_sha256(file)
    (shipped_dir / "manifest.json").write_text(json.dumps(manifest))
    patch = pytest.MonkeyPatch()
    patch.setattr(shipped, "PRIMITIVES_DIR", shipped_dir)
    patch.setattr(shipped, "MANIFEST", shipped_dir / "manifest.json")
    yield folder
    patch.undo()


def run_method(method: str, task: str, workdir: pathlib.Path, monkeypatch) -> pathlib.Path:
    monkeypatch.chdir(workdir)
    steps = "128" if method.startswith("modular") else "300"
    argv = ["train", method, task, "-n", steps, "--eval-episodes", "1", "--n-evals", "1", "-f", "logs", "--verbose", "0"]
    assert main([*argv, *SMALL[METHODS[method].algo]]) == 0
    return workdir / "logs" / method / METHODS[method].algo / f"{task}_1"


def check_run(method: str, task: str, run: pathlib.Path) -> None:
    assert (run / "evaluations.npz").is_file() and list(run.glob("*.monitor.csv"))
    cls = {"sac": SAC, "joint_sbd": JointSBD, "ppo": PPO}[METHODS[method].algo]
    model = cls.load(run / f"{task}.zip")
    if method.startswith("modular"):
        assert model.observation_space.shape == get_meta_obs_indices(gym.make(task)).shape  # AntPush: 94 of 100
        env_id, wrapper, meta = load_meta_run(run)  # what the examples that replay a run use
        assert meta.obs_mean is not None  # the run's VecNormalize statistics
        env = wrapper(gym.make(env_id))
        obs, _ = env.reset(seed=0)
        assert env_id == task and env.action_space.contains(meta.predict(obs, deterministic=True)[0])
        with pytest.raises(FileNotFoundError, match=r"nope\.zip is missing; the run's checkpoints"):
            load_meta_run(run, "nope.zip")
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert cli.main(["composed_stages", str(run), "--episodes", "1"]) == 0
        assert "| success |" in out.getvalue() and "agent 1:" in out.getvalue()
        if task == "AntPush-v0":
            assert "| box moved 1 m | box turned |" in out.getvalue()
        return
    env = gym.make(task)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action.astype(np.float32))
    if method in ("marl", "marl-sbd"):
        assert [a.name for a in model.policy.agents] == [a.name for a in env.unwrapped.agents]


ALL_RUNS = [
    pytest.param(m, t, marks=() if DEFAULT_RUNS[m] == t else pytest.mark.slow, id=f"{m}-{t}") for m in METHODS for t in TASKS
]


@pytest.mark.parametrize(("method", "task"), ALL_RUNS)
def test_method_runs_end_to_end(method: str, task: str, workdir: pathlib.Path, monkeypatch) -> None:
    check_run(method, task, run_method(method, task, workdir, monkeypatch))


def test_unknown_names_list_the_valid_ones(capsys) -> None:
    assert main(["train", "ppo", "AntPush-v0"]) == 2
    assert "valid methods: rl, marl, rl-sbd, marl-sbd, modular, modular-sbd" in capsys.readouterr().err
    assert main(["train", "rl", "AntPush-v1"]) == 2
    assert "valid tasks: JacoPickPushPlace-v0, JacoBarMoving-v0, AntPush-v0" in capsys.readouterr().err


def test_missing_primitives_say_which_command_makes_them(tmp_path, monkeypatch, capsys, without_shipped_ants) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["train", "modular", "AntPush-v0"]) == 2
    err = capsys.readouterr().err
    assert "needs primitives that do not exist: ant0/up-zfree, ant0/down-zfree, ant0/left-zfree, ant0/right-zfree" in err
    assert "python -m sb3_sbd methods primitives modular AntPush-v0" in err
    expected = "rl_zoo3 train --algo sac_sbd --env AntMoveUp-v0 --hyperparams latent_dim:0 diversity_coef:0.0"
    ship = "python -m sb3_sbd ship logs/primitives/ant1-up-zfree/sac_sbd/AntMoveUp-v0_1 --name ant1/up-zfree"
    assert f"{expected} -f logs/primitives/ant1-up-zfree --seed 1, then {ship}" in err
    assert not (tmp_path / "logs").exists(), "nothing was trained"


def test_primitives_command_trains_what_a_modular_method_lacks(tmp_path, monkeypatch, capsys, without_shipped_ants):
    monkeypatch.chdir(tmp_path)
    assert main(["primitives", "modular-sbd", "AntPush-v0", "-n", "20", "--verbose", "0"]) == 0
    for ant in (0, 1):  # a set per ant, as the reference trains them
        for direction in ("Up", "Down", "Left", "Right"):
            run = tmp_path / "logs" / "primitives" / f"ant{ant}-{direction.lower()}" / "sac_sbd" / f"AntMove{direction}-v0_1"
            model = SACSBD.load(run / f"AntMove{direction}-v0.zip")
            assert (model.diversity_coef, model.seed) == (0.1, ant), "each ant's set is the recipe with its own seed"
    out = capsys.readouterr().out
    assert "Ship it: python -m sb3_sbd ship logs/primitives/ant1-up/sac_sbd/AntMoveUp-v0_<n> --name ant1/up" in out


def test_missing_primitive_says_how_to_make_it():
    from sb3_sbd.experiments.registry import missing_primitives_message

    message = missing_primitives_message("modular", "JacoBarMoving-v0", ["jaco/push-left-div0", "mine/fly"])
    train = "rl_zoo3 train --algo sac_sbd --env JacoPush-v0 --hyperparams diversity_coef:0.0"
    assert f"{train} -f logs/primitives/jaco-push-left-div0 --seed 0, then python -m sb3_sbd ship" in message
    assert "mine/fly: train a SACSBD primitive for this agent and save it there" in message


def test_train_all_runs_what_it_can_then_says_what_it_skipped(tmp_path, monkeypatch, capsys, without_shipped_ants):
    monkeypatch.chdir(tmp_path)
    trained: list[list[str]] = []
    monkeypatch.setattr(methods, "zoo_train", trained.append)
    assert main(["train", "all", "AntPush-v0", "-n", "100"]) == 2
    folders = [argv[argv.index("-f") + 1] for argv in trained]
    assert folders == ["logs/rl", "logs/marl", "logs/rl-sbd", "logs/marl-sbd"], "the non-modular methods ran"
    err = capsys.readouterr().err
    assert err.startswith("Skipping Modular on AntPush-v0, Modular-SBD on AntPush-v0: primitives missing")
    last = err.strip().splitlines()[-1]
    assert last.startswith("  rl_zoo3 train --algo sac_sbd --env AntMove"), "how to make them comes last"


def fake_run(argv: list[str], reached: int, checkpoint: int | None = None) -> pathlib.Path:
    """What RL Zoo leaves of a run of these arguments: args.yml, a final model reaching ``reached`` of its target."""
    task, seed, steps = argv[argv.index("--env") + 1], int(argv[argv.index("--seed") + 1]), int(argv[argv.index("-n") + 1])
    algo_dir = pathlib.Path(argv[argv.index("-f") + 1]) / argv[argv.index("--algo") + 1]
    run = algo_dir / f"{task}_{len(list(algo_dir.glob(f'{task}_*'))) + 1}"
    (run / task).mkdir(parents=True)
    (run / task / "args.yml").write_text(yaml.dump({"env": task, "seed": seed}))
    with zipfile.ZipFile(run / f"{task}.zip", "w") as archive:
        archive.writestr("data", json.dumps({"num_timesteps": reached, "_total_timesteps": steps}))
    if checkpoint is not None:
        (run / f"checkpoint_{checkpoint}_steps.zip").write_bytes(b"")
    return run


def test_ctrl_c_stops_the_whole_sweep_and_resume_runs_the_rest(tmp_path, monkeypatch, capsys):
    """RL Zoo catches the KeyboardInterrupt of Ctrl-C and saves the run; the runner must not start the next run."""
    monkeypatch.chdir(tmp_path)
    trained: list[list[str]] = []
    interrupt_at = [2]

    def zoo_train(argv: list[str]) -> None:
        trained.append(argv)
        if len(trained) in interrupt_at:  # Ctrl-C in the second run, caught as rl_zoo3's ExperimentManager.learn does
            interrupt_at.clear()
            with contextlib.suppress(KeyboardInterrupt):
                signal.raise_signal(signal.SIGINT)
            fake_run(argv, reached=40, checkpoint=30)
        else:
            fake_run(argv, reached=100)

    monkeypatch.setattr(methods, "zoo_train", zoo_train)
    before = signal.getsignal(signal.SIGINT)  # Python's default, or SIG_IGN under a shell's background job
    assert main(["train", "rl", "JacoBarMoving-v0", "-n", "100", "--seeds", "0", "1", "2"]) == 130
    assert len(trained) == 2, "the third run did not start"
    captured = capsys.readouterr()
    assert "3 runs, 300 steps in all" in captured.out
    assert "run 2 of 3: RL on JacoBarMoving-v0, seed 1, 100 steps; about " in captured.out, "an estimate after run 1"
    assert "Stopped by Ctrl-C in run 2 of 3: RL on JacoBarMoving-v0, seed 1" in captured.err
    assert "--resume skips the finished runs, resumes it from logs/rl/sac/JacoBarMoving-v0_2/checkpoint_30_steps.zip" in (
        captured.err
    )
    assert signal.getsignal(signal.SIGINT) is before, "Ctrl-C's handler is the one before the sweep again"

    trained.clear()
    assert main(["train", "rl", "JacoBarMoving-v0", "-n", "100", "--seeds", "0", "1", "2", "--resume"]) == 0
    out = capsys.readouterr().out
    assert "run 1 of 3: RL on JacoBarMoving-v0, seed 0, 100 steps: finished already in logs/rl/sac/JacoBarMoving-v0_1" in out
    assert [argv[argv.index("--seed") + 1] for argv in trained] == ["1", "2"]
    checkpoint = "logs/rl/sac/JacoBarMoving-v0_2/checkpoint_30_steps.zip"
    assert trained[0][-4:] == ["-i", checkpoint, "--eval-freq", "70"], "seed 1 resumes, evaluated once at its end"
    assert "-i" not in trained[1], "seed 2 starts from scratch"


class BothLevels(VecEnvWrapper):
    """The env stepped as JointSBD's ``collect_rollouts`` steps it (both levels), for SB3's own rollout loop."""

    def __init__(self, venv: VecEnv, model: JointSBD) -> None:
        super().__init__(venv)
        self.model = model

    def reset(self) -> np.ndarray:
        return self.venv.reset()  # type: ignore[return-value]

    def step_async(self, actions: np.ndarray) -> None:
        self.actions = actions

    def step_wait(self):
        return self.model._step_both_levels(self.venv, self.actions)


def test_joint_rollout_is_sb3s_with_both_levels_stepping(monkeypatch) -> None:
    """
    JointSBD.collect_rollouts copies OffPolicyAlgorithm.collect_rollouts to step both levels: run SB3's own loop
    on an env that steps both levels and the training must be the same, so that a change of SB3's loop fails here.
    """
    models = [joint(skill_interval=3, meta_kwargs={"n_steps": 5, "batch_size": 5, "n_epochs": 1}) for _ in range(2)]

    def sb3_rollout(env, callback, train_freq, replay_buffer, action_noise=None, learning_starts=0, log_interval=None):
        models[1].update_observation_statistics()  # SACSBD's addition, before the rollout
        return OffPolicyAlgorithm.collect_rollouts(
            models[1],
            BothLevels(env, models[1]),
            callback,
            train_freq,
            replay_buffer,
            action_noise,
            learning_starts,
            log_interval,
        )

    monkeypatch.setattr(models[1], "collect_rollouts", sb3_rollout)
    for model in models:
        th.manual_seed(1)  # the meta policy samples z from the global generators
        np.random.seed(1)
        model.learn(100)
    ours, sb3 = (model.replay_buffer for model in models)
    assert ours.pos == sb3.pos == 100
    for field in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(ours, field), getattr(sb3, field), err_msg=field)
    assert (models[0].num_timesteps, models[0]._episode_num) == (models[1].num_timesteps, models[1]._episode_num) == (100, 5)
    for name, parameters in models[0].get_parameters().items():
        for key, value in parameters.items():
            if isinstance(value, th.Tensor):
                assert th.equal(value, models[1].get_parameters()[name][key]), (name, key)


def test_joint_meta_is_the_ppo_sb3_builds_on_an_env_of_its_spaces() -> None:
    """The meta PPO is built without an env through PPO's private ``_setup_model``: it must be PPO's own model."""
    model = joint(meta_kwargs={"n_steps": 7, "batch_size": 7, "n_epochs": 3, "learning_rate": 1e-3})
    spaces_env = gym.Env()
    spaces_env.observation_space, spaces_env.action_space = model.meta.observation_space, model.meta.action_space
    policy_kwargs = {"net_arch": dict(META_NET_ARCH), "activation_fn": th.nn.ReLU}
    sb3 = PPO("MlpPolicy", DummyVecEnv([lambda: spaces_env]), n_steps=7, batch_size=7, n_epochs=3, learning_rate=1e-3,
              policy_kwargs=policy_kwargs, seed=0, device=model.device)  # fmt: skip
    assert (model.meta.n_envs, model.meta.n_steps, model.meta.batch_size) == (sb3.n_envs, sb3.n_steps, sb3.batch_size)
    assert model.meta.rollout_buffer.buffer_size == sb3.rollout_buffer.buffer_size
    assert model.meta.lr_schedule(0.5) == sb3.lr_schedule(0.5) and model.meta.clip_range(0.5) == sb3.clip_range(0.5)
    ours, theirs = model.meta.policy.state_dict(), sb3.policy.state_dict()
    assert ours.keys() == theirs.keys() and all(th.equal(ours[key], theirs[key]) for key in ours)
