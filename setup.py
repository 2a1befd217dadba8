"""
Build step that setup.cfg cannot express: put ``sb3_sbd_zoo.pth`` (the RL Zoo hook, see sb3_sbd/zoo.py) at the root
of site-packages, and copy ``hyperparams/*.yml`` into the package so that an installed sb3_sbd finds them.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).parent


class BuildPy(build_py):
    def run(self) -> None:
        super().run()
        build_lib = Path(self.build_lib)
        self.copy_file(str(ROOT / "sb3_sbd_zoo.pth"), str(build_lib / "sb3_sbd_zoo.pth"))
        target = build_lib / "sb3_sbd" / "hyperparams"
        self.mkpath(str(target))
        for config in sorted((ROOT / "hyperparams").glob("*.yml")):
            self.copy_file(str(config), str(target / config.name))


setup(cmdclass={"build_py": BuildPy})
