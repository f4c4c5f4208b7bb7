import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qexplore.envs import CorridorConfig
from qexplore.envs.geometry import grid_world
from qexplore.envs.maps import MAX_CELLS, load_map, parse_map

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


@pytest.mark.parametrize(
    "marker, yaw", [(">", 0.0), ("^", np.pi / 2), ("<", np.pi), ("v", -np.pi / 2)]
)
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
    ("non-positive cell", "@cell -1\n#####\n#>..#\n#####\n", 1, 7, "in (0, 10], got -1"),
    ("zero wall height", "@wall_height 0\n#####\n#>..#\n#####\n", 1, 14, "in (0, 10]"),
    ("huge cell", "@cell 1e30\n#####\n#>..#\n#####\n", 1, 7, "in (0, 10], got 1e30"),
    ("cell overflowing", "@cell 1e308\n#####\n#>..#\n#####\n", 1, 7, "in (0, 10]"),
    ("nan cell", "@cell nan\n#####\n#>..#\n#####\n", 1, 7, "in (0, 10], got nan"),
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
    (tmp_path / "dir.map").mkdir()
    with pytest.raises(ValueError, match="is a folder, not a map file"):
        load_map(tmp_path / "dir.map")


def test_a_byte_order_mark_is_read_past(tmp_path):
    path = tmp_path / "bom.map"
    path.write_bytes(b"\xef\xbb\xbf@cell 0.4\n#####\n#>..#\n#####\n")  # as Notepad saves it
    assert load_map(path).cell == 0.4
    path.write_bytes(b"\xef\xbb\xbfab\n\xff")
    with pytest.raises(ValueError, match=re.escape("line 2: the file is not UTF-8 text (byte 6)")):
        load_map(path)  # counted in the file, mark included


def test_load_map_binary_garbage(tmp_path):
    path = tmp_path / "garbage.map"
    path.write_bytes(b"#####\n\xff\xfe\x00\x01\n")
    with pytest.raises(ValueError, match=re.escape("line 2: the file is not UTF-8")):
        load_map(path)


def test_huge_grid_is_refused():
    text = "#" * 1000 + "\n" + ("#" + "." * 998 + "#\n") * 300 + "#" * 1000 + "\n"
    with pytest.raises(ValueError, match="more than the 250000 allowed"):
        parse_map(text)


# Property-based: whatever bytes a user hands us, the loader answers fast with a world or a
# ValueError, and never hangs or takes the interpreter down.
_cells = st.sampled_from(list("#.>v<^ S?x\t"))
_rows = st.lists(st.text(_cells, min_size=0, max_size=40), min_size=0, max_size=30)
_headers = st.lists(
    st.sampled_from(
        [
            "@cell 0.5",
            "@cell -1",
            "@cell 1e9",
            "@cell nan",
            "@cell",
            "@wall_height 1.0",
            "@wall_height 0",
            "@unknown 3",
            "; comment",
            "@cell 0.5 ; again",
            "",
        ]
    ),
    max_size=4,
)


@settings(max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(headers=_headers, rows=_rows)
def test_random_maps_load_or_raise_value_error(headers, rows):
    text = "\n".join(headers + rows)
    try:
        world = grid_world(parse_map(text))
    except ValueError:
        return
    assert world.walls and np.isfinite([world.start[0], world.start[1], world.start[2]]).all()


@settings(max_examples=100, deadline=2000)
@given(data=st.binary(max_size=3000))
def test_random_bytes_load_or_raise_value_error(data, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "random.map"
    path.write_bytes(data)
    try:
        grid_world(load_map(path))
    except ValueError:
        pass


@settings(max_examples=10, deadline=2000)
@given(cells=st.integers(MAX_CELLS + 1, 4 * MAX_CELLS), height=st.integers(3, 2000))
def test_huge_declared_sizes_are_refused_fast(cells, height):
    # A closed map with one start, valid but for its size: only the size check refuses it,
    # before the cells are read one by one (the deadline).
    width = max(3, -(-cells // height))
    inside = ["#" + "." * (width - 2) + "#"] * (height - 2)
    inside[0] = "#>" + inside[0][2:]
    text = "\n".join(["#" * width, *inside, "#" * width])
    with pytest.raises(
        ValueError,
        match=rf"line 1, column 1: the grid has {height} x {width} "
        rf"cells, more than the {MAX_CELLS} allowed",
    ):
        parse_map(text)


@st.composite
def _walled_grids(draw):
    """A closed rectangle of walls with random inside cells and one start marker."""
    rows, cols = draw(st.integers(3, 12)), draw(st.integers(3, 12))
    inside = [[draw(st.sampled_from("#..")) for _ in range(cols - 2)] for _ in range(rows - 2)]
    r, c = draw(st.integers(0, rows - 3)), draw(st.integers(0, cols - 3))
    inside[r][c] = draw(st.sampled_from("><^v"))
    return ["#" * cols] + ["#" + "".join(row) + "#" for row in inside] + ["#" * cols]


@settings(max_examples=15, deadline=5000, suppress_health_check=[HealthCheck.too_slow])
@given(rows=_walled_grids())
def test_random_walled_maps_build_and_step_in_pybullet(rows):
    from qexplore.envs.core import CorridorSim

    world = grid_world(parse_map("\n".join(rows)))
    sim = CorridorSim(world, CorridorConfig(width=32, height=24))
    try:
        result = sim.step(1) if not sim.reset().terminated else None
        assert result is None or np.isfinite(result.depth).all()
    finally:
        sim.close()
