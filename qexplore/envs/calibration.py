"""Calibration of speed and control period against the paper's step counts (Sec. IV.B).

The paper's robot reaches the end of the straight corridor after 30 rewarded steps (test score
30 - 50 = -20, Fig. 6) and needs about 130 steps for one lap of the circular corridor.
`measure()` drives the default robot straight down ``straight`` and follows the centre
line of ``circular`` with a privileged controller, and reports both counts
(``python benchmarks/calibration.py`` prints them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qexplore.envs.config import CorridorConfig
from qexplore.envs.core import CorridorSim
from qexplore.envs.geometry import World


def wrap_angle(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def centreline_action(
    world: World, pose: np.ndarray, config: CorridorConfig, gain: float = 0.8
) -> int:
    """The command that steers toward the world's centre line (privileged, for calibration).

    The desired heading is the centre line's direction corrected by ``gain`` rad per metre of
    cross-track error; the robot turns when the heading error exceeds half a turn step.

    Raises:
        ValueError: If the world has no analytic centre line.
    """
    if world.centreline is None:
        raise ValueError(f"World {world.name!r} has no centre line description.")
    kind, a, b, c = world.centreline
    x, y, yaw = (float(v) for v in pose)
    if kind == "circle":
        angle = math.atan2(y - b, x - a)
        error = math.hypot(x - a, y - b) - c  # > 0: outside the centre line
        desired = angle + math.pi / 2 + gain * error  # counter-clockwise travel
    else:
        lateral = -(x - a) * math.sin(c) + (y - b) * math.cos(c)  # > 0: left of the line
        desired = c - gain * lateral
    error = wrap_angle(desired - yaw)
    deadband = config.angular_speed * config.control_period / 2
    if error > deadband:
        return 0
    if error < -deadband:
        return 2
    return 1


@dataclass
class Calibration:
    """Measured step counts of the default robot.

    Attributes:
        straight_steps: Steps driving straight until the end of ``straight`` ends the episode.
        straight_cause: The termination cause there (1 = depth threshold).
        circular_lap_steps: Steps of one centre-line lap of ``circular`` (None if it crashed).
    """

    straight_steps: int
    straight_cause: int
    circular_lap_steps: int | None


def measure(config: CorridorConfig | None = None, max_steps: int = 400) -> Calibration:
    """Drive the two paper worlds and count steps (see module docstring)."""
    config = config or CorridorConfig(width=160, height=120)
    sim = CorridorSim("straight", config)
    try:
        sim.reset()
        straight_steps, result = 1, sim.step(1)
        while not result.terminated and straight_steps < max_steps:
            straight_steps, result = straight_steps + 1, sim.step(1)
        straight_cause = result.cause
    finally:
        sim.close()
    sim = CorridorSim("circular", config)
    lap: int | None = None
    try:
        result = sim.reset()
        cx, cy = sim.world.centreline[1:3]  # type: ignore[index]
        angle = math.atan2(result.pose[1] - cy, result.pose[0] - cx)
        swept = 0.0
        for steps in range(1, max_steps + 1):
            result = sim.step(centreline_action(sim.world, result.pose, config))
            if result.terminated:
                break
            new_angle = math.atan2(result.pose[1] - cy, result.pose[0] - cx)
            swept += wrap_angle(new_angle - angle)
            angle = new_angle
            if swept >= 2 * math.pi:
                lap = steps
                break
    finally:
        sim.close()
    return Calibration(straight_steps, straight_cause, lap)
