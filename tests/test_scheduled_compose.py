"""scheduled_compose: the shipped primitives of a task's yml entry under a fixed schedule instead of a meta policy."""

import re

import pytest

from sb3_sbd.experiments import cli
from sb3_sbd.experiments.diagnostics import scheduled_compose


def rates(out: str) -> list[float]:
    """The numbers of the Markdown table's last row."""
    return [float(x) for x in out.strip().splitlines()[-1].strip("| ").split(" | ")]


BOTH_RIGHT = [(False, "ant0/right, ant1/right"), (True, "ant0/right-zfree, ant1/right-zfree")]


@pytest.mark.parametrize(("modular", "names"), BOTH_RIGHT)
def test_ant_push_runs_both_ants_right(capsys, modular, names):
    argv = ["scheduled_compose", "--env", "AntPush-v0", "--episodes", "2", *(["--modular"] if modular else [])]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert f"both ants right ({names}), z = 0, 2 episodes" in out
    assert "| box moved 1 m | box turned | part 0 at goal | part 1 at goal | ant0 lagged | ant fell | success |" in out
    row = rates(out)
    assert len(row) == 7 and all(rate in (0.0, 0.5, 1.0) for rate in row)  # two episodes
    assert row[0] == 1.0, "both shipped right primitives walk the box at least 1 m towards its goal"


def test_the_right_skill_is_found_by_its_direction():
    assert scheduled_compose.right_skill(["ant1/up", "ant1/right-zfree", "ant1/left"]) == "ant1/right-zfree"
    with pytest.raises(ValueError, match="No right primitive"):
        scheduled_compose.right_skill(["ant/up", "ant/upright"])


def test_pick_push_place_schedule_switches_to_place(capsys):
    assert cli.main(["scheduled_compose", "--episodes", "1", "--switch", "10"]) == 0
    out = capsys.readouterr().out
    match = re.search(r"success (\S+) \+- \S+ over 1 episodes; .* in (\d) of 1, at step (\d+) on average", out)
    assert match is not None, out
    assert float(match.group(1)) in (0.0, 1.0)
    assert int(match.group(3)) <= 10, "placing starts at --switch at the latest"
