"""
The optional dependencies (sb3_sbd.common.extras): the package and its main names import without them, what needs
one says which extra installs it, and the extra ``tests`` (what CI installs) holds every other extra.
"""

import configparser
import json
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

from sb3_sbd.common.extras import EXTRAS, install_hint, needs_extra

ROOT = pathlib.Path(__file__).resolve().parent.parent
SETUP = configparser.ConfigParser()
SETUP.read(ROOT / "setup.cfg")
#: The modules each extra of sb3_sbd.common.extras installs, as the library imports them.
MODULES = {"plots": ("matplotlib", "pandas"), "video": ("imageio_ffmpeg",)}
PLOTS = 'pip install "sb3-sbd[plots]"'
VIDEO = 'pip install "sb3-sbd[video]"'


def requirements(value: str) -> list[str]:
    """The requirement lines of a setup.cfg value, comments and blanks left out."""
    lines = (line.split("#", 1)[0].strip() for line in value.splitlines())
    return [line for line in lines if line]


def extras() -> dict[str, list[str]]:
    return {name: requirements(value) for name, value in SETUP["options.extras_require"].items()}


def test_the_tests_extra_holds_every_other_extra():
    """CI installs .[tests]: every extra's requirements must be there, or their code goes untested (tensorboard: no test
    uses it and sb3-sbd never imports it)."""
    tests = set(extras()["tests"])
    missing = {name: sorted(set(reqs) - tests) for name, reqs in extras().items() if name not in ("tests", "tensorboard")}
    assert {name: reqs for name, reqs in missing.items() if reqs} == {}
    assert set(EXTRAS) <= set(extras()), "sb3_sbd.common.extras names an extra that setup.cfg does not have"


def test_the_library_requirements_hold_no_plot_or_video_package():
    required = " ".join(requirements(SETUP["options"]["install_requires"]))
    for package in ("matplotlib", "pandas", "imageio-ffmpeg"):
        assert package not in required, "sb3-sbd's own figures and videos are the extras plots and video"
    assert "gymnasium[mujoco]" in required, "gymnasium's MujocoEnv imports imageio: the envs need it"
    assert "rl-zoo3[plots]>=" in required, "the rl_zoo3 command (rl_zoo3.cli) imports rl_zoo3.plots, hence seaborn"
    assert "requests" in required, "the rl_zoo3 command (rl_zoo3.load_from_hub) imports it and rl-zoo3 does not require it"


def test_needs_extra_names_the_extra_and_keeps_the_cause(without_modules):
    without_modules("matplotlib")
    pattern = r'^drawing needs matplotlib, an optional dependency of sb3-sbd: pip install "sb3-sbd\[plots\]"$'
    with pytest.raises(ImportError, match=pattern) as raised, needs_extra("plots", "drawing"):
        import matplotlib  # noqa: F401
    assert isinstance(raised.value.__cause__, ModuleNotFoundError) and raised.value.name == "matplotlib"
    with pytest.raises(ValueError, match="Unknown extra 'plot'"):
        install_hint("plot")
    with pytest.raises(ZeroDivisionError), needs_extra("video", "anything"):
        1 / 0  # noqa: B018  (only a missing module becomes the extra's message)


def test_the_package_imports_without_the_optional_dependencies(tmp_path):
    """In a fresh interpreter with matplotlib, pandas and imageio-ffmpeg unimportable: the package, SACSBD, the
    composed env, and the modules whose functions need them (their imports are lazy)."""
    blocked = [name for names in MODULES.values() for name in names] + ["seaborn"]
    code = f"""
import sys
for name in {blocked!r}:
    sys.modules[name] = None
import sb3_sbd
from sb3_sbd import SACSBD
import sb3_sbd.analysis.evaluation, sb3_sbd.common.rendering, sb3_sbd.experiments.ship, sb3_sbd.experiments.ship_meta
import sb3_sbd.experiments.table, sb3_sbd.experiments.methods
import sb3_sbd.experiments.diagnostics.plot_training, sb3_sbd.experiments.diagnostics.plot_diversity
import sb3_sbd.experiments.diagnostics.record_success
env = sb3_sbd.make_composed_env("JacoBarMoving-v0", "modular-sbd")
env.reset(seed=0)
print(SACSBD.__name__, env)
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.startswith("SACSBD <FlatHybridAction<HierarchicalSkillEnv<Monitor<"), result.stdout
    assert "JacoBarMovingEnv" in result.stdout


def write_monitor(folder: pathlib.Path) -> None:
    """A Monitor file of two episodes (3 and 5 steps), as SB3 writes it."""
    header = json.dumps({"t_start": 0.0, "env_id": "X"})
    text = f"#{header}\nr,l,t,is_success\n1.0,3,0.5,0\n2.0,5,1.5,1\n"
    (folder / "0.monitor.csv").write_text(text)


def test_the_plot_and_table_functions_name_the_plots_extra(tmp_path, without_modules):
    from sb3_sbd.analysis.evaluation import plot_success_curves, success_curve
    from sb3_sbd.experiments.diagnostics import plot_training
    from sb3_sbd.experiments.ship import training_seconds
    from sb3_sbd.experiments.ship_meta import env_steps

    write_monitor(tmp_path)
    assert training_seconds(tmp_path, 4) == 1.5 and env_steps(tmp_path, 3, 2) == 4, "with pandas"
    empty = tmp_path / "empty"
    empty.mkdir()
    without_modules("pandas")
    assert training_seconds(empty, 4) is None and env_steps(empty, 3, 2) == 6, "no Monitor log: pandas is not needed"
    for call in (
        lambda: success_curve(tmp_path),
        lambda: training_seconds(tmp_path, 4),
        lambda: env_steps(tmp_path, 3, 2),
        lambda: plot_training.success_curve([tmp_path], 4),
    ):
        with pytest.raises(ImportError, match=r"needs pandas, .*" + re.escape(PLOTS)):
            call()
    without_modules("matplotlib")
    with pytest.raises(ImportError, match=r"^plot_success_curves needs matplotlib"):
        plot_success_curves({"m": [tmp_path]}, tmp_path / "curve.png")
    with pytest.raises(ImportError, match=r"^python -m sb3_sbd plot_training needs matplotlib"):
        plot_training.main([str(tmp_path), "--out", str(tmp_path / "t.png")])
    assert not (tmp_path / "curve.png").exists()


def test_the_video_functions_name_the_video_extra(tmp_path, without_modules):
    from sb3_sbd.common.rendering import save_video
    from sb3_sbd.experiments.diagnostics import record_success

    without_modules("imageio_ffmpeg")
    frame = np.zeros((4, 4, 3), dtype=np.uint8)
    with pytest.raises(ImportError, match=r"^save_video needs imageio_ffmpeg, .*" + re.escape(VIDEO)):
        save_video(tmp_path / "a.mp4", [frame], step_hz=100)
    # before the episodes it films, not after them
    argv = ["--shipped", "JacoBarMoving-v0", "modular-sbd", "--out", str(tmp_path / "b.mp4")]
    with pytest.raises(ImportError, match=r"^python -m sb3_sbd record_success needs imageio_ffmpeg"):
        record_success.main(argv)
    assert not list(tmp_path.iterdir())
