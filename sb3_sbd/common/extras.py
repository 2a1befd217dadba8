"""
The optional dependencies of sb3-sbd and the extra that installs each: figures and Monitor-log tables (``plots``:
matplotlib, pandas), mp4 videos (``video``: imageio-ffmpeg, the ffmpeg writer of imageio, which the MuJoCo envs need
anyway). The library imports them only inside the functions that need them, through :func:`needs_extra`, so that
``import sb3_sbd`` and everything else work without them, and a function that needs one says which extra to install.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

#: The extras of setup.cfg that the library's lazy imports name, by what they are for.
EXTRAS = {"plots": "figures and Monitor-log tables (matplotlib, pandas)", "video": "mp4 videos (imageio-ffmpeg)"}


def install_hint(extra: str) -> str:
    """
    The command that installs an extra: ``pip install "sb3-sbd[plots]"``.

    :raises ValueError: for a name that is not one of :data:`EXTRAS`
    """
    if extra not in EXTRAS:
        raise ValueError(f"Unknown extra {extra!r}; sb3-sbd's optional dependencies come with: {', '.join(EXTRAS)}")
    return f'pip install "sb3-sbd[{extra}]"'


@contextmanager
def needs_extra(extra: str, purpose: str) -> Iterator[None]:
    """
    Turn a missing module in an import block into an ``ImportError`` that names the extra installing it::

        with needs_extra("plots", "plot_success_curves"):
            from matplotlib.figure import Figure

    Put only the imports in the block: any ``ModuleNotFoundError`` raised in it is reported as the extra's.

    :param extra: one of :data:`EXTRAS`
    :param purpose: what needs it (a function, a command), the start of the message
    :raises ImportError: when a module imported in the block is not installed (the original error is its cause)
    """
    hint = install_hint(extra)  # an unknown extra fails here, installed or not
    try:
        yield
    except ModuleNotFoundError as e:
        missing = (e.name or "an optional dependency").partition(".")[0]
        raise ImportError(f"{purpose} needs {missing}, an optional dependency of sb3-sbd: {hint}", name=e.name) from e
