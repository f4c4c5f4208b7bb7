"""Corridor worlds: wall boxes plus a start pose, built-in or from maps and a generator.

A [`World`][qexplore.envs.World] is plain geometry, independent of PyBullet, so it can be drawn,
listed and tested without a simulator. [`resolve_world()`][qexplore.envs.resolve_world] turns the
strings users pass (``"circular"``, ``"path/to/file.map"``, ``"procedural:7"``) into one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from qexplore._suggest import did_you_mean
from qexplore.envs.clearance import check_start
from qexplore.envs.config import CorridorConfig
from qexplore.envs.maps import GridMap, load_map, parse_map

WALL_THICKNESS = 0.1


@dataclass(frozen=True)
class Box:
    """An axis-aligned-in-its-own-frame wall block standing on the floor.

    Attributes:
        x: Centre x in metres.
        y: Centre y in metres.
        length: Extent along the box's own x axis in metres.
        width: Extent along the box's own y axis in metres.
        height: Height in metres.
        yaw: Rotation about the vertical axis in radians.
    """

    x: float
    y: float
    length: float
    width: float
    height: float = 1.0
    yaw: float = 0.0

    def corners(self) -> np.ndarray:
        """The four floor corners, shape (4, 2)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.length / 2, self.width / 2
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])


@dataclass(frozen=True)
class World:
    """A corridor world.

    Attributes:
        name: Short name shown in listings and plots.
        walls: The wall boxes.
        start: Start pose (x, y, yaw) of the robot's base centre.
        description: One line for ``qexplore worlds``.
        centreline: Optional privileged description of the corridor's centre for scripted
            controllers: ``("line", x0, y0, yaw)`` or ``("circle", cx, cy, radius)``.
    """

    name: str
    walls: tuple[Box, ...]
    start: tuple[float, float, float]
    description: str = ""
    centreline: tuple[str, float, float, float] | None = field(default=None)

    def bounds(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        """The bounding box of all walls and the start.

        Args:
            margin: Metres added on every side.

        Returns:
            (xmin, ymin, xmax, ymax) in metres.
        """
        pts = np.concatenate([b.corners() for b in self.walls] + [[self.start[:2]]])
        (xmin, ymin), (xmax, ymax) = pts.min(0), pts.max(0)
        return xmin - margin, ymin - margin, xmax + margin, ymax + margin


# --------------------------------------------------------------------------------------
# Built-in worlds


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


def grid_world(grid: GridMap) -> World:
    """Build a world from a parsed map: wall cells merged into as few boxes as possible."""
    walls = grid.walls
    rows, cols = walls.shape
    used = np.zeros_like(walls)
    boxes = []
    for r in range(rows):
        c = 0
        while c < cols:
            if not walls[r, c] or used[r, c]:
                c += 1
                continue
            end = c
            while end < cols and walls[r, end] and not used[r, end]:
                end += 1
            bottom = r + 1
            while bottom < rows and walls[bottom, c:end].all() and not used[bottom, c:end].any():
                bottom += 1
            used[r:bottom, c:end] = True
            cx, cy = (c + end) / 2 * grid.cell, -(r + bottom) / 2 * grid.cell
            boxes.append(
                Box(cx, cy, (end - c) * grid.cell, (bottom - r) * grid.cell, grid.wall_height)
            )
            c = end
    sr, sc = grid.start
    start = ((sc + 0.5) * grid.cell, -(sr + 0.5) * grid.cell, grid.start_yaw)
    return World(
        Path(grid.name).stem,
        tuple(boxes),
        start,
        f"{rows} x {cols} cell map ({grid.cell:g} m cells) from {grid.name}",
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


# --------------------------------------------------------------------------------------
# Procedural corridor networks


def _corridor_graph(
    nx: int, ny: int, rng: np.random.Generator, extra_edge_prob: float
) -> set[tuple[tuple[int, int], tuple[int, int]]]:
    """Lattice edges: a random spanning tree, dead ends closed, extra edges added."""
    node_ids = [(i, j) for j in range(ny) for i in range(nx)]
    lattice = [((i, j), (i + 1, j)) for (i, j) in node_ids if i + 1 < nx]
    lattice += [((i, j), (i, j + 1)) for (i, j) in node_ids if j + 1 < ny]
    parent = {n: n for n in node_ids}

    def root(n: tuple[int, int]) -> tuple[int, int]:
        while parent[n] != n:
            n = parent[n]
        return n

    edges = set()
    for k in rng.permutation(len(lattice)):
        a, b = lattice[k]
        if root(a) != root(b):
            parent[root(a)] = root(b)
            edges.add(lattice[k])
    for node in node_ids:
        incident = [e for e in lattice if node in e]
        if sum(e in edges for e in incident) == 1:
            spare = [e for e in incident if e not in edges]
            edges.add(spare[rng.integers(len(spare))])
    for e in lattice:
        if e not in edges and rng.random() < extra_edge_prob:
            edges.add(e)
    return edges


def check_generator_settings(
    nodes: tuple[int, int],
    width_range: tuple[float, float],
    extra_edge_prob: float,
    spacing: float = 4.0,
) -> None:
    """Refuse settings of `procedural_grid()` that cannot make a corridor network.

    Raises:
        ValueError: If a lattice side is below 2 nodes, the widths leave no wall between
            neighbouring corridors, or ``extra_edge_prob`` is not a probability.
    """
    nx, ny = nodes
    lo, hi = width_range
    if nx < 2 or ny < 2:
        raise ValueError(f"nodes must be at least (2, 2), got {nodes}.")
    if not 0 < lo <= hi or hi >= spacing - 1.0:
        raise ValueError(
            f"width_range {width_range} must satisfy 0 < min <= max < spacing - 1 "
            f"(spacing {spacing}) so that walls remain between corridors."
        )
    if not 0 <= extra_edge_prob <= 1:
        raise ValueError(f"extra_edge_prob must be in [0, 1], got {extra_edge_prob}.")


def procedural_grid(
    seed: int,
    *,
    nodes: tuple[int, int] = (3, 3),
    spacing: float = 4.0,
    width_range: tuple[float, float] = (1.5, 2.0),
    cell: float = 0.25,
    extra_edge_prob: float = 0.25,
    wall_height: float = 1.0,
) -> GridMap:
    """Generate a closed corridor network on a lattice, as a map.

    A random spanning tree of a ``nodes`` lattice is drawn (randomised Kruskal), dead ends
    are closed by adding an edge to another neighbour, and every remaining lattice edge is
    added with probability ``extra_edge_prob``. The result has loops, turns both ways and
    junctions and no dead end. Each corridor gets its own width from ``width_range``.

    Args:
        seed: Seed of the generator's own ``numpy.random.Generator``.
        nodes: Lattice size (columns, rows), each at least 2.
        spacing: Distance between lattice nodes in metres.
        width_range: (min, max) corridor width in metres.
        cell: Grid cell size in metres.
        extra_edge_prob: Probability of each extra lattice edge.
        wall_height: Wall height in metres.

    Returns:
        The network as a map named ``procedural:<seed>``; the same seed and settings give the
        same map.

    Raises:
        ValueError: If a parameter is out of range.
    """
    check_generator_settings(nodes, width_range, extra_edge_prob, spacing)
    nx, ny = nodes
    lo, hi = width_range
    rng = np.random.default_rng(seed)
    node_ids = [(i, j) for j in range(ny) for i in range(nx)]
    edges = _corridor_graph(nx, ny, rng, extra_edge_prob)
    step = round(spacing / cell)
    margin = round(hi / cell / 2) + 2
    walls = np.ones((margin * 2 + step * (ny - 1) + 1, margin * 2 + step * (nx - 1) + 1), bool)
    centre = {n: (margin + n[1] * step, margin + n[0] * step) for n in node_ids}  # (row, col)
    half = {}
    for e in sorted(edges):
        half[e] = round(rng.uniform(lo, hi) / cell / 2)
        (r0, c0), (r1, c1) = centre[e[0]], centre[e[1]]
        h = half[e]
        walls[min(r0, r1) - h : max(r0, r1) + h + 1, min(c0, c1) - h : max(c0, c1) + h + 1] = False
    ordered = sorted(edges)
    first = ordered[rng.integers(len(ordered))]
    (r0, c0), (r1, c1) = centre[first[0]], centre[first[1]]
    yaw = 0.0 if r0 == r1 else -math.pi / 2  # along the edge: east, or south (row grows)
    start = (r0, c0 + step // 3) if r0 == r1 else (r0 + step // 3, c0)
    return GridMap(walls, start, yaw, cell, wall_height, name=f"procedural:{seed}")


def procedural_world(seed: int, **kwargs: object) -> World:
    """A seeded procedural corridor network, the world named ``procedural:<seed>``.

    Args:
        seed: Generator seed. Seeds from
            [`HELDOUT_SEED_START`][qexplore.envs.HELDOUT_SEED_START] on are the held-out and
            validation networks, which training never draws.
        **kwargs: Generator settings of
            [`procedural_grid()`][qexplore.envs.worlds.procedural_grid] (``nodes``,
            ``width_range``, ``extra_edge_prob``, ...).

    Returns:
        The network's walls and start.

    Raises:
        ValueError: If a generator setting is out of range.

    Examples:
        >>> from qexplore.envs import procedural_world
        >>> world = procedural_world(7)
        >>> world.name
        'procedural:7'
        >>> procedural_world(7) == world
        True
    """
    grid = procedural_grid(seed, **kwargs)  # type: ignore[arg-type]
    world = grid_world(grid)
    return World(grid.name, world.walls, world.start, f"procedural corridor network, seed {seed}")


#: Generator seeds from here on are never drawn for training: the held-out test corridors.
HELDOUT_SEED_START = 1_000_000
#: Seeds from here on: the validation corridors that a run's own evaluation rounds drive (to watch
#: it learn and pick its best checkpoint), never drawn for training and never held out.
VALIDATION_SEED_START = 2_000_000
SPLIT_SEED_START = {"heldout": HELDOUT_SEED_START, "validation": VALIDATION_SEED_START}


@dataclass(frozen=True)
class ProceduralCorridors:
    """A distribution of procedural corridor networks, for training on many corridors.

    A simulator given one draws a new network every ``new_world_every`` episodes. The
    ``train`` split draws generator seeds below
    [`HELDOUT_SEED_START`][qexplore.envs.HELDOUT_SEED_START] with the simulator's own generator; the
    ``heldout`` split goes through the seeds ``HELDOUT_SEED_START + k`` for ``k`` in
    ``range(heldout_count)`` in order, so that tests never see a training corridor and are the same
    for every run. The ``validation`` split does the same from
    [`VALIDATION_SEED_START`][qexplore.envs.VALIDATION_SEED_START]: the networks a run's own test
    rounds drive, so that choosing its best checkpoint never looks at the held-out ones.

    Attributes:
        split: ``"train"``, ``"heldout"`` or ``"validation"``.
        new_world_every: Episodes in each network before the next one is drawn.
        width_range: (min, max) corridor width in metres, per corridor.
        nodes: Lattice size (columns, rows): the number of turns and junctions grows with it.
        extra_edge_prob: Probability of each extra lattice edge (loops and junctions).
        heldout_count: Networks the ``heldout`` or ``validation`` split cycles through.
    """

    split: str = "train"
    new_world_every: int = 1
    width_range: tuple[float, float] = (1.5, 2.0)
    nodes: tuple[int, int] = (3, 3)
    extra_edge_prob: float = 0.25
    heldout_count: int = 20

    def __post_init__(self) -> None:
        if self.split not in ("train", *SPLIT_SEED_START):
            raise ValueError(
                f"split must be one of {['train', *SPLIT_SEED_START]}, got {self.split!r}."
            )
        if self.new_world_every < 1 or self.heldout_count < 1:
            raise ValueError(
                "new_world_every and heldout_count must be >= 1, got "
                f"{self.new_world_every} and {self.heldout_count}."
            )
        check_generator_settings(self.nodes, self.width_range, self.extra_edge_prob)

    @property
    def name(self) -> str:
        """``procedural``, ``procedural:heldout`` or ``procedural:validation``."""
        return "procedural" if self.split == "train" else f"procedural:{self.split}"

    def draw_seed(self, worlds_drawn: int, rng: np.random.Generator) -> int:
        """The generator seed of the ``worlds_drawn``-th network of a simulator.

        Args:
            worlds_drawn: Networks the simulator drew before this one.
            rng: The simulator's generator (the ``train`` split draws from it).

        Returns:
            A seed below [`HELDOUT_SEED_START`][qexplore.envs.HELDOUT_SEED_START] for ``train``,
            else the next seed of the split's cycle.
        """
        if self.split != "train":
            return SPLIT_SEED_START[self.split] + worlds_drawn % self.heldout_count
        return int(rng.integers(HELDOUT_SEED_START))

    def world(self, seed: int) -> World:
        """The network of one generator seed, with these generator settings.

        Args:
            seed: Generator seed.

        Returns:
            The network's walls and start.
        """
        return procedural_world(
            seed,
            nodes=self.nodes,
            width_range=self.width_range,
            extra_edge_prob=self.extra_edge_prob,
        )


def is_test_network(world: str) -> bool:
    """Whether ``world`` names held-out or validation networks, which training never sees."""
    prefix, _, suffix = world.partition(":")
    return prefix == "procedural" and (
        suffix in ("heldout", "validation")
        or (suffix.isdigit() and int(suffix) >= HELDOUT_SEED_START)
    )


def heldout_worlds(count: int = 20) -> list[str]:
    """Names of the first ``count`` held-out procedural networks (never drawn in training).

    Args:
        count: How many networks.

    Returns:
        ``procedural:<seed>`` names, seeds from
        [`HELDOUT_SEED_START`][qexplore.envs.HELDOUT_SEED_START] on.

    Examples:
        >>> from qexplore.envs import heldout_worlds
        >>> heldout_worlds(2)
        ['procedural:1000000', 'procedural:1000001']
    """
    return [f"procedural:{HELDOUT_SEED_START + k}" for k in range(count)]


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
