"""The ``env`` section of a run's config: the corridor, its world and its perception pipeline.

The section reads its world once, checks its settings, and gives simulators the
[`CorridorConfig`][qexplore.envs.CorridorConfig] it sets (`corridor_settings()`). The fields it
shares with `CorridorConfig` have their names there, and `CorridorConfig` checks them.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qexplore.config.value_checks import expect
from qexplore.envs.config import DOWNSAMPLE_MODES, CorridorConfig, SettingError
from qexplore.envs.geometry import World
from qexplore.envs.procedural import ProceduralCorridors
from qexplore.envs.worlds import resolve_source, resolve_world


def corridor_settings(section: Any) -> dict[str, Any]:
    """The [`CorridorConfig`][qexplore.envs.CorridorConfig] fields that a config section sets.

    Every field of ``section`` (a dataclass) that is also a field of `CorridorConfig`, by the
    same name: the section's other fields are not the simulator's.
    """
    simulator = {f.name for f in dataclasses.fields(CorridorConfig)}
    return {
        f.name: getattr(section, f.name) for f in dataclasses.fields(section) if f.name in simulator
    }


def checked_corridor(section: Any, prefix: str) -> CorridorConfig:
    """The `CorridorConfig` of a section's simulator fields, its refusal in the config's words.

    `CorridorConfig` checks the fields it shares with a config section, so that a value is
    allowed in a config exactly when the simulator takes it.

    Args:
        section: A config section (a dataclass); see `corridor_settings()`.
        prefix: The section's name in the config (``env``).

    Returns:
        The simulator's settings; the fields the section does not set keep their defaults.

    Raises:
        ValueError: ``Invalid config value PREFIX.FIELD=VALUE: what is allowed.``
    """
    try:
        return CorridorConfig(**corridor_settings(section))
    except SettingError as err:
        raise ValueError(
            f"Invalid config value {prefix}.{err.name}={err.value!r}: {err.allowed}."
        ) from None


@dataclass(frozen=True)
class EnvSection:
    """The corridor and its perception pipeline.

    Attributes:
        world: Built-in world, ``.map`` path or ``procedural:<seed>``; ``procedural`` trains
            on a new procedural network every ``new_world_every`` episodes (the run's test
            rounds then drive validation networks; the held-out ones are left for
            ``qexplore compare``, and neither split is drawn in training).
        width: `CorridorConfig`'s: rendered depth width in pixels (160 renders the CNN's
            input size directly).
        height: `CorridorConfig`'s: rendered depth height in pixels.
        downsample_mode: ``DepthDownsample`` mode (must match the CNN's training data).
        noise: Add ``DepthNoise`` (off in the paper preset).
        noise_probability: With ``noise``, the probability that an episode (training or
            evaluation round) is noisy, drawn at each reset; 1 makes every episode noisy.
        max_episode_steps: `CorridorConfig`'s: truncation of training episodes.
        start_jitter_xy: `CorridorConfig`'s: start position jitter in metres.
        start_jitter_yaw: `CorridorConfig`'s: start heading jitter in radians.
        start_jitter_along: `CorridorConfig`'s: start position jitter along the start heading
            in metres (``None``: the world axes are jittered by ``start_jitter_xy``).
        cnn_weights: CNN weights file, or the name of weights shipped in the package
            (``pretrain``, ``procedural``: ``qexplore.models.SHIPPED_WEIGHTS``); ``None``
            for ``pretrain``.
        renderer: `CorridorConfig`'s: ``tiny`` (CPU), ``egl`` (GPU) or ``auto``.
        reward: `CorridorConfig`'s: ``paper`` or ``progress``; test scores are always also
            computed with the paper's reward.
        turn_penalty: `CorridorConfig`'s: subtracted from each turning step's reward.
        flip_penalty: `CorridorConfig`'s: subtracted from each step that turns the other way.
        clearance_penalty: `CorridorConfig`'s: subtracted near walls (0: off).
        clearance_margin: `CorridorConfig`'s: wall gap in metres from which on no clearance
            penalty is due.
        new_world_every: ``world=procedural``: episodes per drawn network.
        procedural_widths: ``world=procedural``: (min, max) corridor width in metres.
        procedural_nodes: ``world=procedural``: lattice (columns, rows) of the networks.
        procedural_extra_edges: ``world=procedural``: probability of each extra corridor.

    Raises:
        ValueError: ``Invalid config value env.key=value: what is allowed.``, for a value out
            of range (`CorridorConfig`'s checks for its fields) or a world that cannot be
            read (the world is read when the section is built).
    """

    world: str = "straight"
    width: int = 160
    height: int = 120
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
        expect(
            0 < self.noise_probability <= 1,
            "env.noise_probability",
            self.noise_probability,
            "must be in (0, 1]; env.noise=false turns noise off",
        )
        expect(
            len(self.procedural_widths) == 2,
            "env.procedural_widths",
            list(self.procedural_widths),
            "a [min, max] pair of widths in metres",
        )
        expect(
            len(self.procedural_nodes) == 2,
            "env.procedural_nodes",
            list(self.procedural_nodes),
            "a [columns, rows] pair",
        )
        expect(
            self.downsample_mode in DOWNSAMPLE_MODES,
            "env.downsample_mode",
            self.downsample_mode,
            f"one of {list(DOWNSAMPLE_MODES)}",
        )
        self.simulator  # noqa: B018 (building it runs CorridorConfig's checks of its fields)
        try:
            self.procedural()  # checks the generator's settings, draws nothing
        except ValueError as err:
            raise ValueError(
                f"Invalid procedural settings (env.new_world_every, env.procedural_*): {err}"
            ) from None
        self._source  # noqa: B018 (reads the world now, once: a bad one fails here)

    @functools.cached_property
    def simulator(self) -> CorridorConfig:
        """The robot, camera, reward and episode settings the simulator gets from these.

        Built, and so checked, with the section (`checked_corridor()`).
        """
        return checked_corridor(self, "env")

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
            # A map's own errors start with its path: it is said once, in the key's value.
            reason = str(err).removeprefix(f"{self.world}: ")
            raise ValueError(f"Invalid config value env.world={self.world!r}: {reason}") from None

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
        return ProceduralCorridors(
            split,
            every,
            (low, high),
            (columns, rows),
            self.procedural_extra_edges,
            heldout_count=networks,
        )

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
            test_networks: 0 for training; else a run's evaluation rounds, which with
                ``world=procedural`` cycle through this many validation networks (as many
                as episodes per round: every round drives the same ones).

        Returns:
            The world read once, or a procedural distribution.
        """
        if self.world == "procedural" and test_networks:
            return self.procedural("validation", test_networks)
        return self._source
