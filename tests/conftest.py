"""Test-wide settings: offscreen rendering through EGL and one torch thread (the suite runs on 2 CPU cores)."""

import os

# Must be set before mujoco creates a rendering context; conftest runs before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

torch.set_num_threads(1)
