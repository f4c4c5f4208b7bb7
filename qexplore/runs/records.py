"""Every reader of a run folder's records: evaluation rounds, summary, validation, scalars.

``tests.json`` (every evaluation round's episodes) and ``summary.json`` are written once, at a run's
end; ``validation.json`` by ``qexplore validate``; ``scalars/<name>.csv`` a row per step. The
scores of a round and the best rounds of a run are read here too, for every command that ranks
or prints them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qexplore._atomic import read_json
from qexplore.runs.layout import checkpoint_path


def read_tests(run_dir: Path) -> list[dict[str, Any]]:
    """The evaluation rounds of ``tests.json`` (empty if the run wrote none)."""
    path = run_dir / "tests.json"
    return read_json(path, DAMAGED_RUN_FILE) if path.is_file() else []


#: What to do about a damaged ``tests.json`` or ``summary.json`` (written once, at a run's end).
DAMAGED_RUN_FILE = (
    "it is written once, at the end of the run: restore it from a copy, or "
    "train the run again with --overwrite."
)


def read_summary(run_dir: Path) -> dict[str, Any]:
    """The run's ``summary.json``."""
    return read_json(run_dir / "summary.json", DAMAGED_RUN_FILE)


def best_checkpoints(
    run_dir: str | Path, count: int = 1, rounds: list[dict[str, Any]] | None = None
) -> list[tuple[Path, int, float]]:
    """The checkpoints of the ``count`` best evaluation rounds, best first, with iteration, score.

    Of equal scores the later round ranks first.

    Args:
        run_dir: The run folder.
        count: How many rounds.
        rounds: The rounds to rank, as in ``tests.json`` (default: the run's ``tests.json``).

    Raises:
        ValueError: If the run has fewer evaluation rounds than ``count`` or a chosen round's
            checkpoint is missing.
    """
    run_dir = Path(run_dir)
    tests = read_tests(run_dir) if rounds is None else rounds
    if not tests:
        raise ValueError(f"{run_dir} has no tests.json (the run has not finished).")
    if len(tests) < count:
        raise ValueError(
            f"{run_dir} has {len(tests)} evaluation rounds, fewer than the {count} "
            "asked for; choose fewer."
        )
    scores = [mean_score(t) for t in tests]
    ranked = sorted(range(len(tests)), key=lambda i: (scores[i], i), reverse=True)[:count]
    chosen = []
    for i in ranked:
        iteration = tests[i]["iteration"]
        path = checkpoint_path(run_dir, iteration)
        if not path.is_file():
            raise ValueError(
                f"The round at iteration {iteration} of {run_dir} has no "
                f"checkpoint {path} (deleted?); choose fewer rounds, or "
                "--checkpoint final."
            )
        chosen.append((path, iteration, scores[i]))
    return chosen


def best_checkpoint(run_dir: str | Path) -> tuple[Path, int, float]:
    """The checkpoint of the best evaluation round (the latest of equals), its iteration, score.

    Raises:
        ValueError: If the run has no evaluation rounds or their checkpoint is missing.
    """
    return best_checkpoints(run_dir)[0]


def mean_score(test: dict[str, Any], noisy: bool | None = None) -> float:
    """The mean score of one evaluation round of ``tests.json`` (the value plotted in Fig. 6).

    Args:
        test: The round.
        noisy: ``None`` for all its episodes (with ``eval.noisy_too``, clean and noisy: the
            score that picks a run's best round); ``True`` or ``False`` for those with or
            without ``eval.noisy_too``'s noise (an episode without ``noisy`` is clean).
    """
    return float(
        np.mean(
            [
                episode["score"]
                for episode in test["episodes"]
                if noisy is None or episode.get("noisy", False) == noisy
            ]
        )
    )


def depth_scores(test: dict[str, Any]) -> dict[str, float]:
    """The ``clean`` and ``noisy`` mean scores of a round tested on both depths.

    Empty for a round tested on one depth (runs without ``eval.noisy_too``).
    """
    if not any(episode.get("noisy") for episode in test["episodes"]):
        return {}
    return {"clean": mean_score(test, noisy=False), "noisy": mean_score(test, noisy=True)}


#: The file :func:`validate` writes in a run folder.
VALIDATION_FILE = "validation.json"


@dataclass(frozen=True)
class ValidationSettings:
    """What every round of a ``validation.json`` was driven with.

    Attributes:
        episodes: Episodes per round and depth (with ``env.world=procedural``, one validation
            network each: the first ``episodes`` of the validation split).
        noisy_too: Each round also drives its episodes with ``DepthNoise``.
        max_steps: Step cap of an episode.
    """

    episodes: int
    noisy_too: bool
    max_steps: int

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.max_steps < 1:
            raise ValueError(
                f"episodes and max_steps must be >= 1, got {self.episodes} and {self.max_steps}."
            )


def read_validation(run_dir: str | Path) -> tuple[ValidationSettings, list[dict[str, Any]]] | None:
    """A run's ``validation.json``: its settings and rounds (``None`` if it has none).

    Raises:
        ValueError: If the file cannot be read as one.
    """
    path = Path(run_dir) / VALIDATION_FILE
    if not path.is_file():
        return None
    try:
        saved = json.loads(path.read_text())
        settings = ValidationSettings(**saved["settings"])
        rounds = list(saved["rounds"])
        if not all(
            isinstance(r["iteration"], int) and isinstance(r["episodes"], list) for r in rounds
        ):
            raise ValueError("a round without its iteration or episodes")
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(
            f"{path} is not a validation file qexplore wrote ({err}); move it "
            "away and run qexplore validate again."
        ) from None
    return settings, rounds


def validated_rounds(run_dir: str | Path) -> list[dict[str, Any]]:
    """The rounds of a run's ``validation.json``, to rank (``compare --checkpoint validated``).

    Raises:
        ValueError: If the run has no ``validation.json`` or it is damaged.
    """
    saved = read_validation(run_dir)
    if saved is None or not saved[1]:
        raise ValueError(
            f"{run_dir} has no validated rounds ({VALIDATION_FILE}); run "
            f"`qexplore validate {run_dir}` first, or use --checkpoint best."
        )
    return saved[1]


def read_scalar(run_dir: str | Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Steps and values of ``scalars/<name>.csv`` (empty arrays if it is missing)."""
    path = Path(run_dir) / "scalars" / f"{name}.csv"
    if not path.is_file() or not path.read_text().strip():
        return np.zeros(0), np.zeros(0)
    data = np.loadtxt(path, delimiter=",", ndmin=2)
    return data[:, 0], data[:, 1]
