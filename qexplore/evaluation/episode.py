"""The record of one driven episode, as every command keeps it and ``tests.json`` stores it.

Torch-free, so that the scripted baselines (``qexplore rollout``) keep it without loading torch.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from qexplore.envs.core import END_LABELS

#: Side of the floor cells counted for an episode's coverage, in metres.
COVERAGE_CELL = 0.5


def path_length(path: np.ndarray) -> float:
    """The distance in metres driven along ``path`` (poses ``(steps + 1, 3)``)."""
    xy = np.asarray(path, dtype=float)[:, :2]
    return round(float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()), 3)


def path_coverage(path: np.ndarray) -> float:
    """The floor area in m² of the distinct `COVERAGE_CELL` cells that ``path`` visits."""
    xy = np.asarray(path, dtype=float)[:, :2]
    cells = {tuple(c) for c in np.floor(xy / COVERAGE_CELL).astype(int).tolist()}
    return len(cells) * COVERAGE_CELL**2


@dataclass(frozen=True)
class Episode:
    """One driven episode: where, how long, how it ended, its return and where it went.

    Built by [`run_episodes()`][qexplore.evaluation.run_episodes] (a learned policy),
    [`rollout()`][qexplore.evaluation.rollout.rollout] (a scripted one) and ``qexplore play``;
    stored in ``tests.json`` (with its path) and ``compare.json`` (without).

    Attributes:
        score: The return under the paper's reward (+1 per step, -50 on a collision): the
            test score of Fig. 6, whatever reward the policy was trained with.
        steps: Steps taken.
        cause: How it ended, a ``TerminationCause`` value: 0 is the step cap, any other a
            collision (the depth threshold, wall contact or stuck).
        world: The name of the world driven (a procedural run's episodes each name their
            network, ``procedural:<seed>``).
        reward_sum: The return under the env's own reward (the score, for the paper's).
        noisy: Whether the depth was noisy.
        path: Poses ``(steps + 1, 3)`` from the start, or ``None`` where not kept.
        distance_m: Distance driven, in metres (from the path when it is given).
        coverage_m2: Floor area of the distinct 0.5 m cells visited (from the path too).

    Examples:
        >>> import numpy as np
        >>> from qexplore.evaluation import Episode
        >>> path = np.array([[0.0, 0.0, 0.0], [0.12, 0.0, 0.0], [0.6, 0.0, 0.0]])
        >>> episode = Episode(score=2.0, steps=2, cause=0, world="straight", path=path)
        >>> episode.end, episode.collided, episode.distance_m, episode.coverage_m2
        ('step cap', False, 0.6, 0.5)
        >>> Episode.from_json(episode.to_json()) == episode
        True
    """

    score: float
    steps: int
    cause: int
    world: str = ""
    reward_sum: float = 0.0
    noisy: bool = False
    path: np.ndarray | None = dataclasses.field(default=None, compare=False, repr=False)
    distance_m: float = 0.0
    coverage_m2: float = 0.0

    def __post_init__(self) -> None:
        if self.path is not None:
            object.__setattr__(self, "distance_m", path_length(self.path))
            object.__setattr__(self, "coverage_m2", path_coverage(self.path))

    @property
    def collided(self) -> bool:
        """Whether it ended in a collision (any cause but the step cap)."""
        return self.cause != 0

    @property
    def end(self) -> str:
        """How it ended, in words: ``step cap``, ``depth``, ``contact`` or ``stuck``."""
        return END_LABELS[self.cause]

    def to_json(self, path: bool = True) -> dict[str, Any]:
        """The episode as JSON's types, its path rounded to the millimetre.

        Args:
            path: Keep the path (``tests.json``); without it (``compare.json``, whose tables
                hold thousands of episodes), the distance and coverage measured from it.
        """
        row: dict[str, Any] = {
            "score": self.score,
            "steps": self.steps,
            "cause": self.cause,
            "world": self.world,
            "reward_sum": round(self.reward_sum, 3),
            "noisy": self.noisy,
        }
        if path and self.path is not None:
            row["path"] = np.asarray(self.path).round(3).tolist()
        else:
            row.update(distance_m=self.distance_m, coverage_m2=self.coverage_m2)
        return row

    @classmethod
    def from_json(cls, row: dict[str, Any]) -> Episode:
        """The episode that [`to_json()`][qexplore.evaluation.episode.Episode.to_json] wrote.

        Raises:
            ValueError: If a key is missing or unknown, naming it.
        """
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(row) - fields)
        missing = sorted({"score", "steps", "cause"} - set(row))
        if unknown or missing:
            raise ValueError(
                f"Not an episode record: unknown keys {unknown}, missing keys "
                f"{missing}; expected keys of {sorted(fields)}."
            )
        values = dict(row)
        if values.get("path") is not None:
            values["path"] = np.asarray(values["path"], dtype=float)
        return cls(**values)
