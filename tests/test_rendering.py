"""An offscreen MuJoCo backend when there is no display, and a render check that fails with a clear message."""

import os
import subprocess
import sys

import pytest

from sb3_sbd.common import rendering


def test_no_display_and_no_choice_picks_egl_or_osmesa(monkeypatch):
    environ = {"PATH": "/usr/bin"}
    monkeypatch.setattr(rendering.sys, "platform", "linux")
    monkeypatch.setattr(rendering, "egl_display_initializes", lambda: True)
    assert rendering.choose_gl_backend(environ) == "egl" and environ["MUJOCO_GL"] == "egl"
    environ = {}
    monkeypatch.setattr(rendering, "egl_display_initializes", lambda: False)
    assert rendering.choose_gl_backend(environ) == "osmesa" and environ["MUJOCO_GL"] == "osmesa"


@pytest.mark.parametrize("environ", [{"MUJOCO_GL": "glfw"}, {"DISPLAY": ":0"}, {"WAYLAND_DISPLAY": "wayland-0"}])
def test_a_users_choice_or_a_display_is_left_alone(monkeypatch, environ):
    monkeypatch.setattr(rendering.sys, "platform", "linux")
    before = dict(environ)
    assert rendering.choose_gl_backend(environ) is None
    assert environ == before


def test_import_sets_the_backend_before_mujoco_reads_it():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    code = "import sb3_sbd, os, mujoco; print(os.environ['MUJOCO_GL'], sb3_sbd.common.rendering.chosen_backend)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.split() in (["egl", "egl"], ["osmesa", "osmesa"])


def test_egl_probe_agrees_with_mujoco():
    """The ctypes probe says yes exactly where mujoco's own EGL context can be made (checked in a fresh process)."""
    code = "from mujoco.egl import GLContext; GLContext(8, 8).free()"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    made = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True).returncode == 0
    assert rendering.egl_display_initializes() is made


def test_check_rendering_renders_a_frame():
    rendering.check_rendering("JacoPick-v0")


def test_egl_probe_leaves_mujocos_display_working():
    rendering.check_rendering("JacoPick-v0")  # mujoco.egl has its display now
    assert rendering.egl_display_initializes()
    rendering.check_rendering("JacoPick-v0")


# gymnasium's OffScreenViewer.__del__ trips over the context it never made
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_check_rendering_names_the_backend_when_it_fails(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    with pytest.raises(RuntimeError, match=r"MuJoCo cannot render JacoPick-v0 \(MUJOCO_GL=no-such-backend, as set\)"):
        rendering.check_rendering("JacoPick-v0")
