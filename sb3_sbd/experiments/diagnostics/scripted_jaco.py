"""
Run the scripted Jaco controllers from the envs' own random starts and print their success rates: the proof
that each task is solvable in its physics (sb3_sbd/envs/jaco/scripted.py; they read the simulator state).

    python -m sb3_sbd scripted_jaco --episodes 50 --composite-episodes 10
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.common.checks import positive_int
from sb3_sbd.envs.jaco.scripted import (
    ScriptedBarMoving,
    ScriptedPick,
    ScriptedPickPushPlace,
    ScriptedPlace,
    ScriptedPush,
    scripted_successes,
)

#: (env id, env arguments, scripted controller) of each single-arm task and arm
PRIMITIVES: tuple[tuple[str, dict[str, str], type], ...] = (
    ("JacoPick-v0", {"arm": "right"}, ScriptedPick),
    ("JacoPick-v0", {"arm": "left"}, ScriptedPick),
    ("JacoPlaceCenter-v0", {}, ScriptedPlace),
    ("JacoPlaceTowardsArm-v0", {}, ScriptedPlace),
    ("JacoPlaceTowardsArm-v0", {"arm": "left"}, ScriptedPlace),
    ("JacoPush-v0", {"arm": "left"}, ScriptedPush),
    ("JacoPush-v0", {"arm": "right"}, ScriptedPush),
)
COMPOSITES: tuple[tuple[str, dict[str, str], type], ...] = (
    ("JacoPickPushPlace-v0", {}, ScriptedPickPushPlace),
    ("JacoBarMoving-v0", {}, ScriptedBarMoving),
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd scripted_jaco", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=positive_int, default=50, help="episodes per primitive task")
    parser.add_argument("--composite-episodes", type=positive_int, default=10, help="episodes per two-arm task")
    args = parser.parse_args(argv)
    for cases, episodes in ((PRIMITIVES, args.episodes), (COMPOSITES, args.composite_episodes)):
        for env_id, kwargs, script in cases:
            count = scripted_successes(env_id, script, range(episodes), **kwargs)
            print(f"{env_id:24s} {kwargs!s:18s} {script.__name__:22s} {count}/{episodes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
