"""Settings of the corridor task: robot, Kinect camera, reward and episode limits.

One frozen dataclass holds every number the simulator uses, so that an env can be rebuilt
exactly from its config (checkpoints and run folders store it as a plain dict).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

RENDERERS = ("tiny", "egl", "auto")
#: Reward functions (`qexplore.envs.rewards`).
REWARDS = ("paper", "progress")

#: Value given to depth pixels outside the sensor's valid range, as the Kinect driver does.
INVALID_DEPTH = 0.0
#: How ``qexplore.transforms.DepthDownsample`` pools depth pixels; here, with no torch import,
#: so that a config is checked before torch loads.
DOWNSAMPLE_MODES = ("mean", "min", "nearest")


class SettingError(ValueError):
    """A field of [`CorridorConfig`][qexplore.envs.CorridorConfig] holds a value it refuses.

    Its parts let a wrapper word the refusal its own way (the config's ``env`` section names
    its key) without reading the message.

    Args:
        name: The field.
        value: Its value.
        allowed: What the field takes, e.g. ``"must be >= 0"``.
        message: The whole message, where ``"{name} {allowed}, got {value!r}."`` does not
            say it (a check of two fields).

    Attributes:
        name: The field.
        value: Its value.
        allowed: What the field takes.
    """

    def __init__(self, name: str, value: Any, allowed: str, message: str | None = None) -> None:
        super().__init__(message or f"{name} {allowed}, got {value!r}.")
        self.name, self.value, self.allowed = name, value, allowed

    def __reduce__(self) -> tuple[type, tuple[Any, ...]]:
        # Rebuilt from all its parts: a worker process's refusal reaches its parent whole.
        return type(self), (self.name, self.value, self.allowed, str(self))


@dataclass(frozen=True)
class CorridorConfig:
    """Everything that defines the simulated robot, its sensor and the reward.

    Defaults are a Turtlebot 2 (Kobuki base) with a Kinect v1, calibrated so that the straight
    corridor's end is reached in about 30 steps and one lap of the circular corridor takes
    about 130 steps, as in the paper (Sec. IV.B).

    Every field is checked when the config is built.

    Attributes:
        width: Depth image width in pixels (Kinect v1 native: 640).
        height: Depth image height in pixels (Kinect v1 native: 480).
        hfov_deg: Horizontal field of view in degrees.
        vfov_deg: Vertical field of view in degrees.
        min_range: Nearest valid depth in metres; closer pixels read ``INVALID_DEPTH``.
        max_range: Farthest valid depth in metres; farther pixels read ``INVALID_DEPTH``.
        camera_height: Height of the optical centre above the floor in metres.
        camera_forward: Forward offset of the optical centre from the base centre in metres.
        renderer: ``"tiny"`` (PyBullet's CPU TinyRenderer, works everywhere), ``"egl"``
            (PyBullet's EGL plugin; an error if it does not load) or ``"auto"`` (EGL when it
            loads, else tiny).
        base_radius: Kobuki base radius in metres.
        wheel_radius: Driven wheel radius in metres.
        wheel_separation: Distance between the driven wheels in metres.
        linear_speed: Constant forward speed in m/s (Kobuki limit 0.7).
        angular_speed: Turning rate of the left/right commands in rad/s (Kobuki limit pi).
        control_period: Seconds one command is held, i.e. the length of one env step.
        physics_timestep: PyBullet integration step in seconds.
        collision_depth: Minimum depth (metres) below which the step ends the episode.
        step_reward: Reward of a step that keeps moving.
        collision_reward: Reward of a terminating step (depth threshold, contact or stuck).
        reward: ``"paper"`` (``step_reward`` for every moving step) or ``"progress"``
            (``step_reward`` times the fraction of a full step made along the corridor, see
            `qexplore.envs.rewards`).
        turn_penalty: Subtracted from the reward of every non-terminal turning step.
        flip_penalty: Subtracted from the reward of every non-terminal step that turns the
            other way than the step before it (left right after right, or right after left).
        clearance_penalty: Subtracted, in full at wall contact and linearly less up to
            ``clearance_margin``, from every non-terminal step that ends with the base
            closer than ``clearance_margin`` to a wall (0: the paper's reward).
        clearance_margin: Gap in metres between the base and the nearest wall from which
            on ``clearance_penalty`` is not due.
        stuck_window: Number of steps over which progress is measured for the stuck test.
        stuck_distance: The robot is stuck when it moved less than this (metres) over
            ``stuck_window`` steps.
        max_episode_steps: Steps after which the episode is truncated; ``None`` for no limit
            (the Gymnasium ids leave it to ``TimeLimit``).
        start_jitter_xy: Half-width in metres of the uniform jitter of the start position:
            along both world axes, or only across the start heading when
            ``start_jitter_along`` is set.
        start_jitter_yaw: Half-width in radians of the uniform jitter of the start heading.
        start_jitter_along: Half-width in metres of the jitter along the start heading, drawn
            in the start pose's frame with ``start_jitter_xy`` across it; ``0`` keeps the
            start's distance along the corridor (the paper tests from "the start position").
            ``None`` (the default) jitters the world axes instead.

    Raises:
        SettingError: A ``ValueError``, if a value is out of range (the message names the
            field, the value and the allowed range).

    Examples:
        >>> from qexplore.envs import CorridorConfig
        >>> config = CorridorConfig(width=160, height=120)
        >>> config.substeps
        48
        >>> CorridorConfig.from_dict(config.to_dict()) == config
        True
    """

    width: int = 640
    height: int = 480
    hfov_deg: float = 57.0
    vfov_deg: float = 43.0
    min_range: float = 0.5
    max_range: float = 4.0
    camera_height: float = 0.30
    camera_forward: float = 0.04
    renderer: str = "tiny"
    base_radius: float = 0.177
    wheel_radius: float = 0.035
    wheel_separation: float = 0.230
    linear_speed: float = 0.3
    angular_speed: float = 0.5
    control_period: float = 0.4
    physics_timestep: float = 1.0 / 120.0
    collision_depth: float = 0.6
    step_reward: float = 1.0
    collision_reward: float = -50.0
    reward: str = "paper"
    turn_penalty: float = 0.0
    flip_penalty: float = 0.0
    clearance_penalty: float = 0.0
    clearance_margin: float = 0.5
    stuck_window: int = 10
    stuck_distance: float = 0.05
    max_episode_steps: int | None = 1000
    start_jitter_xy: float = 0.0
    start_jitter_yaw: float = 0.0
    start_jitter_along: float | None = None

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):  # inf and nan pass every range check below
            value = getattr(self, field.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise SettingError(field.name, value, "must be a finite number")
        self._check_sizes()
        self._check_robot_and_task()

    def _check_sizes(self) -> None:
        for name in ("width", "height", "stuck_window"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise SettingError(name, value, "must be a positive integer")
        positive = (
            "hfov_deg",
            "vfov_deg",
            "min_range",
            "max_range",
            "camera_height",
            "base_radius",
            "wheel_radius",
            "wheel_separation",
            "control_period",
            "physics_timestep",
            "collision_depth",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise SettingError(name, getattr(self, name), "must be > 0")
        for name in ("hfov_deg", "vfov_deg"):
            if not getattr(self, name) < 180:
                raise SettingError(name, getattr(self, name), "must be below 180 degrees")
        if self.min_range >= self.max_range:
            raise SettingError(
                "min_range",
                self.min_range,
                f"must be lower than max_range ({self.max_range})",
                f"min_range ({self.min_range}) must be lower than max_range ({self.max_range}).",
            )

    def _check_robot_and_task(self) -> None:
        if self.renderer not in RENDERERS:
            raise SettingError("renderer", self.renderer, f"must be one of {RENDERERS}")
        if not 0 <= self.linear_speed <= 0.7:
            raise SettingError(
                "linear_speed", self.linear_speed, "must be in [0, 0.7] m/s (Kobuki limit)"
            )
        if not 0 < self.angular_speed <= math.pi:
            raise SettingError(
                "angular_speed", self.angular_speed, "must be in (0, pi] rad/s (Kobuki limit)"
            )
        if self.control_period < self.physics_timestep:
            raise SettingError(
                "control_period",
                self.control_period,
                f"must be at least one physics_timestep ({self.physics_timestep})",
                f"control_period ({self.control_period}) must be at least one physics_timestep "
                f"({self.physics_timestep}).",
            )
        if self.reward not in REWARDS:
            raise SettingError("reward", self.reward, f"must be one of {REWARDS}")
        for name in ("turn_penalty", "flip_penalty", "clearance_penalty"):
            if not getattr(self, name) >= 0:
                raise SettingError(name, getattr(self, name), "must be >= 0")
        if not self.clearance_margin > 0:
            raise SettingError("clearance_margin", self.clearance_margin, "must be > 0 metres")
        for name in ("stuck_distance", "start_jitter_xy", "start_jitter_yaw", "start_jitter_along"):
            value = getattr(self, name)
            if value is not None and not value >= 0:  # None only for start_jitter_along
                raise SettingError(name, value, "must be >= 0")
        if self.max_episode_steps is not None and (
            not isinstance(self.max_episode_steps, int) or self.max_episode_steps < 1
        ):
            raise SettingError(
                "max_episode_steps", self.max_episode_steps, "must be a positive integer or None"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control period (``control_period / physics_timestep``, rounded)."""
        return max(1, round(self.control_period / self.physics_timestep))

    def to_dict(self) -> dict[str, Any]:
        """Return the config as a plain dict (JSON/YAML friendly)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> CorridorConfig:
        """Build a config from a dict, as ``to_dict()`` writes it.

        Args:
            values: Field names and values; missing fields keep their defaults.

        Returns:
            The validated config.

        Raises:
            TypeError: If a key is not a field (the message lists the valid ones).
            ValueError: If a value is out of range.
        """
        return make_config(None, values)


def make_config(config: CorridorConfig | None, overrides: dict[str, Any]) -> CorridorConfig:
    """Apply keyword overrides to ``config`` (or the defaults), checking the names.

    Args:
        config: A base config, or ``None`` for the defaults.
        overrides: Field names and values to replace.

    Returns:
        The resulting validated config.

    Raises:
        TypeError: If a key is not a field of [`CorridorConfig`][qexplore.envs.CorridorConfig]. The
            message says "unexpected keyword argument 'name'" for each such key, as Python does:
            wrappers such as TorchRL's ``GymEnv``, which pass ``frameskip=`` first, read that
            wording as "drop this keyword and retry".
        ValueError: If a value is invalid.
    """
    fields = {f.name for f in dataclasses.fields(CorridorConfig)}
    unknown = [name for name in overrides if name not in fields]
    if unknown:
        said = ", ".join(f"unexpected keyword argument {name!r}" for name in unknown)
        raise TypeError(
            f"Unknown corridor setting(s): {said}. Valid settings: "
            f"{sorted(fields)}; check the spelling."
        )
    return dataclasses.replace(config or CorridorConfig(), **overrides)
