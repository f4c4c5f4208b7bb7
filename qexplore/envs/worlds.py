"""Built-in corridor worlds, and the turning of world arguments into worlds.

The built-in worlds are [`BUILTIN_WORLDS`][qexplore.envs.BUILTIN_WORLDS].
[`resolve_world()`][qexplore.envs.resolve_world] turns the strings users pass (``"circular"``,
``"path/to/file.map"``, ``"procedural:7"``) into a [`World`][qexplore.envs.World].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from qexplore._suggest import did_you_mean
from qexplore.envs.clearance import check_start
from qexplore.envs.config import CorridorConfig
from qexplore.envs.geometry import Box, World, grid_world
from qexplore.envs.maps import load_map, parse_map
from qexplore.envs.procedural import SPLIT_SEED_START, ProceduralCorridors, procedural_world

WALL_THICKNESS = 0.1


def straight_world(
    length: float = 5.0, width: float = 1.5, start_gap: float = 0.6, wall_height: float = 1.0
) -> World:
    """A straight dead-end corridor (paper Fig. 3a).

    Args:
        length: Distance from the back wall's face to the end wall's face in metres.
        width: Free width between the side walls in metres.
        start_gap: Distance from the back wall's face to the start position in metres.
        wall_height: Wall height in metres.
    """
    t, h = WALL_THICKNESS, wall_height
    walls = (
        Box(length / 2, width / 2 + t / 2, length + 2 * t, t, h),
        Box(length / 2, -width / 2 - t / 2, length + 2 * t, t, h),
        Box(-t / 2, 0.0, t, width, h),
        Box(length + t / 2, 0.0, t, width, h),
    )
    return World(
        "straight",
        walls,
        (start_gap, 0.0, 0.0),
        f"straight dead-end corridor, {length:g} m x {width:g} m (paper Fig. 3a)",
        ("line", 0.0, 0.0, 0.0),
    )


def arc_walls(
    radius: float,
    height: float,
    outside: bool,
    centre: tuple[float, float] = (0, 0),
    start: float = 0.0,
    end: float = 2 * math.pi,
    step: float = math.pi / 24,
) -> list[Box]:
    """Thin boxes whose corridor-side faces approximate an arc of a circle.

    Args:
        radius: Radius of the corridor-side face in metres.
        height: Wall height in metres.
        outside: True for a wall outside the corridor (the corridor is at smaller radius).
        centre: Centre of the circle.
        start: First angle of the arc in radians.
        end: Last angle of the arc in radians.
        step: Angle covered by one box.
    """
    segments = max(1, round((end - start) / step))
    step = (end - start) / segments
    # Each box's face is a chord of the arc, a little longer so neighbours overlap.
    chord = 2 * radius * math.tan(step / 2) + 0.02
    r = radius + (WALL_THICKNESS / 2 if outside else -WALL_THICKNESS / 2)
    return [
        Box(
            centre[0] + r * math.cos(a),
            centre[1] + r * math.sin(a),
            WALL_THICKNESS,
            chord,
            height,
            a,
        )
        for a in (start + (i + 0.5) * step for i in range(segments))
    ]


def circular_world(
    radius: float = 2.5, width: float = 1.5, segments: int = 48, wall_height: float = 1.0
) -> World:
    """A closed ring corridor with curved walls (paper Fig. 3b).

    The ring is narrow enough that circling on the spot hits a wall, as the paper requires.

    Args:
        radius: Radius of the corridor's centre line in metres.
        width: Free width between the inner and outer wall in metres.
        segments: Number of straight pieces per wall circle.
        wall_height: Wall height in metres.
    """
    step = 2 * math.pi / segments
    walls = arc_walls(radius + width / 2, wall_height, outside=True, step=step)
    walls += arc_walls(radius - width / 2, wall_height, outside=False, step=step)
    return World(
        "circular",
        tuple(walls),
        (radius, 0.0, math.pi / 2),
        f"closed ring corridor, centre-line radius {radius:g} m, width {width:g} m (paper Fig. 3b)",
        ("circle", 0.0, 0.0, radius),
    )


def wall_along(
    p0: Sequence[float] | np.ndarray,
    p1: Sequence[float] | np.ndarray,
    normal: Sequence[float] | np.ndarray,
    height: float,
) -> Box:
    """A thin wall whose face is the segment p0-p1, extending on the side of ``normal``."""
    (x0, y0), (x1, y1) = p0, p1
    t = WALL_THICKNESS
    return Box(
        (x0 + x1) / 2 + normal[0] * t / 2,
        (y0 + y1) / 2 + normal[1] * t / 2,
        math.hypot(x1 - x0, y1 - y0) + 0.02,
        t,
        height,
        math.atan2(y1 - y0, x1 - x0),
    )


def pretrain_world(
    small_radius: float = 2.0,
    large_radius: float = 3.2,
    length: float = 7.0,
    width: float = 1.5,
    wall_height: float = 1.0,
) -> World:
    """The CNN pre-training world: a loop with two different curved ends and a crossing.

    Two half circles of centre-line radius ``small_radius`` and ``large_radius`` (bracketing,
    not copying, the circular world's 2.5 m), ``length`` apart, are joined by their common
    tangents; a corridor across the middle makes two T-junctions. The robot meets straights,
    curves of two curvatures and junctions. RL never runs here.

    Args:
        small_radius: Centre-line radius of the left end in metres.
        large_radius: Centre-line radius of the right end in metres.
        length: Distance between the two circle centres in metres.
        width: Corridor width in metres.
        wall_height: Wall height in metres.
    """
    h, half, mid = wall_height, width / 2, length / 2
    c1, c2 = np.array([0.0, 0.0]), np.array([length, 0.0])
    nx = (small_radius - large_radius) / length
    ny = math.sqrt(1 - nx * nx)
    walls: list[Box] = []
    for n in (np.array([nx, ny]), np.array([nx, -ny])):  # top and bottom tangent straights
        walls.append(
            wall_along(c1 + (small_radius + half) * n, c2 + (large_radius + half) * n, n, h)
        )
        a, b = c1 + (small_radius - half) * n, c2 + (large_radius - half) * n
        at = [a + (x - a[0]) / (b[0] - a[0]) * (b - a) for x in (mid - half, mid + half)]
        walls += [wall_along(a, at[0], -n, h), wall_along(at[1], b, -n, h)]
        if n[1] > 0:
            top = at
        else:
            bottom = at
    walls.append(wall_along(bottom[0], top[0], (-1.0, 0.0), h))  # the crossing corridor
    walls.append(wall_along(bottom[1], top[1], (1.0, 0.0), h))
    angle = math.atan2(ny, nx)  # direction of the top tangent points from each centre
    for centre, radius, start, end in (
        (c1, small_radius, angle, 2 * math.pi - angle),
        (c2, large_radius, -angle, angle),
    ):
        walls += arc_walls(radius + half, h, True, tuple(centre), start, end)
        walls += arc_walls(radius - half, h, False, tuple(centre), start, end)
    n_bottom = np.array([nx, -ny])
    direction = np.array([ny, nx])  # along the bottom straight, left to right
    x, y = c1 + small_radius * n_bottom + 1.0 * direction
    return World(
        "pretrain",
        tuple(walls),
        (float(x), float(y), math.atan2(nx, ny)),
        f"loop with {small_radius:g} m and {large_radius:g} m curved ends and a crossing "
        "corridor (two T-junctions); CNN pre-training only",
    )


def junctions_world() -> World:
    """A grid corridor network with T-junctions, a crossing and 90 degree turns (shipped map)."""
    text = resources.files("qexplore.envs").joinpath("maps/junctions.map").read_text("utf-8")
    world = grid_world(parse_map(text, source="junctions.map"))
    return World(
        "junctions",
        world.walls,
        world.start,
        "grid corridor network: T-junctions, a crossing, 90 degree turns both ways",
    )


#: The built-in worlds by name, each a function that builds it: ``straight`` (the paper's
#: Fig. 3a), ``circular`` (Fig. 3b), ``pretrain`` (the CNN's pre-training loop with a crossing
#: corridor) and ``junctions`` (a grid network with T-junctions, a crossing and 90 degree
#: turns).
BUILTIN_WORLDS: dict[str, Callable[[], World]] = {
    "straight": straight_world,
    "circular": circular_world,
    "pretrain": pretrain_world,
    "junctions": junctions_world,
}


def resolve_source(
    world: str | Path | World | ProceduralCorridors, config: CorridorConfig | None = None
) -> World | ProceduralCorridors:
    """Like [`resolve_world()`][qexplore.envs.resolve_world], and also the procedural distributions.

    ``"procedural"`` is a new training network every episode, ``"procedural:heldout"`` and
    ``"procedural:validation"`` the held-out or validation networks in turn, as
    [`ProceduralCorridors`][qexplore.envs.ProceduralCorridors] with the default generator settings.
    """
    if isinstance(world, ProceduralCorridors):
        return world
    prefix, _, split = str(world).partition(":")
    if str(world) == "procedural":
        return ProceduralCorridors()
    if prefix == "procedural" and split in SPLIT_SEED_START:
        return ProceduralCorridors(split=split)
    return resolve_world(world, config)


def resolve_world(world: str | Path | World, config: CorridorConfig | None = None) -> World:
    """Turn a world argument into a [`World`][qexplore.envs.World].

    Args:
        world: A [`World`][qexplore.envs.World]; a built-in name (``straight``, ``circular``,
            ``pretrain``, ``junctions``);
            a path to a ``.map`` file; or ``"procedural:<seed>"``.
        config: The robot and camera a map file's start is checked against
            (`check_start()`); ``None`` for the defaults.

    Returns:
        The world.

    Raises:
        TypeError: If ``world`` is neither a string, a path nor a World.
        ValueError: If the name is unknown (the message lists the valid forms), the map
            file is invalid, or its start is inside the collision threshold or touches a
            wall (the message names the file, the start and its clearance).
    """
    if isinstance(world, World):
        return world
    if not isinstance(world, (str, Path)):
        raise TypeError(f"world must be a name, a .map path or a World, got {type(world)}.")
    text = str(world)
    if text in BUILTIN_WORLDS:
        return BUILTIN_WORLDS[text]()
    seed = text.partition(":")[2] if text.startswith("procedural:") else None
    if text == "procedural" or seed in SPLIT_SEED_START:
        raise ValueError(
            f"{text!r} is a set of worlds (for training, or for "
            "`qexplore compare` as heldout:N), not one world; use "
            "'procedural:<seed>' for one network, e.g. 'procedural:0'."
        )
    if seed is not None:
        if not (seed.isascii() and seed.isdigit()):  # isdigit alone takes '²'
            raise ValueError(
                f"Procedural worlds are named 'procedural:<seed>' with a "
                f"non-negative integer seed, got {text!r}."
            )
        return procedural_world(int(seed))
    if text.endswith(".map") or Path(text).is_file():
        grid = load_map(text)
        world = grid_world(grid)
        row, col = grid.start
        check_start(
            world,
            config or CorridorConfig(),
            f"{text}: the start marker (grid row {row + 1}, column {col + 1}, "
            f"at x={world.start[0]:g} m, y={world.start[1]:g} m)",
        )
        return world
    raise ValueError(
        f"Unknown world {text!r}{did_you_mean(text, [*BUILTIN_WORLDS, 'procedural'])}. Use "
        f"one of {sorted(BUILTIN_WORLDS)}, a path to a .map "
        "file, 'procedural:<seed>' (e.g. 'procedural:0'), or for training on many corridors "
        "'procedural' (a new network every episode; a run's evaluation rounds drive validation "
        "networks, and the held-out ones, never seen in training, are 'heldout:N' in "
        "`qexplore compare` and 'procedural:heldout' in `qexplore evaluate`)."
    )
