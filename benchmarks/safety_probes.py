"""
Probe sb3-sbd with bad and hostile inputs, as a careful user would, and print what each one does:

- ``runs code``: a pickled payload in the file ran (it creates a flag file);
- ``silent``: no error, and the result is wrong (a NaN went through, an interrupted run passed as finished, ...);
- ``crash``: the process runs out of memory or dies (a probe that would abort it runs in a subprocess);
- ``library error``: an error raised inside NumPy, torch, gymnasium or SB3, with their message;
- ``unclear``: an error raised by sb3-sbd whose message does not name the problem the probe expects (a truncated
  zip reported as a zip that lacks entries);
- ``package error``: an error raised by sb3-sbd itself, naming the problem;
- ``ok``: the right result without an error (a hostile zip loaded as a primitive without its payload running, an
  interrupted run flagged).

Run it on two checkouts to compare (``docs/safety.md`` shows the result)::

    PYTHONPATH=/path/to/old python benchmarks/safety_probes.py --json before.json
    PYTHONPATH=$PWD python benchmarks/safety_probes.py --json after.json --compare before.json

It uses only APIs that both versions have; it trains a few tiny models (about two minutes on one CPU core).
"""

from __future__ import annotations

import argparse
import base64
import collections
import contextlib
import json
import os
import pathlib
import pickle
import re
import subprocess
import sys
import tempfile
import traceback
import warnings
import zipfile
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
import yaml
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

sys.path.insert(0, str(pathlib.Path(__file__).parents[1] / "tests"))
from toy_envs import PointReach, Poisoned, StopAt, TwoPointReach

import sb3_sbd
from sb3_sbd import SACSBD, FrozenPrimitive, HierarchicalSkillEnv, as_primitive, evaluate_meta, methods, table, zoo
from sb3_sbd.analysis.evaluation import primitive_training_steps
from sb3_sbd.common.checkpoints import ResumableCheckpointCallback, load_checkpoint
from sb3_sbd.common.latent_env import LatentVecEnv
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.composition import FlatHybridAction, shipped
from sb3_sbd.composition.frozen import InputNormalization
from sb3_sbd.composition.frozen_meta import FrozenMetaPolicy, load_meta_policy
from sb3_sbd.envs.ant.move import AntMoveEnv
from sb3_sbd.envs.ant.push import AntPushEnv
from sb3_sbd.experiments import ship as shipping

PACKAGE = pathlib.Path(sb3_sbd.__file__).parent
WORK = pathlib.Path(tempfile.mkdtemp(prefix="sb3_sbd_probes_"))
FLAG = WORK / "flag"


class Touch:
    """Unpickling this creates FLAG (any code could run in its place)."""

    def __reduce__(self):
        return (open, (str(FLAG), "w"))


PAYLOAD = base64.b64encode(pickle.dumps(Touch())).decode()


def rewrite_zip(source: pathlib.Path, target: pathlib.Path, data=None, entries: dict | None = None) -> pathlib.Path:
    with zipfile.ZipFile(source) as archive, zipfile.ZipFile(target, "w") as out:
        for name in archive.namelist():
            if name == "data" and data is not None:
                out.writestr(name, json.dumps(data) if not isinstance(data, bytes) else data)
            elif entries and name in entries:
                out.writestr(name, entries[name])
            elif not (entries and entries.get(name, "") is None):
                out.writestr(name, archive.read(name))
    return target


def hostile_zip(model: pathlib.Path, key: str) -> pathlib.Path:
    data = json.loads(zipfile.ZipFile(model).read("data"))
    data[key] = {**data[key], ":serialized:": PAYLOAD} if isinstance(data[key], dict) else {":serialized:": PAYLOAD}
    return rewrite_zip(model, WORK / f"hostile_{key}.zip", data)


def zoo_run(name: str, model: pathlib.Path, args_text: str | None = None, config_text: str | None = None) -> pathlib.Path:
    run = WORK / name / "sac_sbd" / "PointReach-v0_1"
    (run / "PointReach-v0").mkdir(parents=True)
    (run / "PointReach-v0.zip").write_bytes(model.read_bytes())
    (run / "PointReach-v0" / "args.yml").write_text(args_text or yaml.dump({"env": "PointReach-v0", "seed": 0}))
    if config_text is not None:
        (run / "PointReach-v0" / "config.yml").write_text(config_text)
    return run


def table_run(name: str, model: pathlib.Path | None) -> pathlib.Path:
    """A run folder of the table's layout, <root>/rl/sac/AntPush-v0_1, with a last evaluation of 4 successes."""
    root = WORK / name
    run = root / "rl" / "sac" / "AntPush-v0_1"
    (run / "AntPush-v0").mkdir(parents=True)
    ok = np.ones((1, 4), dtype=bool)
    np.savez(run / "evaluations.npz", timesteps=[100], results=ok * 1.0, ep_lengths=ok * 100, successes=ok)
    (run / "AntPush-v0" / "config.yml").write_text(yaml.dump(collections.OrderedDict(policy="MlpPolicy")))
    if model is not None:
        (run / "AntPush-v0.zip").write_bytes(model.read_bytes())
    return root


def linear(agent: str | None = None, weight: float = 0.0, low: float = -1.0) -> FrozenPrimitive:
    return FrozenPrimitive(
        [(np.full((2, 6), weight), np.zeros(2))],
        spaces.Box(-2, 2, (4,), dtype=np.float32),
        spaces.Box(low, 1, (2,), dtype=np.float32),
        2,
        metadata={"agent": agent} if agent else None,
    )


def two_points(**kwargs) -> HierarchicalSkillEnv:
    env = HierarchicalSkillEnv(TwoPointReach(), {"a": [linear(), linear()], "b": [linear()]}, **kwargs)
    env.reset(seed=0)
    return env


def latent_steps(what: str, value: float) -> Any:
    env = LatentVecEnv(DummyVecEnv([lambda: Poisoned(what, value, at=2)]), 2, seed=0)
    env.reset()
    return [env.step(np.zeros((1, 2), dtype=np.float32)) for _ in range(3)]


def not_finite(step_returns: Any) -> bool:
    """Whether a NaN or inf went through the wrapper in any of the steps."""
    return not all(np.isfinite(obs).all() and np.isfinite(rewards).all() for obs, rewards, *_ in step_returns)


# ---------------------------------------------------------------- the probes


#: A modular run's config as far as load_meta_run reads it: an env wrapper.
META_CONFIG = yaml.dump(collections.OrderedDict(env_wrapper="gymnasium.wrappers.RecordEpisodeStatistics"))


Probe = tuple[str, str, Callable[[], Any], Callable[[Any], bool]]
#: The phrase (a regex) an error must contain to count as clear, for the probes that expect one.
EXPECTED: dict[str, str] = {}


def expect(probe: Probe, pattern: str) -> Probe:
    """``probe``, with the phrase its error must hold (else the error counts as ``unclear``)."""
    EXPECTED[probe[1]] = pattern
    return probe


def probes(model: pathlib.Path, stopped: pathlib.Path, stopped_ppo: pathlib.Path) -> list[Probe]:
    """(category, input, call, is_wrong(result)) for every probe; is_wrong is asked only when the call returns."""
    never: Callable[[Any], bool] = lambda result: False  # noqa: E731 (a result without error is right)
    always: Callable[[Any], bool] = lambda result: True  # noqa: E731 (only an error is right)
    found: list[Probe] = []
    entries = json.loads(zipfile.ZipFile(model).read("data"))
    pickled = [key for key, value in entries.items() if isinstance(value, dict) and ":serialized:" in value]
    loaders: dict[str, Callable[[pathlib.Path], Any]] = {
        "FrozenPrimitive.load": FrozenPrimitive.load,
        "as_primitive": lambda path: as_primitive(str(path)),
        "HierarchicalSkillEnv": lambda path: HierarchicalSkillEnv(TwoPointReach(), {"a": [str(path)], "b": [str(path)]}),
        "primitive_training_steps": lambda path: primitive_training_steps([path]),
    }
    for key in pickled:
        for loader_name, loader in loaders.items():
            found.append(
                (
                    "code",
                    f"{loader_name}: zip with a payload in '{key}'",
                    lambda k=key, f=loader: f(hostile_zip(model, k)),
                    never,
                )
            )
    th.save({"actor.mu.weight": Touch()}, WORK / "payload.pth")
    found.append(
        (
            "code",
            "FrozenPrimitive.load: payload in policy.pth",
            lambda: FrozenPrimitive.load(
                rewrite_zip(model, WORK / "pth.zip", entries={"policy.pth": (WORK / "payload.pth").read_bytes()})
            ),
            never,
        )
    )
    found.append(
        (
            "code",
            "FrozenPrimitive.load: .npz with a pickled object",
            lambda: (
                np.savez(WORK / "obj.npz", header=np.array([Touch()], dtype=object)),
                FrozenPrimitive.load(WORK / "obj.npz"),
            ),
            always,
        )
    )
    args_payload = f"env: PointReach-v0\nseed: !!python/object/apply:builtins.open ['{FLAG}', 'w']\n"
    found.append(
        (
            "code",
            "zoo.read_run: args.yml with a python/object tag",
            lambda: zoo.read_run(zoo_run("yaml_args", model, args_text=args_payload)),
            never,
        )
    )
    config_payload = f"policy: !!python/object/apply:builtins.open ['{FLAG}', 'w']\n"
    found.append(
        (
            "code",
            "table.charged_steps: config.yml with a python/object tag",
            lambda: table.charged_steps(zoo_run("yaml_config", model, config_text=config_payload), "PointReach-v0"),
            never,
        )
    )
    found.append(
        (
            "code",
            "ship: run folder whose final zip has a payload in 'lr_schedule'",
            lambda: shipping.ship(zoo_run("ship_payload", hostile_zip(model, "lr_schedule")), "toy/x", 1, 0, WORK / "shipped"),
            never,
        )
    )

    nan_cases = [("obs", np.nan), ("obs", np.inf), ("obs", -np.inf), ("reward", np.nan), ("reward", np.inf)]
    for what, value in nan_cases:
        found.append(("values", f"LatentVecEnv: env {what} = {value}", lambda w=what, v=value: latent_steps(w, v), not_finite))
    for what, value in nan_cases[:1] + nan_cases[3:4]:
        found.append(
            (
                "values",
                f"SACSBD.learn: env {what} = {value}",
                lambda w=what, v=value: SACSBD("MlpPolicy", Poisoned(w, v, at=2), latent_dim=2, learning_starts=5).learn(10),
                always,
            )
        )
    for value in (np.nan, np.inf):
        found.append(("values", f"FrozenPrimitive: weight = {value}", lambda v=value: linear(weight=v), always))
        found.append(
            (
                "values",
                f"FrozenPrimitive.load: .npz with a weight = {value}",
                lambda v=value: (npz_with_weight(v), FrozenPrimitive.load(WORK / "w.npz")),
                always,
            )
        )
    found.append(("values", "FrozenPrimitive: action bound -inf", lambda: linear(low=-np.inf), always))
    z = np.zeros((2, 2), dtype=np.float32)
    for label, action in (
        ("z = NaN", {"skill": np.array([0, 0]), "z": np.full((2, 2), np.nan, dtype=np.float32)}),
        ("z = inf", {"skill": np.array([0, 0]), "z": np.full((2, 2), np.inf, dtype=np.float32)}),
        ("skill = NaN", {"skill": np.array([np.nan, 0]), "z": z}),
        ("skill = 1.5", {"skill": np.array([1.5, 0]), "z": z}),
        ("skill = 0.7", {"skill": np.array([0.7, 0]), "z": z}),
    ):
        found.append(("values", f"HierarchicalSkillEnv.step: {label}", lambda a=action: two_points().step(a), always))
    found.append(
        (
            "values",
            "HierarchicalSkillEnv(behavior=False).step: skill = 1.5",
            lambda: two_points(behavior=False).step(np.array([1.5, 0.0])),
            always,
        )
    )
    found.append(
        (
            "values",
            "FlatHybridAction.step: skill entry NaN",
            lambda: FlatHybridAction(two_points()).step(np.array([np.nan, 0, 0, 0, 0, 0], dtype=np.float32)),
            always,
        )
    )
    for coef in ("0.1", None, [0.1]):
        found.append(
            (
                "values",
                f"SACSBD(diversity_coef={coef!r})",
                lambda c=coef: SACSBD("MlpPolicy", "Pendulum-v1", diversity_coef=c),
                always,
            )
        )
    found.append(
        (
            "values",
            "left-arm jaco/push-left on the right arm",
            lambda: HierarchicalSkillEnv(
                gym.make("JacoPickPushPlace-v0"), {"right": ["jaco/push-left"], "left": ["jaco/push-left"]}
            ),
            always,
        )
    )
    found.append(
        (
            "values",
            "primitive trained for 'b' on agent 'a'",
            lambda: HierarchicalSkillEnv(TwoPointReach(), {"a": [linear("b")], "b": [linear("b")]}),
            always,
        )
    )

    found.append(
        (
            "files",
            "shipped_primitives() with the manifest missing",
            lambda: with_manifest(None, shipped.shipped_primitives),
            always,
        )
    )
    found.append(
        (
            "files",
            "load_primitive: manifest 'file' outside the assets folder",
            lambda: with_manifest(
                {"jaco/x": {"file": "../outside.npz", "sha256": outside_primitive()}},
                lambda: shipped.load_primitive("jaco/x"),
            ),
            always,
        )
    )
    found.append(
        (
            "files",
            "shipped_primitives() with a manifest that is not JSON",
            lambda: with_manifest("{oops", shipped.shipped_primitives),
            always,
        )
    )
    found.append(
        (
            "files",
            "as_primitive('jaco/pick-right') with a local file of that name",
            lambda: shadowed(model),
            lambda p: "manifest" not in p.metadata,
        )
    )
    for label, content in (("junk bytes", b"\x93NUMPY junk"), ("an empty file", b""), ("a zip of other entries", None)):
        found.append(
            ("files", f"FrozenPrimitive.load: .npz of {label}", lambda c=content: FrozenPrimitive.load(bad_npz(c)), always)
        )
    found.append(
        expect(
            ("files", "FrozenPrimitive.load: truncated zip", lambda: FrozenPrimitive.load(truncated(model)), always),
            "a truncated zip",
        )
    )
    found.append(
        (
            "files",
            "FrozenPrimitive.load: zip whose data is not JSON",
            lambda: FrozenPrimitive.load(rewrite_zip(model, WORK / "nojson.zip", data=b"{oops")),
            always,
        )
    )
    found.append(
        (
            "files",
            "FrozenPrimitive.load: zip whose policy.pth is not a tensor file",
            lambda: FrozenPrimitive.load(rewrite_zip(model, WORK / "nopth.zip", entries={"policy.pth": b"junk"})),
            always,
        )
    )
    found.append(
        (
            "files",
            "FrozenPrimitive.load: zip whose action space was only pickled",
            lambda: FrozenPrimitive.load(opaque_space(model)),
            never,
        )
    )

    found.append(
        (
            "runs",
            "zoo.read_run of a run stopped at 30 of 100 steps",
            lambda: zoo.read_run(zoo_run("stopped_read", stopped)),
            lambda run: getattr(run, "finished", True),
        )
    )
    found.append(
        (
            "runs",
            "ship of a run stopped at 30 of 100 steps",
            lambda: shipping.ship(zoo_run("stopped_ship", stopped), "toy/y", 1, 0, WORK / "shipped"),
            always,
        )
    )
    found.append(
        (
            "runs",
            "methods.load_meta_run of a run stopped at 30 of 100 steps",
            lambda: methods.load_meta_run(zoo_run("stopped_meta", stopped_ppo, config_text=META_CONFIG)),
            always,
        )
    )
    found.append(
        ("runs", "table of a run stopped at 30 of 100 steps", lambda: tabled(table_run("stopped_table", stopped)), bool)
    )
    found.append(
        ("runs", "table of a killed run (evaluations, no final model)", lambda: tabled(table_run("killed_table", None)), bool)
    )
    return found + reliability_probes(model)


# ---------------------------------------------------------------- values, files and faults of the reliability pass


def normalized(**replace: Any) -> pathlib.Path:
    """A primitive file with input normalisation (6 inputs), some arrays or header fields replaced."""
    path = WORK / "normalized.npz"
    FrozenPrimitive(
        [(np.full((3, 6), 0.1), np.zeros(3)), (np.full((2, 3), 0.1), np.zeros(2))],
        spaces.Box(-2, 2, (4,), dtype=np.float32),
        spaces.Box(-1, 1, (2,), dtype=np.float32),
        2,
        normalization=InputNormalization(np.zeros(6), np.ones(6)),
    ).save(path)
    with np.load(path) as archive:
        content = dict(archive)
    header = json.loads(str(content["header"]))
    for key, value in replace.items():
        if key in header or key == "normalization":
            header[key] = value
        elif value is None:
            content.pop(key)
        else:
            content[key] = value
    content["header"] = np.array(json.dumps(header))
    np.savez(path, **content)
    return path


def primitive_act(path: pathlib.Path) -> np.ndarray:
    """Load a primitive file and act: the action (NaN or wrong where the file's values are)."""
    return FrozenPrimitive.load(path).act(np.full(4, 0.5, dtype=np.float32), np.zeros(2, dtype=np.float32))


def meta_file(**replace: Any) -> pathlib.Path:
    """A meta policy file of two agents (skills 2 and 1, z of 2) with normalisation, some arrays replaced."""
    path = WORK / "meta.npz"
    weights = [(np.full((4, 8), 0.1, dtype=np.float32), np.zeros(4, dtype=np.float32))]
    weights.append((np.full((7, 4), 0.1, dtype=np.float32), np.zeros(7, dtype=np.float32)))
    FrozenMetaPolicy(weights, "ReLU", spaces.Box(-np.inf, np.inf, (8,)), HybridBox([2, 1], 2), np.zeros(8), np.ones(8)).save(
        path
    )
    with np.load(path) as archive:
        content = {**dict(archive), **replace}
    np.savez(path, **content)
    return path


def meta_predicts(path: pathlib.Path, obs: np.ndarray | None = None) -> np.ndarray:
    return load_meta_policy(path).predict(np.zeros(8) if obs is None else obs)[0]


def huge_layer() -> pathlib.Path:
    """A primitive whose hidden layer has 4 million units (zeros: the file is small, the arrays are not)."""
    path = WORK / "huge.npz"
    width = 2**22
    FrozenPrimitive(
        [(np.zeros((1, 6)), np.zeros(1)), (np.zeros((2, 1)), np.zeros(2))],
        spaces.Box(-2, 2, (4,), dtype=np.float32),
        spaces.Box(-1, 1, (2,), dtype=np.float32),
        2,
    ).save(path)
    with np.load(path) as archive:
        content = dict(archive)
    content.update(w0=np.zeros((width, 6), np.float32), b0=np.zeros(width, np.float32), w1=np.zeros((2, width), np.float32))
    np.savez_compressed(path, **content)
    return path


def random_bytes(name: str) -> pathlib.Path:
    path = WORK / name
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    return path


def cut(model: pathlib.Path, fraction: float) -> pathlib.Path:
    path = WORK / f"cut_{int(fraction * 100)}.zip"
    raw = model.read_bytes()
    path.write_bytes(raw[: int(len(raw) * fraction)])
    return path


def flipped(source: pathlib.Path, target: pathlib.Path, entry: str = "policy.pth") -> pathlib.Path:
    """``source`` with one bit flipped in the middle of ``entry``'s data."""
    raw = bytearray(source.read_bytes())
    with zipfile.ZipFile(source) as archive:
        info = archive.getinfo(entry)
    raw[info.header_offset + 30 + len(info.filename) + info.file_size // 2] ^= 0x01
    target.write_bytes(bytes(raw))
    return target


def ship_outside(name: str, model: pathlib.Path, outside: pathlib.Path) -> Any:
    """Ship under ``name`` into a folder deep in WORK; "wrote outside" when a file appeared at ``outside``."""
    run = zoo_run(f"ship_{abs(hash(name))}", model)
    try:
        shipping.ship(run, name, 1, 0, WORK / "deep" / "ship" / "out")
    except Exception:
        if outside.exists():
            return "wrote outside"
        raise
    return "wrote outside" if outside.exists() else "shipped"


def unwrapped_step_before_reset() -> Any:
    env = AntMoveEnv()
    return env.step(np.zeros(8))


def caught_warnings(call: Callable[[], Any]) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        call()
    return [str(w.message) for w in caught]


def diverging(clamp: bool, reward: Callable[[float], float]) -> list[str]:
    env = gym.wrappers.TransformReward(PointReach(), reward)
    model = SACSBD(
        "MlpPolicy", env, latent_dim=2, batch_size=16, clamp_target_q=clamp, policy_kwargs={"net_arch": [8]}, seed=0
    )
    return caught_warnings(lambda: model.learn(200))


def exit_code(main: Callable[[list[str]], Any], argv: list[str]) -> int:
    try:
        return int(main(argv) or 0)
    except SystemExit as e:
        return int(e.code or 0)


class Reported(Exception):
    """The outcome a subprocess probe reported (see :func:`outcome`)."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(detail)
        self.kind = kind


def in_subprocess(code: str) -> Any:
    """Run ``code`` in a fresh interpreter without a display; a process that dies (GLFW aborts) is a crash."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    wrapper = (
        "import traceback, pathlib, sb3_sbd\n"
        "try:\n" + "".join(f"    {line}\n" for line in code.splitlines()) + "except Exception as e:\n"
        "    frame = traceback.extract_tb(e.__traceback__)[-1]\n"
        "    own = pathlib.Path(frame.filename).is_relative_to(pathlib.Path(sb3_sbd.__file__).parent)\n"
        "    own = own and (frame.line or '').lstrip().startswith('raise')\n"
        "    print('PACKAGE' if own else 'LIBRARY', type(e).__name__, str(e)[:150])\n"
        "else:\n"
        "    print('OK')\n"
    )
    result = subprocess.run([sys.executable, "-c", wrapper], capture_output=True, text=True, env=env, timeout=300)
    if result.returncode != 0:
        raise Reported("crash", f"the process died (exit {result.returncode}): {result.stderr.strip().splitlines()[-1:]}")
    last = result.stdout.strip().splitlines()[-1] if result.stdout.strip() else "OK"
    if last.startswith("PACKAGE"):
        raise Reported("package error", last.removeprefix("PACKAGE "))
    if last.startswith("LIBRARY"):
        raise Reported("library error", last.removeprefix("LIBRARY "))
    return last


def checkpoint_folder() -> pathlib.Path:
    """Checkpoints of a tiny SACSBD run at 100, 200 and 300 steps, all with their buffers."""
    folder = WORK / "checkpoints"
    if not folder.is_dir():
        model = SACSBD("MlpPolicy", PointReach(), latent_dim=2, learning_starts=10, batch_size=16, seed=0)
        model.learn(300, callback=ResumableCheckpointCallback(100, folder, keep_buffers=3, verbose=0))
    return folder


def damaged_resume(how: str) -> int:
    """Resume from the newest checkpoint (300) damaged as ``how`` says; the step count resumed at."""
    source = checkpoint_folder()
    folder = WORK / f"resume_{how}"
    folder.mkdir()
    for path in source.iterdir():
        (folder / path.name).write_bytes(path.read_bytes())
    newest = folder / "checkpoint_300_steps.zip"
    if how == "truncated":
        newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    else:
        flipped(source / newest.name, newest)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_checkpoint(SACSBD, newest, env=PointReach()).num_timesteps


def zoo_conf(entry: dict[str, Any]) -> Any:
    """``rl_zoo3 train -conf`` of a yml whose Pendulum entry holds ``entry`` (the payload writes FLAG)."""
    folder = WORK / f"zoo_conf_{abs(hash(json.dumps(entry, sort_keys=True)))}"
    folder.mkdir()
    conf = folder / "conf.yml"
    conf.write_text(yaml.dump({"Pendulum-v1": {"n_timesteps": 20, "policy": "MlpPolicy", "learning_starts": 10, **entry}}))
    before = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stderr(open(os.devnull, "w")):
            zoo.train(["--algo", "sac_sbd", "--env", "Pendulum-v1", "-conf", str(conf), "-f", "logs"])
    finally:
        os.chdir(before)
    return "trained"


def reliability_probes(model: pathlib.Path) -> list[Probe]:
    """Bad values in loaded files, arguments and env options; damaged files; interrupted trainings; RL Zoo -conf."""
    always: Callable[[Any], bool] = lambda result: True  # noqa: E731 (only an error is right)
    found: list[Probe] = []

    def add(category: str, name: str, call: Callable[[], Any], is_wrong: Callable[[Any], bool] = always, phrase=None):
        found.append(expect((category, name, call, is_wrong), phrase) if phrase else (category, name, call, is_wrong))

    # loaded arrays: normalisation statistics, clips, biases (silent before)
    for label, replace, phrase in (
        ("norm_mean NaN", {"norm_mean": np.array([np.nan, 0, 0, 0, 0, 0], np.float32)}, "norm_mean"),
        ("norm_std 0", {"norm_std": np.zeros(6, np.float32)}, "norm_std"),
        ("norm_std inf", {"norm_std": np.full(6, np.inf, np.float32)}, "norm_std"),
        ("norm_std -1", {"norm_std": np.full(6, -1.0, np.float32)}, "norm_std"),
        ("norm_std of shape (1,)", {"norm_std": np.full(1, 2.0, np.float32)}, "norm_std"),
        ("obs_clip NaN", {"normalization": {"obs_clip": float("nan"), "normalized_clip": 5.0}}, "obs_clip"),
        ("normalized_clip -1", {"normalization": {"obs_clip": 200.0, "normalized_clip": -1.0}}, "normalized_clip"),
        ("bias b0 of shape (1,)", {"b0": np.zeros(1, np.float32)}, "bias of layer 0"),
        ("n_layers 0", {"n_layers": 0}, "n_layers"),
        ("bias b1 missing", {"b1": None}, "b1"),
    ):
        add(
            "arrays",
            f"FrozenPrimitive.load: .npz with {label}",
            lambda r=replace: primitive_act(normalized(**r)),
            phrase=phrase,
        )
    add(
        "arrays",
        "FrozenPrimitive.load: .npz with a hidden layer of 4M units (200 MB)",
        lambda: primitive_act(huge_layer()),
        phrase="more than",
    )
    add(
        "arrays",
        "FrozenPrimitive.load: .npz of random bytes",
        lambda: primitive_act(random_bytes("random.npz")),
        phrase="not a zip archive",
    )
    for label, replace, phrase in (
        ("a NaN weight", {"w0": np.full((4, 8), np.nan, np.float32)}, "w0"),
        ("a NaN obs_mean", {"obs_mean": np.full(8, np.nan)}, "obs_mean"),
        ("obs_var -1", {"obs_var": np.full(8, -1.0)}, "obs_var"),
        ("bias b1 of shape (1,)", {"b1": np.zeros(1, np.float32)}, "b1"),
    ):
        add("arrays", f"load_meta_policy: .npz with {label}", lambda r=replace: meta_predicts(meta_file(**r)), phrase=phrase)
    add(
        "arrays",
        "FrozenMetaPolicy.predict: NaN observation",
        lambda: meta_predicts(meta_file(), np.full(8, np.nan)),
        phrase="NaN",
    )
    add(
        "arrays",
        "load_meta_policy: .npz of random bytes",
        lambda: meta_predicts(random_bytes("random_meta.npz")),
        phrase="not a zip archive",
    )

    # actions and names
    z = np.zeros((2, 2), dtype=np.float32)
    add(
        "actions",
        "HierarchicalSkillEnv.step: skill = 1e20",
        lambda: two_points().step({"skill": np.array([1e20, 0]), "z": z}),
        phrase=r"1e\+20",
    )
    add(
        "actions",
        "HierarchicalSkillEnv.step: 3 skills for 2 agents",
        lambda: two_points().step({"skill": np.array([0, 0, 0]), "z": z}),
        phrase="one per agent",
    )
    add(
        "actions",
        "HierarchicalSkillEnv.step: z of 3 entries",
        lambda: two_points().step({"skill": np.array([0, 0]), "z": z[0, :1]}),
        phrase="z has shape",
    )
    add("actions", "FrozenPrimitive.act: z of 3 entries", lambda: linear().act(np.zeros(4), np.zeros(3)), phrase="act")
    add(
        "paths",
        "ship --name ../../x",
        lambda: ship_outside("../../x", model, WORK / "deep" / "x.npz"),
        lambda result: result == "wrote outside",
        phrase="relative path",
    )
    add(
        "paths",
        "ship --name <absolute path>",
        lambda: ship_outside(str(WORK / "abs" / "x"), model, WORK / "abs" / "x.npz"),
        lambda result: result == "wrote outside",
        phrase="relative path",
    )

    # flags and arguments
    for label, kwargs, phrase in (
        ("allow_other_agents='false'", {"allow_other_agents": "false"}, "allow_other_agents"),
        ("behavior='False'", {"behavior": "False"}, "behavior"),
        ("latent_bound=0", {"latent_bound": 0}, "latent_bound"),
        ("latent_bound=nan", {"latent_bound": float("nan")}, "latent_bound"),
    ):
        # a left-over primitive of agent 'b' on agent 'a': refused unless allow_other_agents
        other = kwargs.get("allow_other_agents") is not None
        primitives = {"a": [linear("b" if other else None)], "b": [linear()]}
        add(
            "arguments",
            f"HierarchicalSkillEnv({label})",
            lambda k=kwargs, p=primitives: HierarchicalSkillEnv(TwoPointReach(), p, **k),
            phrase=phrase,
        )
    for label, kwargs in (
        ("policy_kwargs=dict(normalize_observations='no')", {"policy_kwargs": {"normalize_observations": "no"}}),
        ("net_arch=[0]", {"policy_kwargs": {"net_arch": [0]}}),
        ("discriminator_arch=[]", {"policy_kwargs": {"discriminator_arch": []}}),
        ("gamma=1.5", {"gamma": 1.5}),
        ("buffer_size=0", {"buffer_size": 0}),
        ("buffer_size=-5", {"buffer_size": -5}),
        ("batch_size=0", {"batch_size": 0}),
        ("ent_coef=-0.5", {"ent_coef": -0.5}),
    ):
        add("arguments", f"SACSBD({label})", lambda k=kwargs: SACSBD("MlpPolicy", PointReach(), latent_dim=2, **k).learn(20))
    add(
        "arguments",
        "SACSBD(gamma=1)",
        lambda: SACSBD("MlpPolicy", PointReach(), latent_dim=2, gamma=1.0, learning_starts=5).learn(20),
        phrase="gamma",
    )
    add(
        "arguments",
        "SACSBD(latent_dim=10**12)",
        lambda: SACSBD("MlpPolicy", PointReach(), latent_dim=10**12),
        phrase="latent_dim",
    )
    add(
        "arguments",
        "SACSBD.load(model, latent_dim=3)",
        lambda: SACSBD.load(model, env=PointReach(), latent_dim=3),
        phrase="latent_dim",
    )

    # envs
    add("envs", "AntMoveEnv.reset(options={'x': 1})", lambda: AntMoveEnv().reset(seed=0, options={"x": 1}))
    add("envs", "AntMoveEnv(render_mode='rgb_array', width=0)", lambda: AntMoveEnv(render_mode="rgb_array", width=0))
    add("envs", "AntMoveEnv(camera_name='nowhere')", lambda: AntMoveEnv(render_mode="rgb_array", camera_name="nowhere"))
    add("envs", "AntMoveEnv(ctrl_cost_weight=nan)", lambda: AntMoveEnv(ctrl_cost_weight=float("nan")))
    add("envs", "AntMoveEnv(success_distance=-1)", lambda: AntMoveEnv(success_distance=-1.0))
    add("envs", "AntPushEnv(success_distance=-1)", lambda: AntPushEnv(success_distance=-1.0))
    add("envs", "AntMoveEnv (unwrapped) step before reset", unwrapped_step_before_reset, phrase="reset")
    add(
        "envs",
        "AntMoveEnv(render_mode='human') without a display, then step",
        lambda: in_subprocess(
            "from sb3_sbd.envs.ant.move import AntMoveEnv\nimport numpy as np\n"
            "env = AntMoveEnv(render_mode='human')\nenv.reset(seed=0)\nenv.step(np.zeros(8))"
        ),
        phrase="display",
    )
    add(
        "commands",
        "evaluate_meta JacoBarMoving-v0 modular-sbd --episodes -3",
        lambda: exit_code(evaluate_meta.main, ["JacoBarMoving-v0", "modular-sbd", "--episodes", "-3"]),
        lambda code: code == 0,
    )

    # training
    add(
        "training",
        "SACSBD(clamp_target_q=False), a reward of 1e30",
        lambda: diverging(False, lambda r: 1e30 if r < -0.5 else r),
        phrase="critic_loss",
    )
    add(
        "training",
        "SACSBD(clamp_target_q=True), rewards of +1000 (every target at the clamp)",
        lambda: diverging(True, lambda r: r + 1000.0),
        lambda caught: not any("clamp" in m for m in caught),
    )

    # damaged files
    for fraction in (0.5, 0.99):
        add(
            "faults",
            f"FrozenPrimitive.load: zip cut to {fraction:.0%}",
            lambda f=fraction: FrozenPrimitive.load(cut(model, f)),
            phrase="a truncated zip",
        )
    add(
        "faults",
        "FrozenPrimitive.load: one flipped bit in policy.pth",
        lambda: FrozenPrimitive.load(flipped(model, WORK / "flipped.zip")),
        phrase="checksum",
    )
    for how in ("truncated", "flipped"):
        add(
            "faults",
            f"load_checkpoint of a newest checkpoint {how} (older ones intact)",
            lambda h=how: damaged_resume(h),
            lambda steps: steps != 200,
            phrase="a truncated zip|checksum",
        )

    # RL Zoo -conf files: code outside the documented list
    add(
        "zoo",
        "rl_zoo3 train -conf: callback builtins.open",
        lambda: zoo_conf({"callback": [{"builtins.open": {"file": str(FLAG), "mode": "w"}}]}),
        phrase="callback",
    )
    add(
        "zoo",
        "rl_zoo3 train -conf: policy_kwargs string with open()",
        lambda: zoo_conf({"policy_kwargs": f"dict(net_arch=[8], x=open('{FLAG}', 'w'))"}),
        phrase="policy_kwargs",
    )
    return found


def npz_with_weight(value: float) -> None:
    linear().save(WORK / "w.npz")
    with np.load(WORK / "w.npz") as archive:
        arrays = dict(archive)
    arrays["w0"][0, 0] = value
    np.savez(WORK / "w.npz", **arrays)


def bad_npz(content: bytes | None) -> pathlib.Path:
    path = WORK / "bad.npz"
    if content is None:
        np.savez(path, something=np.zeros(3))
    else:
        path.write_bytes(content)
    return path


def truncated(model: pathlib.Path) -> pathlib.Path:
    path = WORK / "truncated.zip"
    path.write_bytes(model.read_bytes()[: model.stat().st_size // 2])
    return path


def opaque_space(model: pathlib.Path) -> pathlib.Path:
    data = json.loads(zipfile.ZipFile(model).read("data"))
    data["action_space"] = {":type:": data["action_space"][":type:"], ":serialized:": data["action_space"][":serialized:"]}
    return rewrite_zip(model, WORK / "opaque.zip", data)


def outside_primitive() -> str:
    """A valid primitive file outside the (probe's) assets folder; its checksum."""
    linear().save(WORK / "outside.npz")
    return shipped.file_sha256(WORK / "outside.npz")


def with_manifest(content: Any, call: Callable[[], Any]) -> Any:
    folder = WORK / "manifest"
    folder.mkdir(exist_ok=True)
    manifest = folder / "manifest.json"
    manifest.unlink(missing_ok=True)
    if content is not None:
        manifest.write_text(content if isinstance(content, str) else json.dumps(content))
    saved = shipped.PRIMITIVES_DIR, shipped.MANIFEST
    shipped.PRIMITIVES_DIR, shipped.MANIFEST = folder, manifest
    try:
        return call()
    finally:
        shipped.PRIMITIVES_DIR, shipped.MANIFEST = saved


def shadowed(model: pathlib.Path) -> FrozenPrimitive:
    """A SACSBD zip saved as ./jaco/pick-right, the name of a shipped primitive."""
    folder = WORK / "cwd"
    (folder / "jaco").mkdir(parents=True, exist_ok=True)
    (folder / "jaco" / "pick-right").write_bytes(model.read_bytes())
    before = os.getcwd()
    os.chdir(folder)
    try:
        return as_primitive("jaco/pick-right")
    finally:
        os.chdir(before)


def tabled(root: pathlib.Path) -> bool:
    """Whether the table counted the run."""
    return "rl" in table.collect_runs(root).results


# ---------------------------------------------------------------- running them


def outcome(call: Callable[[], Any], is_wrong: Callable[[Any], bool], phrase: str | None = None) -> tuple[str, str]:
    FLAG.unlink(missing_ok=True)
    try:
        with contextlib.redirect_stdout(open(os.devnull, "w")):
            result = call()
    except Reported as e:
        if e.kind == "package error" and phrase and not re.search(phrase, str(e)):
            return "unclear", str(e)
        return e.kind, str(e)
    except MemoryError as e:
        return "crash", f"{type(e).__name__}: {str(e)[:150]}"
    except Exception as e:
        if FLAG.exists():
            return "runs code", f"{type(e).__name__} after the payload ran"
        # sb3-sbd's own error: raised by a `raise` statement of the package (not by a NumPy call in one of its lines)
        frame = traceback.extract_tb(e.__traceback__)[-1]
        own = pathlib.Path(frame.filename).is_relative_to(PACKAGE) and (frame.line or "").lstrip().startswith("raise")
        where = "package error" if own else "library error"
        if own and phrase and not re.search(phrase, str(e)):
            where = "unclear"
        return where, f"{type(e).__name__}: {str(e).splitlines()[0][:150] if str(e) else ''}"
    if FLAG.exists():
        return "runs code", "the payload ran"
    return ("silent", "no error") if is_wrong(result) else ("ok", "right result, no error")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", type=pathlib.Path, help="write the outcomes here")
    parser.add_argument("--compare", type=pathlib.Path, help="outcomes of another checkout: print both side by side")
    args = parser.parse_args()
    th.set_num_threads(1)
    model = WORK / "model.zip"
    SACSBD("MlpPolicy", PointReach(), latent_dim=2, learning_starts=20, batch_size=16, seed=0).learn(40).save(model)
    stopped = WORK / "stopped.zip"
    SACSBD("MlpPolicy", PointReach(), latent_dim=2, learning_starts=10, batch_size=16).learn(100, callback=StopAt(30)).save(
        stopped
    )
    stopped_ppo = WORK / "stopped_ppo.zip"
    PPO("MlpPolicy", PointReach(), n_steps=16, batch_size=16).learn(100, callback=StopAt(30)).save(stopped_ppo)
    results = {}
    for category, name, call, is_wrong in probes(model, stopped, stopped_ppo):
        results[name] = (category, *outcome(call, is_wrong, EXPECTED.get(name)))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    before = json.loads(args.compare.read_text()) if args.compare else {}
    header = "| | input | before | after |" if before else "| | input | outcome | detail |"
    print(header + "\n| --- | --- | --- | --- |")
    for name, (category, kind, detail) in results.items():
        if before:
            print(f"| {category} | {name} | {before.get(name, ['', 'absent'])[1]} | {kind} |")
        else:
            print(f"| {category} | {name} | {kind} | {detail} |")
    for label, outcomes in (("before", before), ("after", results)):
        if outcomes:
            counts = collections.Counter(value[1] for value in outcomes.values())
            print(f"\n{label}: {len(outcomes)} probes: " + ", ".join(f"{n} {kind}" for kind, n in counts.most_common()))


if __name__ == "__main__":
    main()
