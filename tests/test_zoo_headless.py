"""
RL Zoo in-process and without a display: the import hook's loader, and the patches that keep enjoy from opening a
window and make plot_train save its figure (test_readme.py runs the README's RL Zoo commands themselves).
"""

import importlib.machinery
import inspect
import runpy
import sys
import types

import matplotlib.pyplot as plt
import pytest

import sb3_sbd_zoo_hook
from sb3_sbd.experiments import zoo_headless


def zoo_cli(monkeypatch, script: str, *argv: str) -> None:
    """``rl_zoo3 <script> ...`` (``python -m rl_zoo3.record_video ...``) in this process."""
    if script == "record_video":
        monkeypatch.setattr(sys, "argv", ["record_video", *argv])
        runpy.run_module("rl_zoo3.record_video", run_name="__main__")
    else:
        import rl_zoo3.cli

        monkeypatch.setattr(sys, "argv", ["rl_zoo3", script, *argv])
        rl_zoo3.cli.main()


def test_hook_loader_delegates_what_it_does_not_override(tmp_path):
    source = tmp_path / "some_module.py"
    source.write_text("X = 1\n")
    inner = importlib.machinery.SourceFileLoader("some_module", str(source))
    loader = sb3_sbd_zoo_hook._PostImportLoader(inner, ())
    assert loader.get_source("some_module") == "X = 1\n"
    assert loader.get_filename("some_module") == str(source)
    assert loader.is_package("some_module") is False
    assert loader.get_code("some_module") is not None
    with pytest.raises(AttributeError):
        loader.no_such_method  # noqa: B018


def test_hooked_rl_zoo3_modules_keep_their_source():
    import rl_zoo3.utils

    assert isinstance(rl_zoo3.utils.__spec__.loader, sb3_sbd_zoo_hook._PostImportLoader), "the hook loaded it"
    assert "def create_test_env" in inspect.getsource(rl_zoo3.utils)


def test_enjoy_without_display_builds_no_window(monkeypatch):
    calls = []

    def create_test_env(env_id, n_envs=1, stats_path=None, seed=0, log_dir=None, should_render=True, hyperparams=None,
                        env_kwargs=None):  # fmt: skip
        calls.append((env_id, should_render))

    module = types.SimpleNamespace(create_test_env=create_test_env)
    zoo_headless.render_without_display(module)  # type: ignore[arg-type]
    monkeypatch.setattr(zoo_headless, "has_display", lambda: False)
    module.create_test_env("JacoPick-v0", should_render=True)
    module.create_test_env("JacoPick-v0", should_render=True, env_kwargs={"render_mode": "rgb_array"})  # record_video
    module.create_test_env("Pendulum-v1", should_render=True)  # not one of sb3-sbd's envs
    monkeypatch.setattr(zoo_headless, "has_display", lambda: True)
    module.create_test_env("JacoPick-v0", should_render=True)
    assert calls == [("JacoPick-v0", False), ("JacoPick-v0", True), ("Pendulum-v1", True), ("JacoPick-v0", True)]


def test_plots_without_display_are_saved(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(zoo_headless, "has_display", lambda: False)
    module = types.SimpleNamespace(plt=plt)
    zoo_headless.save_plots_without_display(module)  # type: ignore[arg-type]
    module.plt.figure("Training Success Rate")
    module.plt.plot([0, 1], [0, 1])
    module.plt.show()
    plt.close("all")
    assert (tmp_path / "training_success_rate.png").read_bytes()[:4] == b"\x89PNG"
    assert "saved the figure to training_success_rate.png" in capsys.readouterr().err


def write_monitor(run, episodes: int) -> None:
    run.mkdir(parents=True)
    lines = ['#{"t_start": 0.0, "env_id": "JacoPick-v0"}', "r,l,t,is_success"]
    lines += [f"1.0,100,{i}.0,{i % 2}" for i in range(episodes)]
    (run / "0.monitor.csv").write_text("\n".join(lines) + "\n")


def test_plot_train_refuses_an_empty_figure_and_says_which_window_plots(tmp_path):
    """30 episodes against plot_train's 100-episode window: it would save a blank figure and exit 0."""
    argv = ["-a", "sac_sbd", "-e", "JacoPick-v0", "-f", str(tmp_path), "-y", "success"]
    with pytest.raises(SystemExit, match="no run folder of JacoPick-v0"):
        zoo_headless.check_plot_train(argv)
    write_monitor(tmp_path / "sac_sbd" / "JacoPick-v0_1", 30)
    with pytest.raises(SystemExit) as exit_:
        zoo_headless.check_plot_train(argv)
    assert "window of 100 (-w)" in str(exit_.value) and "JacoPick-v0_1: 30" in str(exit_.value)
    assert "rerun with -w 6 (at most 30)" in str(exit_.value)
    assert zoo_headless.check_plot_train([*argv, "-w", "6"]).episode_window == 6


def test_plot_train_without_display_saves_beside_the_runs(tmp_path, monkeypatch, capsys):
    """The README's plot_train, in this process, headless: the curve is drawn and saved under <exp-folder>/<algo>."""
    import importlib

    plot_module = importlib.import_module("rl_zoo3.plots.plot_train")  # rl_zoo3.plots.plot_train is also the function
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(zoo_headless, "has_display", lambda: False)
    write_monitor(tmp_path / "logs" / "sac_sbd" / "JacoPick-v0_1", 30)
    monkeypatch.setattr(plot_module, "plt", plot_module.plt)
    monkeypatch.setattr(plot_module, "plot_train", plot_module.plot_train)
    zoo_headless.save_plots_without_display(plot_module)
    monkeypatch.setattr(
        sys, "argv", ["plot_train", "-a", "sac_sbd", "-e", "JacoPick-v0", "-f", "logs", "-y", "success", "-w", "6"]
    )
    plot_module.plot_train()
    lines = plot_module.plt.gcf().axes[0].get_lines()
    plt.close("all")
    assert len(lines) == 1 and len(lines[0].get_xdata()) == 25, "one run's moving average of 6 over 30 episodes"
    assert (tmp_path / "logs" / "sac_sbd" / "training_success_rate.png").read_bytes()[:4] == b"\x89PNG"
    assert "saved the figure to logs/sac_sbd/training_success_rate.png" in capsys.readouterr().err
