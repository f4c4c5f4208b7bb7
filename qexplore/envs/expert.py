"""A scripted expert that stands in for the paper's human labeller.

It reads privileged state (the robot pose and the exact wall geometry) and picks left /
straight / right with this rule:

1. For candidate headings ``yaw + a``, ``a`` in [-``fan_deg``, +``fan_deg``], sample points
   0.3 m to ``lookahead`` metres ahead and compute each point's *clearance*: its distance to
   the nearest wall box.
2. A heading is unsafe if any of its points has clearance below ``safe_clearance``. Each
   heading scores its mean clearance (corridor centres score highest), minus ``heading_cost``
   per radian of turn; unsafe headings score below all safe ones.
3. The best heading is the target: turn left or right if it lies more than half a turn step
   (``angular_speed * control_period / 2``) away, else go straight.
4. If no heading is safe (a dead end, or a wall straight ahead), turn toward the half of the
   fan with the larger mean clearance, as a person would.

In a corridor this keeps the robot on the centre line, follows curves, and takes one branch at
a junction. The rule reads only geometry within ``lookahead`` metres ahead, most of which the
camera sees, so a CNN can learn it from depth.
"""

from __future__ import annotations

import math

import numpy as np

from qexplore.envs.core import CorridorSim
from qexplore.envs.geometry import World


class ClearanceField:
    """Distance from floor points to the nearest wall box of a world (analytic, vectorised)."""

    def __init__(self, world: World) -> None:
        boxes = world.walls
        self._centre = np.array([[b.x, b.y] for b in boxes])
        self._half = np.array([[b.length / 2, b.width / 2] for b in boxes])
        self._cos = np.array([math.cos(b.yaw) for b in boxes])
        self._sin = np.array([math.sin(b.yaw) for b in boxes])

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Clearance (metres, 0 inside a wall) of ``points`` (..., 2)."""
        d = points[..., None, :] - self._centre  # (..., boxes, 2)
        local_x = np.abs(d[..., 0] * self._cos + d[..., 1] * self._sin) - self._half[:, 0]
        local_y = np.abs(-d[..., 0] * self._sin + d[..., 1] * self._cos) - self._half[:, 1]
        outside = np.hypot(np.maximum(local_x, 0), np.maximum(local_y, 0))
        return outside.min(-1)


class Expert:
    """Privileged scripted controller for a `CorridorSim` (see the module docstring).

    Args:
        sim: The simulator (its world and config are read).
        fan_deg: Half-width of the fan of candidate headings in degrees.
        headings: Number of candidate headings.
        lookahead: Distance in metres over which a heading is judged.
        safe_clearance: Minimum clearance (metres) of every point of a safe heading.
        heading_cost: Score penalty per radian away from the current heading.
    """

    def __init__(
        self,
        sim: CorridorSim,
        fan_deg: float = 60.0,
        headings: int = 25,
        lookahead: float = 1.5,
        safe_clearance: float = 0.45,
        heading_cost: float = 0.05,
    ) -> None:
        cfg = sim.config
        self.world = sim.world  # the world the clearance field was built for
        self.field = ClearanceField(sim.world)
        self._offsets = np.radians(np.linspace(-fan_deg, fan_deg, headings))
        self._ranges = np.linspace(0.3, lookahead, 6)
        self.safe_clearance = safe_clearance
        self.heading_cost = heading_cost
        self.deadband = cfg.angular_speed * cfg.control_period / 2

    def scores(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate heading offsets (radians) and their scores at ``pose``."""
        x, y, yaw = (float(v) for v in pose)
        angles = yaw + self._offsets
        px = x + np.cos(angles)[:, None] * self._ranges
        py = y + np.sin(angles)[:, None] * self._ranges
        clearance = self.field(np.stack([px, py], -1))  # (headings, samples)
        score = clearance.mean(1) - self.heading_cost * np.abs(self._offsets)
        unsafe = clearance.min(1) < self.safe_clearance
        score = np.where(unsafe, score - 100.0, score)
        return self._offsets, score

    def act(self, pose: np.ndarray) -> int:
        """The expert's command (0 left, 1 straight, 2 right) at ``pose``."""
        offsets, score = self.scores(pose)
        if score.max() < -50.0:  # every heading is unsafe: turn toward the roomier side
            left, right = score[offsets > 0].mean(), score[offsets < 0].mean()
            return 0 if left >= right else 2
        target = float(offsets[int(np.argmax(score))])
        if target > self.deadband:
            return 0
        if target < -self.deadband:
            return 2
        return 1
