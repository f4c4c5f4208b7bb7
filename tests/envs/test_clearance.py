import math
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import qexplore  # noqa: F401  (registers the ids)
from qexplore.envs import BUILTIN_WORLDS, CorridorConfig, CorridorEnv, CorridorSim, resolve_world
from qexplore.envs.clearance import StartClearance
from qexplore.envs.core import START_DRAWS
from qexplore.envs.geometry import Box, World, grid_world
from qexplore.envs.maps import parse_map
from qexplore.envs.procedural import heldout_worlds
from qexplore.envs.worlds import straight_world
from tests.helpers.envs import SMALL

ROOT = Path(__file__).parents[2]
SHIPPED_MAPS = sorted(
    [
        *ROOT.glob("configs/maps/**/*.map"),
        *ROOT.glob("qexplore/envs/maps/*.map"),
        *ROOT.glob("tests/data/*.map"),
    ]
)
# The start's cell touches the wall south of it: 0.25 m from the base centre, which the
# camera sees about 0.46 m ahead at the edge of its view.
BESIDE_A_WALL = """@cell 0.5
########
#......#
#......#
#>.....#
########
"""
# 0.3 m cells with the start next to the west wall: its face 0.15 m from the base centre,
# inside the base's 0.177 m radius, behind the camera.
ON_A_WALL = """@cell 0.3
##########
#........#
#........#
#>.......#
#........#
#........#
##########
"""


def write(tmp_path, text, name="tight.map"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_map_whose_start_touches_a_wall_is_refused_naming_file_start_and_clearance(tmp_path):
    path = write(tmp_path, BESIDE_A_WALL)
    with pytest.raises(ValueError) as err:
        resolve_world(str(path))
    message = str(err.value)
    assert message.startswith(f"{path}: the start marker (grid row 4, column 2")
    assert re.search(
        r"sees a wall 0\.4\d\d m ahead, inside the collision threshold "
        r"collision_depth=0\.6 m",
        message,
    ), message


def test_the_refusal_names_what_the_simulator_would_measure(tmp_path):
    # The premise: driven anyway, the start reads min_depth below the threshold at reset,
    # as close to the refusal's figure as the pixel grid allows (it can only read more).
    world = grid_world(parse_map(BESIDE_A_WALL, source="tight.map"))
    sim = CorridorSim(world, CorridorConfig(width=160, height=120))
    try:
        measured = sim.reset().min_depth
    finally:
        sim.close()
    expected = StartClearance(world, CorridorConfig()).view_depth(world.start)
    assert measured < 0.6 and expected <= measured < expected + 0.01


def test_a_map_whose_start_overlaps_a_wall_is_refused(tmp_path):
    with pytest.raises(
        ValueError,
        match=r"base \(radius 0\.177 m\) overlaps a wall: its "
        r"centre is 0\.150 m from the nearest wall face",
    ):
        resolve_world(str(write(tmp_path, ON_A_WALL)))


def test_the_envs_check_a_map_against_their_own_threshold(tmp_path):
    path = str(write(tmp_path, BESIDE_A_WALL))
    with pytest.raises(ValueError, match="collision_depth=0.6 m"):
        gym.make("qexplore/Corridor-v0", world=path, **SMALL)
    with pytest.raises(ValueError, match="collision_depth=0.6 m"):
        CorridorEnv(path, **SMALL)
    env = CorridorEnv(path, collision_depth=0.3, **SMALL)
    try:
        assert env.reset()["min_depth"].item() >= 0.3
    finally:
        env.close()


@pytest.mark.parametrize("path", SHIPPED_MAPS, ids=lambda p: p.name)
def test_shipped_maps_load(path):
    assert resolve_world(str(path)).walls


@pytest.mark.parametrize("name", sorted(BUILTIN_WORLDS) + heldout_worlds(5))
def test_builtin_and_heldout_starts_are_clear(name):
    world = resolve_world(name)
    assert StartClearance(world, CorridorConfig()).problem(world.start) is None


def first_clear_draws(world, config, seed, count):
    """The poses start_pose() must give: per reset, the first clear draw of the generator."""
    rng, clearance, poses = np.random.default_rng(seed), StartClearance(world, config), []
    x, y, yaw = world.start
    while len(poses) < count:
        dx, dy = rng.uniform((-config.start_jitter_xy,) * 2, (config.start_jitter_xy,) * 2)
        dyaw = rng.uniform(-config.start_jitter_yaw, config.start_jitter_yaw)
        pose = float(x + dx), float(y + dy), float(yaw + dyaw)
        if clearance.problem(pose) is None:
            poses.append(pose)
    return poses


def test_a_jittered_start_inside_the_threshold_is_drawn_again_never_driven():
    # 0.5 m of jitter in the 1.5 m straight corridor puts about one start in six inside it.
    config = CorridorConfig(start_jitter_xy=0.5, start_jitter_yaw=0.3, **SMALL)
    sim = CorridorSim("straight", config)
    try:
        sim.seed(4)
        results = [sim.reset() for _ in range(30)]
        last = sim._episode_start
    finally:
        sim.close()
    assert all(r.min_depth >= config.collision_depth for r in results)
    assert not any(r.cause for r in results)
    expected = first_clear_draws(sim.world, config, 4, 30)
    assert [tuple(np.float32(v) for v in r.pose) for r in results] == [
        tuple(np.float32(v) for v in pose) for pose in expected
    ]
    assert last == expected[-1]


def test_clear_first_draws_are_the_draws_of_the_generator_unchanged():
    # Small jitter, as in the test episodes of the paper's preset: no draw is refused, so
    # the starts are the generator's draws in order, as without the check.
    config = CorridorConfig(start_jitter_xy=0.1, start_jitter_yaw=0.1, **SMALL)
    sim = CorridorSim("circular", config)
    try:
        sim.seed(7)
        starts = [sim.start_pose() for _ in range(50)]
    finally:
        sim.close()
    rng = np.random.default_rng(7)
    x, y, yaw = sim.world.start
    for start in starts:
        dx, dy = rng.uniform((-0.1, -0.1), (0.1, 0.1))
        assert start == (float(x + dx), float(y + dy), float(yaw + rng.uniform(-0.1, 0.1)))


def test_a_jitter_that_never_clears_the_walls_is_a_clear_error():
    world = straight_world(start_gap=0.1)  # the base overlaps the back wall at the start
    sim = CorridorSim(world, CorridorConfig(start_jitter_xy=0.01, **SMALL))
    try:
        with pytest.raises(
            ValueError,
            match=rf"None of {START_DRAWS} jittered starts in "
            r"world 'straight'.*overlaps a wall.*lower it",
        ):
            sim.reset()
    finally:
        sim.close()


@pytest.mark.parametrize("height", [1.0, 0.1])
def test_a_wall_lower_than_the_camera_counts_only_from_where_it_enters_the_view(height):
    config = CorridorConfig()  # the camera 0.3 m high, 0.04 m ahead of the base centre
    world = World("wall", (Box(5.5, 0.0, 1.0, 3.0, height),), (4.8, 0.0, 0.0))  # face at x=5
    tan_v = math.tan(math.radians(config.vfov_deg) / 2)
    expected = 0.16 if height > 0.3 else (0.3 - height) / tan_v
    assert StartClearance(world, config).view_depth(world.start) == pytest.approx(expected)
