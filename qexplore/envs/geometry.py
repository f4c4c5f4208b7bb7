"""Corridor geometry: wall boxes, the World they make with a start pose, and a map's World.

A [`World`][qexplore.envs.World] is plain geometry, independent of PyBullet, so it can be drawn,
listed and tested without a simulator. `grid_world()` builds one from a parsed
[`GridMap`][qexplore.envs.GridMap], merging its wall cells into as few boxes as possible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from qexplore.envs.maps import GridMap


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
