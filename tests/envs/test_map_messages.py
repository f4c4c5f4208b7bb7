"""Refusals of a map read at once: its path said once, the start's clearance in two lines."""

import pytest

from qexplore.config import load_config
from qexplore.envs.worlds import resolve_world


def test_a_broken_map_in_a_config_names_its_path_once(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text("x\n")
    with pytest.raises(ValueError) as refused:
        load_config("paper", [f"env.world={bad}"])
    message = str(refused.value)
    assert message.count(str(bad)) == 1
    assert message.endswith(
        "line 1, column 1: unknown character 'x'; use '#' (wall), '.' "
        "(floor) or a start marker (> < ^ v)."
    )


def test_a_start_too_close_to_a_wall_is_said_in_two_lines(tmp_path):
    tight = tmp_path / "tight.map"
    tight.write_text("#####\n#>..#\n#####\n")
    with pytest.raises(ValueError) as refused:
        resolve_world(str(tight))
    cause, fix = str(refused.value).split("\n")
    assert "too close to a wall" in cause and "every episode would end at once" in cause
    assert fix.startswith("Move the start marker") and "collision_depth" in fix
