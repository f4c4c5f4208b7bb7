import re

import numpy as np
import pytest

from qexplore.envs.maps import load_map, parse_map
from qexplore.envs.worlds import grid_world

GOOD = """; a comment
@cell 0.5   ; trailing comment
@wall_height 1.2
#######
#>....#
#######
"""


def test_parse_valid_map():
    grid = parse_map(GOOD)
    assert grid.cell == 0.5 and grid.wall_height == 1.2
    assert grid.walls.shape == (3, 7)
    assert grid.start == (1, 1) and grid.start_yaw == 0.0
    assert grid.walls[0].all() and not grid.walls[1, 1:6].any()


def test_round_trip_through_text():
    grid = parse_map(GOOD)
    again = parse_map(grid.to_text())
    assert np.array_equal(again.walls, grid.walls) and again.start == grid.start


@pytest.mark.parametrize("marker, yaw", [(">", 0.0), ("^", np.pi / 2), ("<", np.pi),
                                         ("v", -np.pi / 2)])
def test_start_marker_headings(marker, yaw):
    grid = parse_map(GOOD.replace(">", marker))
    assert grid.start_yaw == pytest.approx(yaw)


def test_world_from_map_has_start_at_cell_centre():
    world = grid_world(parse_map(GOOD))
    assert world.start == pytest.approx((0.75, -0.75, 0.0))
    # 3 x 7 border: top row, bottom row and the two side cells merged into 4 boxes.
    assert len(world.walls) == 4


BAD = [
    ("no start marker", "#####\n#...#\n#####\n", 1, 1, "no start marker"),
    ("two start markers", "#####\n#>.<#\n#####\n", 2, 4, "second start marker"),
    ("unknown character", "#####\n#>.x#\n#####\n", 2, 4, "unknown character"),
    ("ragged rows", "#####\n#>..#\n####\n", 3, 5, "ragged row"),
    ("open boundary", "#####\n#>...\n#####\n", 2, 5, "open boundary"),
    ("start on border", "##>##\n#...#\n#####\n", 1, 3, "open boundary"),
    ("unknown header", "@colour red\n#####\n#>..#\n#####\n", 1, 1, "unknown header"),
    ("non-positive cell", "@cell -1\n#####\n#>..#\n#####\n", 1, 7, "positive size"),
    ("zero wall height", "@wall_height 0\n#####\n#>..#\n#####\n", 1, 14, "positive size"),
    ("non-numeric header", "@cell wide\n#####\n#>..#\n#####\n", 1, 7, "needs a number"),
    ("header after grid", "#####\n#>..#\n@cell 1\n#####\n", 3, 1, "before the grid"),
    ("empty grid", "; only a comment\n\n", 2, 1, "empty grid"),
    ("empty file", "", 1, 1, "empty grid"),
]


@pytest.mark.parametrize("name, text, line, col, words", BAD, ids=[b[0] for b in BAD])
def test_violations_name_line_and_column(name, text, line, col, words):
    with pytest.raises(ValueError) as err:
        parse_map(text, source="test.map")
    message = str(err.value)
    assert f"test.map: line {line}, column {col}:" in message, message
    assert words in message


def test_load_map_missing_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_map(tmp_path / "nope.map")


def test_load_map_binary_garbage(tmp_path):
    path = tmp_path / "garbage.map"
    path.write_bytes(b"#####\n\xff\xfe\x00\x01\n")
    with pytest.raises(ValueError, match=re.escape("line 2: the file is not UTF-8")):
        load_map(path)


def test_huge_grid_is_refused():
    text = "#" * 1000 + "\n" + ("#" + "." * 998 + "#\n") * 300 + "#" * 1000 + "\n"
    with pytest.raises(ValueError, match="more than the 250000 allowed"):
        parse_map(text)
