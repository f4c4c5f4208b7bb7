"""Reward functions of the corridor task, beyond the paper's +1 per step.

The paper rewards "every non-collision state with the same score" (+1, -50 on collision);
that stays the default (``reward="paper"``). ``reward="progress"`` pays for motion along the
corridor instead: the step's displacement projected on the local corridor axis, as a
fraction of a full step at the robot's speed (speed times the cosine of the heading error),
so a robot that weaves or turns in place earns less than one that drives along the
corridor. The local axis comes from the orientations of the nearby walls
(`WallAxes`), which works in every world (built-in, map files, procedural) without a
hand-made centre line.
``turn_penalty`` is subtracted from every non-terminal step that turns, ``flip_penalty``
from every non-terminal step that turns the other way than the step before it, and
``clearance_penalty`` from every non-terminal step that ends closer to a wall than
``clearance_margin`` (linearly, the full penalty at contact: `clearance_shortfall()`).
The paper's reward pays the same for a step along the wall as for one down the middle, and
its discount (0.85) sees a collision only a few steps ahead, so nothing in it asks for a
margin from the walls; the clearance term does, from the exact wall geometry (the policy
still sees depth only).

Scores are always also reported with the paper's reward (`paper_score()`), so runs with
different training rewards stay comparable.
"""

from __future__ import annotations

import numpy as np

from qexplore.envs.clearance import WallBoxes
from qexplore.envs.config import REWARDS
from qexplore.envs.geometry import World

__all__ = ["REWARDS", "WallAxes", "clearance_shortfall", "paper_score", "progress_fraction"]


class WallAxes:
    """The walls around a point: the local corridor axis and the distance to the nearest wall.

    Each wall box's long axis is weighted by ``exp(-(d / scale)^2)`` of its distance ``d``
    and the axes are averaged as orientations (doubled angles, so that a wall's two
    directions count the same). Two side walls then outweigh a single end wall close
    behind the robot, and in a curve the axis follows the walls' tangent.

    Args:
        world: The world whose walls are used.
        scale: Distance in metres over which a wall's weight falls by a factor e.
    """

    def __init__(self, world: World, scale: float = 1.0) -> None:
        self.scale = scale
        self.boxes = WallBoxes(world)
        along_x = np.array([b.length >= b.width for b in world.walls])
        yaw = self.boxes.yaw
        doubled = 2 * np.where(along_x, yaw, yaw + np.pi / 2)
        self.orientations = np.stack([np.cos(doubled), np.sin(doubled)], axis=1)

    def clearance(self, xy: np.ndarray) -> float:
        """Distance in metres from ``xy`` to the nearest wall face."""
        return float(np.sqrt(self.boxes.distance2(xy).min()))

    def axis(self, xy: np.ndarray) -> np.ndarray:
        """Unit vector (2,) along the corridor at ``xy`` (sign arbitrary)."""
        distance2 = self.boxes.distance2(xy)
        weights = np.exp(-(distance2 - distance2.min()) / self.scale**2)  # min: no underflow
        x, y = weights @ self.orientations
        angle = 0.5 * np.arctan2(y, x)
        return np.array([np.cos(angle), np.sin(angle)])


def progress_fraction(displacement: np.ndarray, axis: np.ndarray, full_step: float) -> float:
    """|displacement . axis| / full_step, clipped to [0, 1] (0 when the robot cannot move)."""
    if full_step <= 0:
        return 0.0
    return float(min(1.0, abs(float(np.dot(displacement[:2], axis))) / full_step))


def clearance_shortfall(clearance: float, margin: float) -> float:
    """How far inside ``margin`` a clearance is, as a fraction: 0 at ``margin`` or more, 1 at 0.

    Args:
        clearance: Gap in metres between the robot's base and the nearest wall.
        margin: Gap from which on no penalty is due (> 0).
    """
    return float(min(1.0, max(0.0, 1.0 - clearance / margin)))


def paper_score(
    steps: int, terminated: bool, step_reward: float = 1.0, collision_reward: float = -50.0
) -> float:
    """The episode's return under the paper's reward.

    +1 per step, and -50 instead for the last one if the episode terminated.
    """
    return (steps - int(terminated)) * step_reward + int(terminated) * collision_reward
