"""Gymnasium adapter of the corridor simulator (registered as ``qexplore/...-v0``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from qexplore.envs.config import CorridorConfig, make_config
from qexplore.envs.core import CorridorSim, StepResult, display_available
from qexplore.envs.geometry import World
from qexplore.envs.procedural import ProceduralCorridors
from qexplore.envs.topdown import TopDownRenderer


class CorridorGymEnv(gym.Env):
    """A Turtlebot 2 with a Kinect exploring a corridor, as a Gymnasium environment.

    ## Action Space
    ``Discrete(3)``: 0 = turn left, 1 = straight, 2 = turn right.

    ## Observation Space
    ``Box(0, 4, (1, H, W), float32)``: metric depth in metres, 0.0 out of range.
    ``info`` holds ``pose`` (x, y, yaw), ``min_depth`` and ``termination_cause``
    (0 none, 1 depth threshold, 2 contact, 3 stuck).

    ## Rewards
    +1 per moving step, -50 on the terminating step (Table I of the paper). The config's
    ``reward="progress"``, ``turn_penalty``, ``flip_penalty`` and ``clearance_penalty`` shape
    the moving steps (`qexplore.envs.rewards`).

    ## Episode End
    Terminated on minimum depth < 0.6 m, wall contact, or when stuck. The registered ids
    truncate at 1000 steps through Gymnasium's ``TimeLimit``.

    ## Version History
    - v0: initial version.

    Args:
        world: A built-in name, a ``.map`` path, ``"procedural:<seed>"`` or a World.
        render_mode: ``None``, ``"rgb_array"`` (top-down picture) or ``"human"`` (GUI).
        config: A [`CorridorConfig`][qexplore.envs.CorridorConfig].
        **overrides: Fields of [`CorridorConfig`][qexplore.envs.CorridorConfig];
            ``max_episode_steps`` defaults to ``None`` here because ``gymnasium.make`` adds the time
            limit.

    Raises:
        TypeError: If a keyword is not a field of [`CorridorConfig`][qexplore.envs.CorridorConfig]
            (Python's "unexpected keyword argument" wording, which TorchRL's ``GymEnv`` relies on).
        ValueError: If a value is invalid, or a map file's start is inside the collision
            threshold.
        RuntimeError: If ``render_mode="human"`` and there is no display.

    Examples:
        >>> import gymnasium as gym
        >>> import qexplore
        >>> env = gym.make("qexplore/CircularCorridor-v0", width=160, height=120)
        >>> depth, info = env.reset(seed=0)
        >>> depth.shape
        (1, 120, 160)
        >>> env.close()

        Stable-Baselines3 and other Gymnasium libraries train on the frozen CNN's features,
        the observation of qexplore's own trainer, through
        [`FeatureObservation`][qexplore.transforms.FeatureObservation] (docs/simulator.md):

        >>> from qexplore.transforms import FeatureObservation
        >>> env = FeatureObservation(gym.make("qexplore/CircularCorridor-v0", width=160,
        ...                                   height=120))
        >>> env.observation_space.shape
        (19200,)
        >>> env.close()
    """

    # gym.make reads the class's modes: "human" is listed, so that it reaches __init__, which
    # names a missing display, instead of gym.make wrapping rgb_array in pygame's window. An
    # instance lists "human" only where a display exists, so that check_env, which makes the
    # env in each mode its instance lists, works on headless machines.
    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(
        self,
        world: str | Path | World | ProceduralCorridors = "straight",
        render_mode: str | None = None,
        config: CorridorConfig | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(
                f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}."
            )
        if config is None:
            overrides.setdefault("max_episode_steps", None)
        self.config = make_config(config, overrides)
        self.render_mode = render_mode
        self.sim = CorridorSim(world, self.config, gui=render_mode == "human")
        self.metadata = {
            "render_modes": ["rgb_array", *(["human"] if display_available() else [])],
            "render_fps": round(1 / self.config.control_period),
        }
        cfg = self.config
        self.observation_space = spaces.Box(
            0.0, cfg.max_range, (1, cfg.height, cfg.width), np.float32
        )
        self.action_space = spaces.Discrete(3)
        self._topdown: TopDownRenderer | None = None
        self._path: list[np.ndarray] = []

    @property
    def world(self) -> World:
        """The world being simulated."""
        return self.sim.world

    @staticmethod
    def _info(result: StepResult) -> dict[str, Any]:
        return {
            "pose": result.pose,
            "min_depth": result.min_depth,
            "termination_cause": result.cause,
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` also restarts a procedural distribution's networks.

        ``seed`` reseeds the env's generator (``self.np_random``) and the simulator's network
        sequence ([`CorridorSim.seed()`][qexplore.envs.CorridorSim.seed]), so a seeded reset always
        gives the same episode.

        Args:
            seed: Seed of the episode's draws; ``None`` goes on with the current generator.
            options: Not used (Gymnasium's interface).

        Returns:
            The depth image and the info dict (``pose``, ``min_depth``,
            ``termination_cause``).
        """
        super().reset(seed=seed)
        if seed is not None:
            self.sim.seed(seed)
        self.sim.rng = self.np_random
        result = self.sim.reset()
        self._path = [result.pose]
        return result.depth, self._info(result)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold one command for a control period.

        Args:
            action: 0 = turn left, 1 = straight, 2 = turn right.

        Returns:
            ``(depth, reward, terminated, truncated, info)``, as Gymnasium defines them.

        Raises:
            ValueError: If ``action`` is not in the action space.
        """
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (left), 1 (straight) or 2 (right), got {action!r}.")
        result = self.sim.step(int(action))
        self._path.append(result.pose)
        return (
            result.depth,
            float(result.reward),
            result.terminated,
            result.truncated,
            self._info(result),
        )

    def render(self) -> np.ndarray | None:
        """Top-down RGB picture of the world, the path so far and the robot.

        Returns:
            An (H, W, 3) uint8 image with ``render_mode="rgb_array"``, else ``None`` (the
            ``"human"`` mode draws in the PyBullet window).
        """
        if self.render_mode != "rgb_array":
            return None
        if self._topdown is None or self._topdown.world is not self.world:
            self._topdown = TopDownRenderer(self.world)  # a procedural reset changes it
        pose = self._path[-1] if self._path else None
        path = np.stack(self._path) if self._path else None
        return self._topdown.draw(pose, path)

    def close(self) -> None:
        """Release the PyBullet client. Safe to call more than once."""
        self.sim.close()
