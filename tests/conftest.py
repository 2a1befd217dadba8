"""Test-wide settings (offscreen rendering through EGL, one torch thread: the suite runs on 2 CPU cores) and fixtures."""

import os

# Must be set before mujoco creates a rendering context; conftest runs before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest
import torch

torch.set_num_threads(1)


@pytest.fixture
def without_shipped_ants(monkeypatch) -> None:
    """The shipped set without the Ant primitives, as if they had not been shipped (what the method runner sees)."""
    from sb3_sbd.experiments import registry

    names = [name for name in registry.shipped_primitives() if not name.startswith(("ant/", "ant0/", "ant1/"))]
    monkeypatch.setattr(registry, "shipped_primitives", lambda: names)


@pytest.fixture
def without_modules(monkeypatch):
    """
    A function that makes modules unimportable for the test, as if not installed: each name and its submodules
    (already imported ones too) map to None in ``sys.modules``, where an import raises ``ModuleNotFoundError``.
    """
    import sys

    def block(*names: str) -> None:
        for name in names:
            for loaded in [m for m in sys.modules if m == name or m.startswith(name + ".")]:
                monkeypatch.setitem(sys.modules, loaded, None)
            monkeypatch.setitem(sys.modules, name, None)

    return block
