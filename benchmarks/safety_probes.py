"""
Probe sb3-sbd with bad and hostile inputs, as a careful user would, and print what each one does:

- ``runs code``: a pickled payload in the file ran (it creates a flag file);
- ``silent``: no error, and the result is wrong (a NaN went through, an interrupted run passed as finished, ...);
- ``library error``: an error raised inside NumPy, torch, gymnasium or SB3, with their message;
- ``package error``: an error raised by sb3-sbd itself, naming the problem;
- ``ok``: the right result without an error (a hostile zip loaded as a primitive without its payload running, an
  interrupted run flagged).

Run it on two checkouts to compare (``docs/safety.md`` shows the result)::

    PYTHONPATH=/path/to/old python benchmarks/safety_probes.py --json before.json
    PYTHONPATH=$PWD python benchmarks/safety_probes.py --json after.json --compare before.json

It uses only APIs that both versions have; it trains two tiny models (about 10 s on one CPU core).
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
import sys
import tempfile
import traceback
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
from sb3_sbd import SACSBD, FrozenPrimitive, HierarchicalSkillEnv, as_primitive, methods, table, zoo
from sb3_sbd.evaluation import primitive_training_steps
from sb3_sbd.primitives import ship as shipping
from sb3_sbd.primitives import shipped
from sb3_sbd.wrappers import FlatHybridAction, LatentVecEnv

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
    found.append(("files", "FrozenPrimitive.load: truncated zip", lambda: FrozenPrimitive.load(truncated(model)), always))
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


def outcome(call: Callable[[], Any], is_wrong: Callable[[Any], bool]) -> tuple[str, str]:
    FLAG.unlink(missing_ok=True)
    try:
        with contextlib.redirect_stdout(open(os.devnull, "w")):
            result = call()
    except Exception as e:
        if FLAG.exists():
            return "runs code", f"{type(e).__name__} after the payload ran"
        # sb3-sbd's own error: raised by a `raise` statement of the package (not by a NumPy call in one of its lines)
        frame = traceback.extract_tb(e.__traceback__)[-1]
        own = pathlib.Path(frame.filename).is_relative_to(PACKAGE) and (frame.line or "").lstrip().startswith("raise")
        where = "package error" if own else "library error"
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
        results[name] = (category, *outcome(call, is_wrong))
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
