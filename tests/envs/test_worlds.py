import math

import numpy as np
import pytest

from qexplore.envs import BUILTIN_WORLDS, resolve_world
from qexplore.envs.procedural import procedural_grid, procedural_world
from qexplore.envs.topdown import TopDownRenderer, write_png


@pytest.mark.parametrize("name", sorted(BUILTIN_WORLDS))
def test_builtin_worlds_resolve(name):
    world = resolve_world(name)
    assert world.name == name and world.walls and len(world.start) == 3


def test_unknown_world_lists_valid_names():
    with pytest.raises(ValueError) as err:
        resolve_world("spiral")
    for name in ("straight", "circular", "pretrain", "procedural:<seed>", ".map"):
        assert name in str(err.value)


@pytest.mark.parametrize("bad", ["procedural:", "procedural:x", "procedural:-1", "procedural:²"])
def test_bad_procedural_names(bad):
    with pytest.raises(ValueError, match="non-negative integer seed"):
        resolve_world(bad)


def test_map_path_resolves(map_path):
    world = resolve_world(str(map_path))
    assert world.name == "square_loop"


def test_procedural_is_seeded():
    a, b, c = procedural_grid(3), procedural_grid(3), procedural_grid(4)
    assert np.array_equal(a.walls, b.walls) and a.start == b.start
    assert not np.array_equal(a.walls, c.walls)


def _neighbours(free, r, c):
    return [
        (r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)) if free[r + dr, c + dc]
    ]


@pytest.mark.parametrize("seed", range(10))
def test_procedural_networks_are_closed_connected_and_loopy(seed):
    grid = procedural_grid(seed)
    free = ~grid.walls
    assert grid.walls[0].all() and grid.walls[-1].all()
    assert grid.walls[:, 0].all() and grid.walls[:, -1].all()
    assert free[grid.start]
    # Connected: a flood fill from the start reaches every free cell.
    seen, todo = {grid.start}, [grid.start]
    while todo:
        for n in _neighbours(free, *todo.pop()):
            if n not in seen:
                seen.add(n)
                todo.append(n)
    assert len(seen) == free.sum()
    # Loops: a planar grid graph has a cycle iff edges > nodes - 1 (Euler's formula).
    edges = (free[1:, :] & free[:-1, :]).sum() + (free[:, 1:] & free[:, :-1]).sum()
    assert edges > free.sum()


def test_procedural_width_range_is_respected():
    with pytest.raises(ValueError, match="width_range"):
        procedural_grid(0, width_range=(2.0, 1.0))
    world = procedural_world(0, width_range=(1.5, 1.5))
    assert world.walls


def test_circular_start_is_on_the_centre_line():
    world = resolve_world("circular")
    kind, cx, cy, radius = world.centreline
    assert kind == "circle"
    assert math.hypot(world.start[0] - cx, world.start[1] - cy) == pytest.approx(radius)


def test_topdown_png(tmp_path):
    world = resolve_world("circular")
    renderer = TopDownRenderer(world, max_pixels=200)
    image = renderer.draw(pose=world.start, path=np.array([[2.5, 0.0], [2.4, 0.5]]))
    assert image.dtype == np.uint8 and image.shape[2] == 3 and max(image.shape[:2]) == 200
    # Wall pixels exist and the robot colour is drawn.
    assert (image == (60, 60, 70)).all(-1).any()
    assert (image == (40, 110, 220)).all(-1).any()
    path = write_png(tmp_path / "w.png", image)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_topdown_frames_of_a_growing_path_equal_frames_drawn_from_scratch():
    """draw() goes on from the previous call's path; each frame is still the whole picture."""
    world = resolve_world("circular")
    kept = TopDownRenderer(world, max_pixels=120)
    angles = np.linspace(0, 2.5, 40)
    lap = np.stack([2.5 * np.cos(angles), 2.5 * np.sin(angles), angles + np.pi / 2], axis=1)
    other = lap[::-1] * [1, -1, 1]  # a new episode: a path that does not go on from the last
    # A path growing, another longer one, shorter ones, the start hidden, one point.
    draws = (
        [(lap, n, True) for n in (1, 2, 3, 10)]
        + [(other, n, True) for n in (25, 40)]
        + [(other, 10, False), (lap, 40, False), (lap, 40, True), (lap, 1, True)]
    )
    for path, n, show_start in draws:
        frame = kept.draw(path[n - 1], path[:n], show_start=show_start)
        fresh = TopDownRenderer(world, max_pixels=120).draw(
            path[n - 1], path[:n], show_start=show_start
        )
        assert np.array_equal(frame, fresh)
    assert not np.array_equal(kept.draw(lap[-1], lap), kept.draw(lap[-1], lap[:2]))
