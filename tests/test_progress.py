"""ProgressLog: one line per tenth of a run, none past its end, with the success rate of the last episodes."""

import io
import re

import pytest
from stable_baselines3 import PPO
from toy_envs import PointReach


def test_one_line_per_fraction_and_none_after_the_total():
    from sb3_sbd.common.progress import ProgressLog

    stream = io.StringIO()
    model = PPO("MlpPolicy", PointReach(), n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(100, callback=ProgressLog(fraction=0.25, prefix="run: ", stream=stream))  # PPO collects 128 steps
    lines = stream.getvalue().splitlines()
    assert [line.split(" steps")[0] for line in lines] == ["run: 25/100", "run: 50/100", "run: 75/100", "run: 100/100"]
    assert re.search(
        r", 5 episodes, success \d\.\d\d over the last 5, return -?\d+\.\d, \d+ s$", lines[-1]
    )  # 20-step episodes


def test_bad_fraction():
    from sb3_sbd.common.progress import ProgressLog

    with pytest.raises(ValueError, match="fraction"):
        ProgressLog(fraction=0)
