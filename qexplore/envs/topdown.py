"""Top-down pictures of worlds, poses and paths, in pure numpy (no plotting library).

Used by ``render_mode="rgb_array"``, ``qexplore worlds --draw`` and trajectory plots. The
static map is rasterised once per world; each frame stamps the robot and the path's new
segments.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from qexplore._atomic import atomic_path
from qexplore.envs.geometry import World

FLOOR = (245, 245, 240)
GRID = (222, 222, 215)
WALL = (60, 60, 70)
LOW_WALL = (150, 120, 90)
ROBOT = (40, 110, 220)
START = (30, 160, 60)
PATH = (220, 70, 50)


class TopDownRenderer:
    """Rasterises one world seen from above (x to the right, y up, 1 m grid lines).

    Args:
        world: The world to draw.
        max_pixels: Size in pixels of the longer image side.
        robot_radius: Radius of the drawn robot in metres.
    """

    def __init__(self, world: World, max_pixels: int = 640, robot_radius: float = 0.177) -> None:
        self.world = world
        self.robot_radius = robot_radius
        xmin, ymin, xmax, ymax = world.bounds(margin=0.3)
        self.scale = max_pixels / max(xmax - xmin, ymax - ymin)  # pixels per metre
        self.origin = (xmin, ymax)
        self.shape = (
            max(1, round((ymax - ymin) * self.scale)),
            max(1, round((xmax - xmin) * self.scale)),
        )
        self.background = self._draw_map()
        # The background with the start and the last drawn path, which draw() goes on from.
        self._trail_image: np.ndarray | None = None
        self._trail_points = np.empty((0, 2))
        self._trail_start = True

    def to_pixels(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """World metres to (row, col) pixel coordinates (floats)."""
        return (self.origin[1] - np.asarray(y)) * self.scale, (
            np.asarray(x) - self.origin[0]
        ) * self.scale

    def _draw_map(self) -> np.ndarray:
        h, w = self.shape
        image = np.empty((h, w, 3), np.uint8)
        image[:] = FLOOR
        rows, cols = np.mgrid[0:h, 0:w] + 0.5
        xs = cols / self.scale + self.origin[0]
        ys = self.origin[1] - rows / self.scale
        image[
            (np.abs(xs - np.round(xs)) < 0.5 / self.scale)
            | (np.abs(ys - np.round(ys)) < 0.5 / self.scale)
        ] = GRID
        for box in self.world.walls:
            corners = box.corners()
            r0, c0 = self.to_pixels(corners[:, 0].max(), corners[:, 1].max())
            r1, c1 = self.to_pixels(corners[:, 0].min(), corners[:, 1].min())
            window = (
                slice(max(0, int(r0)), min(h, int(r1) + 2)),
                slice(max(0, int(c1)), min(w, int(c0) + 2)),
            )
            dx, dy = xs[window] - box.x, ys[window] - box.y
            cos, sin = math.cos(box.yaw), math.sin(box.yaw)
            inside = (np.abs(dx * cos + dy * sin) <= box.length / 2) & (
                np.abs(-dx * sin + dy * cos) <= box.width / 2
            )
            image[window][inside] = WALL if box.height >= 0.5 else LOW_WALL
        return image

    def _disc(
        self, image: np.ndarray, x: float, y: float, radius_px: float, colour: Sequence[int]
    ) -> None:
        r, c = self.to_pixels(x, y)
        h, w = image.shape[:2]
        r0, r1 = max(0, int(r - radius_px)), min(h, int(r + radius_px) + 2)
        c0, c1 = max(0, int(c - radius_px)), min(w, int(c + radius_px) + 2)
        if r0 >= r1 or c0 >= c1:
            return
        rr, cc = np.mgrid[r0:r1, c0:c1] + 0.5
        image[r0:r1, c0:c1][(rr - r) ** 2 + (cc - c) ** 2 <= radius_px**2] = colour

    def _line(
        self, image: np.ndarray, points: np.ndarray, width_px: float, colour: Sequence[int]
    ) -> None:
        for (x0, y0), (x1, y1) in zip(points[:-1], points[1:], strict=True):
            n = max(2, int(math.hypot(x1 - x0, y1 - y0) * self.scale / max(width_px, 1)) + 2)
            for t in np.linspace(0, 1, n):
                self._disc(image, x0 + t * (x1 - x0), y0 + t * (y1 - y0), width_px, colour)

    def _robot(
        self, image: np.ndarray, pose: Sequence[float] | np.ndarray, colour: Sequence[int]
    ) -> None:
        x, y, yaw = (float(v) for v in pose)
        self._disc(image, x, y, self.robot_radius * self.scale, colour)
        tip = np.array([[x, y], [x + 0.3 * math.cos(yaw), y + 0.3 * math.sin(yaw)]])
        self._line(image, tip, max(1.0, 0.03 * self.scale), (255, 255, 255))

    def draw(
        self,
        pose: Sequence[float] | np.ndarray | None = None,
        path: np.ndarray | None = None,
        show_start: bool = True,
    ) -> np.ndarray:
        """Draw the map with an optional path (N, 2+) and robot pose; returns (H, W, 3) uint8.

        A path that goes on from the previous call's is drawn on from where that one ended,
        so a video's frames cost the same however long its path grows.
        """
        points = np.empty((0, 2)) if path is None else np.asarray(path)[:, :2]
        image = self._trail(points, show_start).copy()
        if pose is not None:
            self._robot(image, pose, ROBOT)
        return image

    def _trail(self, points: np.ndarray, show_start: bool) -> np.ndarray:
        """The map, the start if shown, and ``points`` drawn as a path (kept for the next call)."""
        drawn = self._trail_points
        if (
            self._trail_image is None
            or show_start != self._trail_start
            or not np.array_equal(points[: len(drawn)], drawn)
        ):
            self._trail_image = self.background.copy()
            if show_start:
                self._robot(self._trail_image, self.world.start, START)
            self._trail_start = show_start
            drawn = points[:0]
        if len(points) > 1:  # the new segments, from the last point already drawn
            self._line(
                self._trail_image,
                points[max(len(drawn) - 1, 0) :],
                max(1.0, 0.025 * self.scale),
                PATH,
            )
        self._trail_points = points.copy()
        return self._trail_image


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 array as a PNG file, atomically; returns the path."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"write_png needs an (H, W, 3) uint8 image, got shape {image.shape}.")
    h, w, _ = image.shape
    raw = b"".join(b"\x00" + image[r].tobytes() for r in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
    with atomic_path(path) as partial:
        partial.write_bytes(png)
    return Path(path)
