"""The ``env`` section of a run's config: the corridor, its world and its perception pipeline.

The section reads its world once, checks its settings, and gives simulators the
[`CorridorConfig`][qexplore.envs.CorridorConfig] it sets (`corridor_settings()`).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qexplore.config.value_checks import expect, expect_jitters
from qexplore.envs.config import DOWNSAMPLE_MODES, RENDERERS, REWARDS, CorridorConfig
from qexplore.envs.worlds import ProceduralCorridors, World, resolve_source, resolve_world

#: Fields of a config section that [`CorridorConfig`][qexplore.envs.CorridorConfig] names otherwise:
#: the section's image size is ``camera_width`` x ``camera_height`` pixels
#: (``CorridorConfig.camera_height`` is the camera's height above the floor, in metres).
CORRIDOR_NAMES = {"camera_width": "width", "camera_height": "height"}


def corridor_settings(section: Any) -> dict[str, Any]:
    """The `CorridorConfig` fields that a config section sets, by their names there.

    Every field of ``section`` (a dataclass) that is, after `CORRIDOR_NAMES`, a field of
    [`CorridorConfig`][qexplore.envs.CorridorConfig]: the section's other fields are not the
    simulator's.
    """
    simulator = {f.name for f in dataclasses.fields(CorridorConfig)}
    settings = {CORRIDOR_NAMES.get(f.name, f.name): getattr(section, f.name)
                for f in dataclasses.fields(section)}
    return {name: value for name, value in settings.items() if name in simulator}


@dataclass(frozen=True)
class EnvSection:
    """The corridor and its perception pipeline.

    Attributes:
        world: Built-in world, ``.map`` path or ``procedural:<seed>``; ``procedural`` trains
            on a new procedural network every ``new_world_every`` episodes (the run's test
            rounds then drive validation networks; the held-out ones are left for
            ``qexplore compare``, and neither split is drawn in training).
        camera_width: Rendered depth width (160 renders the CNN's input size directly).
        camera_height: Rendered depth height.
        downsample_mode: ``DepthDownsample`` mode (must match the CNN's training data).
        noise: Add ``DepthNoise`` (off in the paper preset).
        noise_probability: With ``noise``, the probability that an episode (training or
            test round) is noisy, drawn at each reset; 1 makes every episode noisy.
        max_episode_steps: Truncation of training episodes.
        start_jitter_xy: Start position jitter in metres (both world axes, or across the
            start heading when ``start_jitter_along`` is set).
        start_jitter_yaw: Start heading jitter in radians.
        start_jitter_along: Start position jitter along the start heading in metres;
            ``None`` jitters the world axes by ``start_jitter_xy`` instead.
        cnn_weights: CNN weights file, or the name of weights shipped in the package
            (``pretrain``, ``procedural``: ``qexplore.models.SHIPPED_WEIGHTS``); ``None``
            for ``pretrain``.
        renderer: ``tiny`` (CPU, everywhere), ``egl`` (GPU, error if it does not load) or
            ``auto`` (EGL when it loads, else tiny). Images differ slightly between them.
        reward: ``paper`` (+1 per step) or ``progress`` (motion along the corridor); test
            scores are always also computed with the paper's reward.
        turn_penalty: Subtracted from each non-terminal turning step's reward.
        flip_penalty: Subtracted from each non-terminal step's reward that turns the other
            way than the step before it.
        clearance_penalty: Subtracted from each non-terminal step's reward in full at wall
            contact, linearly less up to ``clearance_margin`` (0: off).
        clearance_margin: Gap in metres between base and wall from which on no clearance
            penalty is due.
        new_world_every: ``world=procedural``: episodes per drawn network.
        procedural_widths: ``world=procedural``: (min, max) corridor width in metres.
        procedural_nodes: ``world=procedural``: lattice (columns, rows) of the networks.
        procedural_extra_edges: ``world=procedural``: probability of each extra corridor.

    Raises:
        ValueError: ``Invalid config value env.key=value: what is allowed.``, for a value out
            of range or a world that cannot be read (the world is read when the section is
            built).
    """

    world: str = "straight"
    camera_width: int = 160
    camera_height: int = 120
    downsample_mode: str = "min"
    noise: bool = False
    noise_probability: float = 1.0
    max_episode_steps: int = 1000
    start_jitter_xy: float = 0.0
    start_jitter_yaw: float = 0.0
    start_jitter_along: float | None = None
    cnn_weights: str | None = None
    renderer: str = "tiny"
    reward: str = "paper"
    turn_penalty: float = 0.0
    flip_penalty: float = 0.0
    clearance_penalty: float = 0.0
    clearance_margin: float = 0.5
    new_world_every: int = 1
    procedural_widths: tuple[float, ...] = (1.5, 2.0)
    procedural_nodes: tuple[int, ...] = (3, 3)
    procedural_extra_edges: float = 0.25

    def __post_init__(self) -> None:
        map_file = Path(self.world)
        if map_file.suffix == ".map" and not map_file.is_absolute():
            # Saved absolute in config.yaml: the run then evaluates, plays and resumes from
            # any folder, not only from the one it was started in.
            object.__setattr__(self, "world", str(map_file.resolve()))
        expect(self.reward in REWARDS, "env.reward", self.reward, f"one of {list(REWARDS)}")
        expect(self.turn_penalty >= 0, "env.turn_penalty", self.turn_penalty, "must be >= 0")
        expect(self.flip_penalty >= 0, "env.flip_penalty", self.flip_penalty, "must be >= 0")
        expect(self.clearance_penalty >= 0, "env.clearance_penalty", self.clearance_penalty,
               "must be >= 0")
        expect(self.clearance_margin > 0, "env.clearance_margin", self.clearance_margin,
               "must be > 0 metres")
        expect(0 < self.noise_probability <= 1, "env.noise_probability",
               self.noise_probability, "must be in (0, 1]; env.noise=false turns noise off")
        expect(len(self.procedural_widths) == 2, "env.procedural_widths",
               list(self.procedural_widths), "a [min, max] pair of widths in metres")
        expect(len(self.procedural_nodes) == 2, "env.procedural_nodes",
               list(self.procedural_nodes), "a [columns, rows] pair")
        expect(self.renderer in RENDERERS, "env.renderer", self.renderer,
               f"one of {list(RENDERERS)}")
        expect(self.downsample_mode in DOWNSAMPLE_MODES, "env.downsample_mode",
               self.downsample_mode, f"one of {list(DOWNSAMPLE_MODES)}")
        for name in ("camera_width", "camera_height", "max_episode_steps"):
            expect(getattr(self, name) >= 1, f"env.{name}", getattr(self, name), "must be >= 1")
        expect_jitters(self, "env")
        try:
            self.procedural()  # checks the generator's settings, draws nothing
        except ValueError as err:
            raise ValueError(f"Invalid procedural settings (env.new_world_every, "
                             f"env.procedural_*): {err}") from None
        self._source  # noqa: B018 (reads the world now, once: a bad one fails here)

    @functools.cached_property
    def simulator(self) -> CorridorConfig:
        """The robot, camera, reward and episode settings the simulator gets from these.

        Raises:
            ValueError: If the simulator refuses a value.
        """
        try:
            return CorridorConfig(**corridor_settings(self))
        except ValueError as err:
            raise ValueError(f"Invalid env settings: {err}") from None

    @functools.cached_property
    def _source(self) -> World | ProceduralCorridors:
        """The world, read once.

        Simulators are given this (pickled with the section into worker processes), not the
        string to read again.
        """
        if self.world == "procedural":
            return self.procedural()
        try:
            return resolve_source(self.world, self.simulator)
        except ValueError as err:
            raise ValueError(f"Invalid config value env.world={self.world!r}: {err}") from None

    def procedural(self, split: str = "train", networks: int = 20) -> ProceduralCorridors:
        """The procedural distribution these settings describe.

        Args:
            split: ``train``, ``heldout`` or ``validation``.
            networks: How many networks the ``heldout`` or ``validation`` split cycles through.
                These splits take a new network every episode (``new_world_every`` is
                training's), so a round of ``networks`` episodes drives each of them once.

        Returns:
            The distribution, with this section's generator settings.
        """
        low, high = self.procedural_widths
        columns, rows = self.procedural_nodes
        every = self.new_world_every if split == "train" else 1
        return ProceduralCorridors(split, every, (low, high), (columns, rows),
                                   self.procedural_extra_edges, heldout_count=networks)

    def episode_world(self, name: str) -> World:
        """The world that an episode of a run with these settings drove, from its name.

        A run on procedural corridors records each episode's network (``procedural:<seed>``),
        built here with the run's own generator settings; any other run drives its world.

        Args:
            name: The episode's world name, as the run recorded it.

        Returns:
            The world.
        """
        if self.world == "procedural":
            return self.procedural().world(int(name.partition(":")[2]))
        return self._source if isinstance(self._source, World) else resolve_world(self.world)

    def world_source(self, test_networks: int = 0) -> World | ProceduralCorridors:
        """What the simulator is given: the world, or a procedural distribution.

        Args:
            test_networks: 0 for training; else a run's test rounds, which with
                ``world=procedural`` cycle through this many validation networks (as many
                as episodes per round: every round drives the same ones).

        Returns:
            The world read once, or a procedural distribution.
        """
        if self.world == "procedural" and test_networks:
            return self.procedural("validation", test_networks)
        return self._source
