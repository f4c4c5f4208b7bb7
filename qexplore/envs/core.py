"""The one simulation core behind both env adapters: world, robot, camera, reward.

[`CorridorSim`][qexplore.envs.CorridorSim] owns a PyBullet client (DIRECT unless a GUI is asked
for), builds the world and the robot into it, and implements Table I / Algorithm 1 of the paper: +1
per moving step; -50 and termination when the minimum depth falls below 0.6 m, on wall contact,
or when the robot is stuck. The TorchRL and Gymnasium adapters only convert its outputs.
"""

from __future__ import annotations

import collections
import contextlib
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from qexplore.envs.camera import KinectCamera
from qexplore.envs.clearance import StartClearance
from qexplore.envs.config import CorridorConfig
from qexplore.envs.geometry import World
from qexplore.envs.procedural import ProceduralCorridors
from qexplore.envs.rewards import WallAxes, clearance_shortfall, progress_fraction
from qexplore.envs.robot import Turtlebot
from qexplore.envs.worlds import resolve_source

#: The commands' names by action index: 0 turns left, 1 drives straight, 2 turns right (every
#: command also drives forward).
ACTIONS = ("left", "straight", "right")
_TURN = (1.0, 0.0, -1.0)
# PyBullet silently drops every child past the 16th of a compound shape (its
# MAX_COMPOUND_COLLISION_SHAPES), so walls are built as bodies of at most 16 boxes.
_BOXES_PER_BODY = 16
#: Jittered starts drawn at most this many times per reset before the jitter is refused.
START_DRAWS = 100


@contextlib.contextmanager
def _stdout_silenced() -> Iterator[None]:
    """Send file descriptor 1 to /dev/null for a moment.

    PyBullet's C code prints ``argv[0]=`` to stdout on every connection made with an
    ``options`` string, as ``BulletClient`` always does; in a command's output it lands inside
    tables piped to files.
    """
    if sys.stdout is not None:
        sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout at all (a daemon): nothing to keep clean
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class TerminationCause(IntEnum):
    """Why an episode ended: the ``termination_cause`` entry of an observation.

    Attributes:
        NONE: The episode goes on (or was truncated by the step limit).
        DEPTH: The minimum depth fell below ``collision_depth`` (the paper's test).
        CONTACT: The robot touched a wall.
        STUCK: The robot moved less than ``stuck_distance`` over ``stuck_window`` steps.
    """

    NONE = 0
    DEPTH = 1
    CONTACT = 2
    STUCK = 3


#: How tables name each end of an episode: its cause in lower case, ``step cap`` for none.
END_LABELS = {int(c): c.name.lower() if c else "step cap" for c in TerminationCause}


@dataclass
class StepResult:
    """What the core returns after a reset or a step (numpy, no framework types).

    Attributes:
        depth: Sensor depth (1, H, W) float32 in metres, ``INVALID_DEPTH`` out of range.
        pose: (x, y, yaw) float32 in the world frame.
        min_depth: Minimum rendered depth before range limits (the reward's input).
        cause: A [`TerminationCause`][qexplore.envs.TerminationCause] value.
        reward: The step's reward (0 after a reset).
        terminated: True when ``cause`` is not NONE.
        truncated: True when the step limit was reached without termination.
    """

    depth: np.ndarray
    pose: np.ndarray
    min_depth: float
    cause: int
    reward: float
    terminated: bool
    truncated: bool


def display_available() -> bool:
    """Whether a window can be opened (PyBullet's GUI kills the process otherwise)."""
    return sys.platform in ("win32", "darwin") or bool(os.environ.get("DISPLAY"))


class CorridorSim:
    """Turtlebot 2 + Kinect in a corridor world, stepped with discrete commands.

    Args:
        world: A built-in world name, a ``.map`` path, ``"procedural:<seed>"`` or a World;
            or ``"procedural"`` / a [`ProceduralCorridors`][qexplore.envs.ProceduralCorridors] for a
            new procedural network every ``new_world_every`` episodes (drawn with the instance's
            generator).
        config: Robot, camera and reward settings.
        gui: Open the PyBullet GUI instead of a headless DIRECT client.

    Attributes:
        config: The settings it was built with.
        world: The world being simulated (with a procedural distribution, the current network).
        rng: The generator of every random draw (start jitter, training networks); see
            [`seed()`][qexplore.envs.CorridorSim.seed].
        steps: Steps taken in the current episode.

    Raises:
        ValueError: If the world is unknown or invalid.
        RuntimeError: If ``gui=True`` and there is no display.

    Examples:
        >>> from qexplore.envs import CorridorSim
        >>> sim = CorridorSim("straight")
        >>> result = sim.reset()
        >>> result.depth.shape
        (1, 480, 640)
        >>> sim.step(1).reward
        1.0
        >>> sim.close()
    """

    def __init__(
        self,
        world: str | Path | World | ProceduralCorridors = "straight",
        config: CorridorConfig | None = None,
        *,
        gui: bool = False,
    ) -> None:
        self.config = config or CorridorConfig()
        source = resolve_source(world, self.config)
        self.procedural = source if isinstance(source, ProceduralCorridors) else None
        self.world_seed: int | None = None  # generator seed of the current procedural world
        self.worlds_drawn = 0
        self.episodes = 0
        if isinstance(source, ProceduralCorridors):  # a first network; reset() draws the next
            self.world_seed = source.draw_seed(0, np.random.default_rng(0))
            source = source.world(self.world_seed)
        self.world: World = source
        if gui and not display_available():
            # pybullet.connect(GUI) with no X server kills the interpreter without an exception.
            raise RuntimeError(
                "The PyBullet GUI needs a display (DISPLAY is not set). Use "
                "render_mode='rgb_array' or run under a desktop or Xvfb."
            )
        with _stdout_silenced():
            self.client: BulletClient | None = BulletClient(
                connection_mode=pybullet.GUI if gui else pybullet.DIRECT
            )
        if gui:
            self.client.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
        # The camera comes first: the EGL plugin only draws shapes created after it loads.
        self.camera = KinectCamera(self.client, self.config)
        self._load_world(self.world)
        self.rng = np.random.default_rng()
        self.steps = 0
        # What snapshot() needs to rebuild the episode: its start pose and every command.
        self._episode_start: tuple[float, float, float] | None = None
        self._episode_actions: list[int] = []
        self._trail: collections.deque[np.ndarray] = collections.deque(
            maxlen=self.config.stuck_window + 1
        )

    def _load_world(self, world: World) -> None:
        """Empty the client and build ``world`` and the robot into it."""
        c = self._require_open()
        c.resetSimulation()
        c.setGravity(0, 0, -9.81)
        c.setTimeStep(self.config.physics_timestep)
        self.world = world
        shaped = self.config.reward == "progress" or self.config.clearance_penalty > 0
        self.wall_axes = WallAxes(world) if shaped else None
        self._clearance: StartClearance | None = None  # built by start_pose() when needed
        self.floor = self._build_world()
        self.robot = Turtlebot(c, self.config)
        # Restoring this snapshot on reset makes every episode independent of the previous
        # ones (contact caches included), which keeps resets bitwise reproducible.
        self._initial_state = c.saveState()

    def _use_procedural_world(self, seed: int) -> None:
        if self.procedural is not None and seed != self.world_seed:
            self._load_world(self.procedural.world(seed))
            self.world_seed = seed

    def _build_world(self) -> int:
        """Build the floor and the walls; returns the floor's body id (contact tests skip it)."""
        c = self._require_open()
        xmin, ymin, xmax, ymax = self.world.bounds(margin=5.0)
        floor_col = c.createCollisionShape(pybullet.GEOM_PLANE)
        # The floor is drawn as a thin box reaching 5 m past every wall and the start: the
        # camera must see a floor (the Kinect does), and TinyRenderer drops triangles with a
        # vertex in the camera plane, so no floor corner may come near the robot.
        floor_vis = c.createVisualShape(
            pybullet.GEOM_BOX,
            rgbaColor=[0.6, 0.6, 0.6, 1],
            halfExtents=[(xmax - xmin) / 2, (ymax - ymin) / 2, 0.001],
        )
        floor = c.createMultiBody(
            0, floor_col, floor_vis, basePosition=[(xmin + xmax) / 2, (ymin + ymax) / 2, -0.001]
        )
        walls = self.world.walls
        for i in range(0, len(walls), _BOXES_PER_BODY):
            chunk = walls[i : i + _BOXES_PER_BODY]
            n = len(chunk)
            half = [[b.length / 2, b.width / 2, b.height / 2] for b in chunk]
            pos = [[b.x, b.y, b.height / 2] for b in chunk]
            orn = [c.getQuaternionFromEuler([0, 0, b.yaw]) for b in chunk]
            col = c.createCollisionShapeArray(
                [pybullet.GEOM_BOX] * n,
                halfExtents=half,
                collisionFramePositions=pos,
                collisionFrameOrientations=orn,
            )
            vis = c.createVisualShapeArray(
                [pybullet.GEOM_BOX] * n,
                halfExtents=half,
                visualFramePositions=pos,
                visualFrameOrientations=orn,
            )
            # rgbaColors= in createVisualShapeArray crashes PyBullet 3.2.x for some counts
            # (e.g. 17 or 33 boxes), so the colour is set afterwards.
            body = c.createMultiBody(0, col, vis)
            c.changeVisualShape(body, -1, rgbaColor=[0.85, 0.8, 0.7, 1])
        return floor

    @property
    def closed(self) -> bool:
        """Whether the PyBullet client has been released."""
        return self.client is None

    def _require_open(self) -> BulletClient:
        if self.client is None:
            raise RuntimeError("This corridor simulator is closed; create a new env.")
        return self.client

    def seed(self, seed: int | None) -> None:
        """Reseed the instance's generator and restart a procedural distribution's networks.

        The generator draws the start-pose jitter and the training networks; the held-out and
        validation networks go in order from the first again. A seeded reset then repeats,
        however many episodes came before it.

        Args:
            seed: The generator's seed; ``None`` for a fresh, non-deterministic one.
        """
        self.rng = np.random.default_rng(seed)
        self.worlds_drawn = self.episodes = 0

    def start_pose(self) -> tuple[float, float, float]:
        """The world's start pose with the configured seeded jitter applied.

        A jittered start at which the camera would already see a wall nearer than
        ``collision_depth``, or the base would overlap a wall
        (`StartClearance`), is drawn again from the same
        generator, at most `START_DRAWS` (100) times in all; the first clear draw is
        used. A start that is clear at its first draw is therefore the one drawn without
        the check, and the generator makes the same draws in the same order.

        Returns:
            The start pose (x, y, yaw) in metres and radians.

        Raises:
            ValueError: If all 100 draws are inside the threshold: the jitter is too wide
                for this world's start.
        """
        start = self.world.start
        cfg = self.config
        xy = cfg.start_jitter_xy
        # Offsets along and across a frame: the start heading's, or (no start_jitter_along)
        # the world axes', the same draws as a uniform square of half-width xy.
        along, frame = (
            (xy, 0.0) if cfg.start_jitter_along is None else (cfg.start_jitter_along, start[2])
        )
        if not (along > 0 or xy > 0 or cfg.start_jitter_yaw > 0):
            return float(start[0]), float(start[1]), float(start[2])
        if self._clearance is None:
            self._clearance = StartClearance(self.world, cfg)
        for _ in range(START_DRAWS):
            forward, left = self.rng.uniform((-along, -xy), (along, xy))
            dx = forward * math.cos(frame) - left * math.sin(frame)
            dy = forward * math.sin(frame) + left * math.cos(frame)
            dyaw = self.rng.uniform(-cfg.start_jitter_yaw, cfg.start_jitter_yaw)
            pose = float(start[0] + dx), float(start[1] + dy), float(start[2] + dyaw)
            problem = self._clearance.problem(pose)
            if problem is None:
                return pose
        raise ValueError(
            f"None of {START_DRAWS} jittered starts in world {self.world.name!r} keeps the robot "
            f"clear of the walls (the last one: {problem}). The start jitter "
            f"(start_jitter_xy={xy:g} m, start_jitter_yaw={cfg.start_jitter_yaw:g} rad, "
            f"start_jitter_along={cfg.start_jitter_along}) is too wide for the start "
            f"{tuple(round(v, 3) for v in start)}; lower it."
        )

    def reset(self, pose: tuple[float, float, float] | None = None) -> StepResult:
        """Start an episode at ``pose`` (default: the jittered world start).

        With a procedural distribution, every ``new_world_every``-th reset without a ``pose``
        first builds the next network.

        Args:
            pose: Start pose (x, y, yaw) in metres and radians; ``None`` for the world's start
                with the configured jitter ([`start_pose()`][qexplore.envs.CorridorSim.start_pose]).

        Returns:
            The first observation (reward 0, never terminated).

        Raises:
            ValueError: If no jittered start is clear of the walls (see
                [`start_pose()`][qexplore.envs.CorridorSim.start_pose]).
            RuntimeError: If the simulator is closed.
        """
        client = self._require_open()
        if pose is None and self.procedural is not None:
            if self.episodes % self.procedural.new_world_every == 0:
                self._use_procedural_world(self.procedural.draw_seed(self.worlds_drawn, self.rng))
                self.worlds_drawn += 1
            self.episodes += 1
        client.restoreState(self._initial_state)
        self._episode_start = pose if pose is not None else self.start_pose()
        self._episode_actions = []
        self.robot.place(*self._episode_start)
        self.steps = 0
        self._trail.clear()
        return self._observe(reward=0.0, check=False)

    def step(self, action: int) -> StepResult:
        """Hold one command for a control period and return the outcome.

        Args:
            action: 0 = turn left, 1 = straight, 2 = turn right.

        Returns:
            The observation, reward and end flags after the step.

        Raises:
            ValueError: If ``action`` is not 0, 1 or 2.
            RuntimeError: If the simulator is closed, or no episode was started with
                [`reset()`][qexplore.envs.CorridorSim.reset].
        """
        client = self._require_open()
        if action not in (0, 1, 2):
            raise ValueError(f"action must be 0 (left), 1 (straight) or 2 (right), got {action!r}.")
        cfg = self.config
        if not self._trail:
            raise RuntimeError("Call reset() before step().")
        before = self._trail[-1]
        self.robot.drive(cfg.linear_speed, _TURN[action] * cfg.angular_speed)
        for _ in range(cfg.substeps):
            client.stepSimulation()
        self.steps += 1
        self._episode_actions.append(action)
        result = self._observe(reward=cfg.step_reward, check=True)
        if not result.terminated:
            result.reward = self._shaped_reward(result.pose[:2] - before, action)
        return result

    def _shaped_reward(self, displacement: np.ndarray, action: int) -> float:
        """The configured reward of a non-terminal step (the paper's: ``step_reward``)."""
        cfg = self.config
        reward = cfg.step_reward
        if cfg.reward == "progress" and self.wall_axes is not None:
            axis = self.wall_axes.axis(self._trail[-1])
            reward *= progress_fraction(displacement, axis, cfg.linear_speed * cfg.control_period)
        if _TURN[action] != 0.0:
            reward -= cfg.turn_penalty
        # step() has appended this step's command, so the one before it is [-2].
        if cfg.flip_penalty > 0 and len(self._episode_actions) > 1:
            if _TURN[action] * _TURN[self._episode_actions[-2]] < 0:
                reward -= cfg.flip_penalty
        if cfg.clearance_penalty > 0 and self.wall_axes is not None:
            gap = self.wall_axes.clearance(self._trail[-1]) - cfg.base_radius
            reward -= cfg.clearance_penalty * clearance_shortfall(gap, cfg.clearance_margin)
        return reward

    def snapshot(self) -> dict[str, Any]:
        """Everything `restore()` needs to bring a sim of the same world back to this moment.

        PyBullet cannot serialise its solver state, so the snapshot holds the episode's start
        pose and commands instead, and [`restore()`][qexplore.envs.CorridorSim.restore] replays
        them: the simulation is deterministic, so the replayed state is bitwise the same.

        Returns:
            Plain Python values (the start pose, the commands, the generator's state and the
            procedural network drawn), which pickle and JSON take.
        """
        return {
            "episode_start": self._episode_start,
            "actions": list(self._episode_actions),
            "rng": self.rng.bit_generator.state,
            "world_seed": self.world_seed,
            "worlds_drawn": self.worlds_drawn,
            "episodes": self.episodes,
        }

    def restore(self, snapshot: dict[str, Any]) -> StepResult | None:
        """Return to the moment of a snapshot (the same world and config).

        Args:
            snapshot: What [`snapshot()`][qexplore.envs.CorridorSim.snapshot] returned.

        Returns:
            The observation of that moment, or ``None`` if the snapshot precedes any reset.

        Raises:
            ValueError: If the snapshot is malformed or its commands end the episode early
                (it came from another world or config).
        """
        try:
            start, actions, rng = snapshot["episode_start"], snapshot["actions"], snapshot["rng"]
        except (KeyError, TypeError):
            raise ValueError(
                "Not a CorridorSim snapshot: it needs episode_start, actions and rng."
            ) from None
        result = None
        if snapshot.get("world_seed") is not None:
            self._use_procedural_world(int(snapshot["world_seed"]))
        self.worlds_drawn = int(snapshot.get("worlds_drawn", 0))
        self.episodes = int(snapshot.get("episodes", 0))
        if start is not None:
            result = self.reset(tuple(start))
            for i, action in enumerate(actions):
                if result.terminated or result.truncated:
                    raise ValueError(
                        f"The snapshot's episode ends after {i} of its "
                        f"{len(actions)} commands here: it was taken in another "
                        "world or with another config."
                    )
                result = self.step(int(action))
        self.rng.bit_generator.state = rng
        return result

    def _observe(self, reward: float, check: bool) -> StepResult:
        cfg = self.config
        pose, (position, quaternion) = self.robot.pose()
        metric = self.camera.render_metric(position, quaternion)
        min_depth = float(metric.min())
        self._trail.append(pose[:2])
        cause = self._termination(min_depth) if check else TerminationCause.NONE
        terminated = cause != TerminationCause.NONE
        truncated = (
            not terminated
            and cfg.max_episode_steps is not None
            and self.steps >= cfg.max_episode_steps
        )
        return StepResult(
            depth=self.camera.apply_range(metric)[None],
            pose=pose,
            min_depth=min_depth,
            cause=int(cause),
            reward=cfg.collision_reward if terminated else reward,
            terminated=terminated,
            truncated=bool(truncated),
        )

    def _termination(self, min_depth: float) -> TerminationCause:
        """Depth threshold first (the paper's test), then contact, then lack of progress."""
        cfg = self.config
        if min_depth < cfg.collision_depth:
            return TerminationCause.DEPTH
        if self.touching_wall():
            return TerminationCause.CONTACT
        if len(self._trail) > cfg.stuck_window:  # the trail holds the last window+1 poses
            moved = float(np.linalg.norm(self._trail[-1] - self._trail[0]))
            if moved < cfg.stuck_distance:
                return TerminationCause.STUCK
        return TerminationCause.NONE

    def touching_wall(self) -> bool:
        """Whether any part of the robot is in contact with a wall."""
        client = self._require_open()
        return any(
            point[2] != self.floor for point in client.getContactPoints(bodyA=self.robot.body)
        )

    def close(self) -> None:
        """Disconnect the PyBullet client. Safe to call more than once."""
        if self.client is not None:
            try:
                self.client.disconnect()
            except pybullet.error:
                pass  # already disconnected (e.g. the GUI window was closed by the user)
            self.client = None
