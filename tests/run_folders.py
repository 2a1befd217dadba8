"""Run folders as RL Zoo writes them, only what the readers of Monitor logs and resume chains look at."""

from __future__ import annotations

import json
import pathlib
import zipfile
from collections.abc import Sequence

import yaml


def zoo_folder(
    run: pathlib.Path,
    lengths: Sequence[int],
    successes: Sequence[bool] | None = None,
    resumed_from: pathlib.Path | None = None,
    config: dict | None = None,
    env_id: str = "AntPush-v0",
) -> pathlib.Path:
    """
    A run folder: a Monitor file of episodes of ``lengths`` (with ``is_success`` when given), the saved arguments
    (``resumed_from`` as ``-i``) and hyperparameters.
    """
    (run / env_id).mkdir(parents=True)
    args = {"env": env_id, "seed": 0, "trained_agent": str(resumed_from or "")}
    (run / env_id / "args.yml").write_text(yaml.dump(args))
    (run / env_id / "config.yml").write_text(yaml.dump(config or {"policy": "MlpPolicy"}))
    columns = "r,l,t" + (",is_success" if successes is not None else "")
    lines = ["#" + json.dumps({"t_start": 0.0, "env_id": env_id}), columns]
    for i, length in enumerate(lengths):
        lines.append(f"0.0,{length},{i}" + (f",{successes[i]}" if successes is not None else ""))
    (run / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    return run


def checkpoint(path: pathlib.Path, steps: int) -> pathlib.Path:
    """A checkpoint whose JSON says it was saved at ``steps`` training steps."""
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data", json.dumps({"num_timesteps": steps, "_total_timesteps": 10 * steps}))
    return path
