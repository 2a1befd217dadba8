"""The scripted controllers solve the Jaco tasks in their physics: the proof that every task is solvable."""

from __future__ import annotations

import pytest

import sb3_sbd  # noqa: F401  (registers the env ids)
from sb3_sbd.envs.jaco.scripted import (
    ScriptedBarMoving,
    ScriptedPick,
    ScriptedPickPushPlace,
    ScriptedPlace,
    ScriptedPush,
    scripted_successes,
)

PRIMITIVES = [
    ("JacoPick-v0", ScriptedPick, {"arm": "right"}),
    ("JacoPick-v0", ScriptedPick, {"arm": "left"}),
    ("JacoPlaceCenter-v0", ScriptedPlace, {}),
    ("JacoPlaceTowardsArm-v0", ScriptedPlace, {}),
    ("JacoPush-v0", ScriptedPush, {"arm": "left"}),
]
COMPOSITES = [("JacoPickPushPlace-v0", ScriptedPickPushPlace), ("JacoBarMoving-v0", ScriptedBarMoving)]


@pytest.mark.parametrize(("env_id", "script", "kwargs"), PRIMITIVES)
def test_scripted_primitive_solves_a_few_episodes(env_id, script, kwargs):
    assert scripted_successes(env_id, script, range(2), **kwargs) == 2


@pytest.mark.parametrize(("env_id", "script"), COMPOSITES)
def test_scripted_schedule_solves_an_episode(env_id, script):
    assert scripted_successes(env_id, script, [0]) == 1


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "script", "kwargs"), PRIMITIVES)
def test_scripted_primitive_solves_at_least_45_of_50(env_id, script, kwargs):
    assert scripted_successes(env_id, script, range(50), **kwargs) >= 45


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "script"), COMPOSITES)
def test_scripted_schedule_solves_at_least_8_of_10(env_id, script):
    assert scripted_successes(env_id, script, range(10)) >= 8
