"""Procedural corridor networks: the seeded generator, its seed splits and their distributions.

[`procedural_grid()`][qexplore.envs.procedural.procedural_grid] draws a closed corridor network on a
lattice from a seed, [`procedural_world()`][qexplore.envs.procedural_world] makes it a
[`World`][qexplore.envs.World]. Seeds from [`HELDOUT_SEED_START`][qexplore.envs.HELDOUT_SEED_START]
on are the held-out and validation networks, which training never draws;
[`ProceduralCorridors`][qexplore.envs.ProceduralCorridors] is a distribution of networks over one
split.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qexplore.envs.geometry import World, grid_world
from qexplore.envs.maps import GridMap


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
            [`procedural_grid()`][qexplore.envs.procedural.procedural_grid] (``nodes``,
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
