"""How close a pose puts the robot to the walls, from the exact wall geometry (no PyBullet).

A start from which the camera already sees a wall nearer than ``collision_depth``, or whose
base overlaps a wall, ends the episode at its first step with the collision reward, so
training, evaluation and the expert would measure the start instead of the policy. Map files
with such a start are refused when they are loaded (`check_start()`), and the simulator
draws a jittered start again instead of driving it
([`CorridorSim.start_pose()`][qexplore.envs.CorridorSim.start_pose]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from qexplore.envs.config import CorridorConfig


class World(Protocol):
    """What the clearance reads of a [`World`][qexplore.envs.World].

    ``worlds.py`` imports this module to check the starts of map files, so the type is named
    by its shape here, not imported.
    """

    @property
    def walls(self) -> Sequence[Any]:
        """The wall boxes ([`Box`][qexplore.envs.Box])."""

    @property
    def start(self) -> tuple[float, float, float]:
        """The start pose (x, y, yaw)."""


class WallBoxes:
    """The wall boxes of a world as arrays, for distances from points.

    Args:
        world: The world whose walls are used.
    """

    def __init__(self, world: World) -> None:
        walls = world.walls
        self.centres = np.array([[b.x, b.y] for b in walls])
        self.yaw = np.array([b.yaw for b in walls])
        self.cos, self.sin = np.cos(self.yaw), np.sin(self.yaw)
        self.half = np.array([[b.length / 2, b.width / 2] for b in walls])
        self.heights = np.array([b.height for b in walls])
        self.corners = np.stack([b.corners() for b in walls])

    def distance2(self, xy: np.ndarray) -> np.ndarray:
        """Squared distance from ``xy`` to each wall box (0 inside a box)."""
        d = np.asarray(xy, dtype=float)[:2] - self.centres
        local = np.stack(
            [d[:, 0] * self.cos + d[:, 1] * self.sin, -d[:, 0] * self.sin + d[:, 1] * self.cos],
            axis=1,
        )
        return (np.maximum(np.abs(local) - self.half, 0.0) ** 2).sum(1)


def _clip(polygon: list[np.ndarray], normal: np.ndarray, offset: float) -> list[np.ndarray]:
    """The part of a convex polygon where ``normal . p >= offset`` (Sutherland-Hodgman)."""
    kept = []
    for a, b in zip(polygon, polygon[1:] + polygon[:1], strict=True):
        da, db = float(normal @ a) - offset, float(normal @ b) - offset
        if da >= 0:
            kept.append(a)
        if da * db < 0:
            kept.append(a + (b - a) * (da / (da - db)))
    return kept


class StartClearance:
    """The depth the camera reads and the gap around the base at a pose of one world.

    Args:
        world: The world.
        config: The camera's mounting and field of view, the base radius and the threshold.
    """

    def __init__(self, world: World, config: CorridorConfig) -> None:
        self.boxes = WallBoxes(world)
        self.config = config

    def view_depth(self, pose: tuple[float, float, float]) -> float:
        """The smallest depth (metres along the optical axis) of a wall in the camera's view.

        This is the camera's ``min_depth`` at ``pose`` without the pixel grid, which can only
        read more; ``inf`` when no wall is in view. The floor is not counted: the camera sees
        it no nearer than ``camera_height / tan(vfov / 2)`` (0.76 m by default).
        """
        cfg, boxes = self.config, self.boxes
        x, y, yaw = pose
        ahead = np.array([math.cos(yaw), math.sin(yaw)])
        eye = np.array([x, y]) + cfg.camera_forward * ahead
        half = math.radians(cfg.hfov_deg) / 2
        left, right = yaw + half, yaw - half
        # Inside the view: right of its left edge and left of its right edge.
        edges = (
            np.array([math.sin(left), -math.cos(left)]),
            np.array([-math.sin(right), math.cos(right)]),
        )
        tan_v = math.tan(math.radians(cfg.vfov_deg) / 2)
        distance = np.sqrt(boxes.distance2(eye))
        best = math.inf
        for i in np.argsort(distance, kind="stable"):
            if distance[i] * math.cos(half) >= best:  # depth >= distance * cos(half) in view
                break
            polygon = list(boxes.corners[i] - eye)
            for normal in edges:
                polygon = _clip(polygon, normal, 0.0)
            # A wall lower than the camera enters the view only this far ahead.
            below = (cfg.camera_height - boxes.heights[i]) / tan_v
            if below > 0:
                polygon = _clip(polygon, ahead, below)
            if polygon:
                best = min(best, min(float(ahead @ p) for p in polygon))
        return best

    def base_gap(self, pose: tuple[float, float, float]) -> float:
        """Gap in metres between the base and the nearest wall (negative: they overlap)."""
        return float(
            np.sqrt(self.boxes.distance2(np.asarray(pose[:2])).min()) - self.config.base_radius
        )

    def problem(self, pose: tuple[float, float, float]) -> str | None:
        """Why the first step from ``pose`` would end the episode, or ``None`` if it is clear."""
        cfg = self.config
        gap = self.base_gap(pose)
        if gap <= 0:
            return (
                f"the robot's base (radius {cfg.base_radius:g} m) overlaps a wall: its "
                f"centre is {gap + cfg.base_radius:.3f} m from the nearest wall face"
            )
        depth = self.view_depth(pose)
        if depth < cfg.collision_depth:
            return (
                f"the camera sees a wall {depth:.3f} m ahead, inside the collision "
                f"threshold collision_depth={cfg.collision_depth:g} m"
            )
        return None


def check_start(world: World, config: CorridorConfig, where: str) -> None:
    """Refuse a world whose start would end every episode at its first step.

    Args:
        world: The world.
        config: The robot, camera and collision threshold it will be driven with.
        where: The start as the message should name it, e.g. the file and the marker's cell.

    Raises:
        ValueError: If the base overlaps a wall at the start, or the camera sees a wall
            nearer than ``collision_depth`` there; the message gives the clearance.
    """
    problem = StartClearance(world, config).problem(world.start)
    if problem is not None:
        # Two lines: the cause, then the fix (docs/simulator.md says why at length).
        raise ValueError(
            f"{where} is too close to a wall: {problem}; every episode would end at once.\n"
            "Move the start marker to the middle of 3 or more free cells across, with free "
            "cells ahead, or lower collision_depth."
        )
