"""
MuJoCo's OpenGL backend on a machine without a display.

MuJoCo and gymnasium render through GLFW unless ``MUJOCO_GL`` says otherwise, and GLFW needs a window system: on a
headless Linux machine a render then fails deep inside an episode (or aborts the process). ``import sb3_sbd`` calls
:func:`choose_gl_backend` before it imports mujoco: with no display and no ``MUJOCO_GL`` set by the user, it sets
``MUJOCO_GL=egl`` where a headless EGL display initializes and ``MUJOCO_GL=osmesa`` (software rendering) otherwise.
:func:`check_rendering` renders one frame, so that a script that films at its end can fail before it trains.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Mapping, MutableMapping, Sequence
from typing import Any

from sb3_sbd.common.extras import needs_extra

#: ``EGL_PLATFORM_DEVICE_EXT``: a display on an EGL device, without a window system (what mujoco.egl opens).
_EGL_PLATFORM_DEVICE = 0x313F

#: The backend :func:`choose_gl_backend` set, or None when it left ``MUJOCO_GL`` alone.
chosen_backend: str | None = None


def has_display(environ: Mapping[str, str] = os.environ) -> bool:
    """Whether a window can open: always outside Linux, else when ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set."""
    return not sys.platform.startswith("linux") or bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def egl_display_initializes() -> bool:
    """
    Whether libEGL opens a headless display on one of its devices, as ``mujoco.egl`` will. Asked through ctypes, not
    PyOpenGL: PyOpenGL binds its platform once per process, so a failed EGL attempt through it would rule out OSMesa.
    """
    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return False
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_address = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    display_address = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if not query_address or not display_address:
        return False
    query_devices = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_address)
    platform_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)(display_address)
    egl.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]
    devices = (ctypes.c_void_p * 16)()
    count = ctypes.c_int(0)
    if not query_devices(len(devices), devices, ctypes.byref(count)):
        return False
    major, minor = ctypes.c_int(), ctypes.c_int()
    for device in devices[: count.value]:
        display = platform_display(_EGL_PLATFORM_DEVICE, device, None)
        # Left initialized: a device's display is one per process, so terminating it would also end the display
        # mujoco.egl may already render with (initializing it again is a no-op).
        if display and egl.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
            return True
    return False


def choose_gl_backend(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """
    Pick an offscreen backend when there is no display and the user set no ``MUJOCO_GL``: ``egl``, or ``osmesa``
    where EGL does not initialize. Call it before mujoco is imported (mujoco reads the variable once, on import).

    :param environ: the environment to read and set
    :return: the backend set, or None when ``MUJOCO_GL`` was set already or a display is there
    """
    global chosen_backend
    if environ.get("MUJOCO_GL") or has_display(environ):
        return None
    chosen_backend = "egl" if egl_display_initializes() else "osmesa"
    environ["MUJOCO_GL"] = chosen_backend
    return chosen_backend


def check_rendering(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> None:
    """
    Render one frame of an env offscreen (``render_mode="rgb_array"``).

    :param env_id: a registered env id
    :param env_kwargs: its arguments
    :raises RuntimeError: when the frame cannot be rendered, naming the backend and how to choose another
    """
    import gymnasium as gym

    backend = os.environ.get("MUJOCO_GL")
    try:
        env = gym.make(env_id, render_mode="rgb_array", **(env_kwargs or {}))
        try:
            env.reset(seed=0)
            frame = env.render()
        finally:
            env.close()
    except Exception as error:
        why = "chosen by sb3_sbd: no display" if backend == chosen_backend and backend else "as set"
        raise RuntimeError(
            f"MuJoCo cannot render {env_id} (MUJOCO_GL={backend}, {why}): {type(error).__name__}: {error}. "
            "Set MUJOCO_GL to a backend that works here: egl (GPU or Mesa EGL), osmesa (software, needs libOSMesa) "
            "or glfw (needs a display)."
        ) from error
    if frame is None or getattr(frame, "ndim", 0) != 3:
        raise RuntimeError(f"{env_id} rendered no RGB frame with render_mode='rgb_array' (got {type(frame).__name__})")


__all__ = ["check_rendering", "choose_gl_backend", "chosen_backend", "egl_display_initializes", "has_display"]


def save_video(
    path: str | os.PathLike[str], frames: Sequence[Any], step_hz: float, slowdown: int = 5, hold_seconds: float = 1.0
) -> str:
    """
    Write one frame per env step to an mp4 that a person can follow: played ``slowdown`` times slower than real
    time (the Jaco envs step at 100 Hz, so real time would show a 40-step episode in 0.4 s), the last frame held for
    ``hold_seconds``.

    :param path: the mp4
    :param frames: one RGB frame per env step
    :param step_hz: env steps per second of simulated time (``metadata["render_fps"]`` of sb3-sbd's envs)
    :param slowdown: how many times slower than real time
    :param hold_seconds: how long the last frame stays
    :return: what was written, with its rate, for the caller to print
    :raises ImportError: without imageio-ffmpeg (the extra ``video``)
    """
    import imageio

    with needs_extra("video", "save_video"):
        import imageio_ffmpeg  # noqa: F401  (imageio's mp4 writer)

    if not frames:
        raise ValueError("No frames to write")
    if slowdown < 1:
        raise ValueError(f"slowdown must be a positive integer, got {slowdown}")
    fps = max(1, round(step_hz / slowdown))
    held = [frames[-1]] * round(hold_seconds * fps)
    imageio.mimsave(path, [*frames, *held], fps=fps)  # type: ignore[arg-type]
    return (
        f"{len(frames)} frames, one per env step, at {fps} fps: {1 / slowdown:.2g} of real time (the env steps at "
        f"{step_hz:g} Hz), the last frame held {hold_seconds:g} s"
    )
