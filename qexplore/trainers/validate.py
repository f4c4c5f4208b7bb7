"""``qexplore validate``: rank a finished run's test rounds again, on more validation episodes.

A run's test rounds choose the weights that ``compare --checkpoint best`` evaluates, but a
round drives only ``eval.test_episodes`` episodes (10 validation networks in the procedural
plan entries), each from its own start, so the best round is partly luck: one episode of
ten moves a round's survival by 10 points. :func:`validate` drives the checkpoints of a
finished run's test rounds again, every round on the same ``episodes`` episodes (fresh test
envs seeded as the run's, so the same validation networks, starts and depth noise, until the
policies' paths part), with clean and optionally noisy depth, and writes ``validation.json``
in the run folder; ``compare --checkpoint validated`` then evaluates its best round. It never
trains and never drives the held-out networks that comparisons report.

``validation.json`` keeps the settings and every round driven so far, written after each
round: a stopped validation continues where it stopped, and rounds already driven with the
same settings are never driven again.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from qexplore._atomic import atomic_path
from qexplore.trainers.config import TrainConfig, load_config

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
            raise ValueError(f"episodes and max_steps must be >= 1, got {self.episodes} and "
                             f"{self.max_steps}.")

    def config(self, config: TrainConfig) -> TrainConfig:
        """The run's config with these settings as its ``eval`` section's test rounds."""
        section = dataclasses.replace(config.eval, test_episodes=self.episodes,
                                      noisy_too=self.noisy_too, test_max_steps=self.max_steps)
        return dataclasses.replace(config, eval=section)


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
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path} is not a validation file qexplore wrote ({err}); move it "
                         "away and run qexplore validate again.") from None
    return settings, rounds


def validated_rounds(run_dir: str | Path) -> list[dict[str, Any]]:
    """The rounds of a run's ``validation.json``, to rank (``compare --checkpoint validated``).

    Raises:
        ValueError: If the run has no ``validation.json`` or it is damaged.
    """
    saved = read_validation(run_dir)
    if saved is None or not saved[1]:
        raise ValueError(f"{run_dir} has no validated rounds ({VALIDATION_FILE}); run "
                         f"`qexplore validate {run_dir}` first, or use --checkpoint best.")
    return saved[1]


def _write(run_dir: Path, settings: ValidationSettings, rounds: list[dict[str, Any]]) -> None:
    rounds = sorted(rounds, key=lambda r: r["iteration"])
    with atomic_path(run_dir / VALIDATION_FILE) as partial:
        partial.write_text(json.dumps({"settings": dataclasses.asdict(settings),
                                       "rounds": rounds}))


def _validate_round(run_dir: Path, settings: ValidationSettings, iteration: int
                    ) -> dict[str, Any]:
    """Worker: one round's checkpoint on fresh test envs (the same episodes for every round)."""
    from qexplore.trainers.dqn import checkpoint_path, load_actor, make_test_envs, run_test_round

    config = settings.config(load_config(run_dir / "config.yaml")[0])
    envs = make_test_envs(config)
    try:
        actor = load_actor(checkpoint_path(run_dir, iteration), config, envs["test"])
        return run_test_round(actor, envs, config, iteration)
    finally:
        for env in envs.values():
            env.close()


def _settings(run_dir: Path, episodes: int, noisy_too: bool | None, max_steps: int | None
              ) -> ValidationSettings:
    """The settings of one run's validation, checked against what it validated before."""
    if not (run_dir / "config.yaml").is_file():
        raise ValueError(f"{run_dir} is not a run folder (no config.yaml).")
    if not (run_dir / "summary.json").is_file():
        raise ValueError(f"{run_dir} has not finished training (no summary.json); validate it "
                         "when it has.")
    config = load_config(run_dir / "config.yaml")[0]
    settings = ValidationSettings(
        episodes, config.eval.noisy_too if noisy_too is None else noisy_too,
        config.eval.test_max_steps if max_steps is None else max_steps)
    settings.config(config)  # e.g. noisy_too with a run trained on noisy depth: refused here
    saved = read_validation(run_dir)
    if saved is not None and saved[0] != settings:
        raise ValueError(f"{run_dir / VALIDATION_FILE} was driven with {saved[0]}, not "
                         f"{settings}; give its settings to add rounds to it, or move it "
                         "away to validate anew.")
    return settings


def validate(run_dirs: Sequence[str | Path], episodes: int = 20, rounds: int | None = None,
             noisy_too: bool | None = None, max_steps: int | None = None, workers: int = 1,
             progress: bool = True) -> dict[Path, list[dict[str, Any]]]:
    """Drive the checkpoints of finished runs' test rounds again and write ``validation.json``.

    Args:
        run_dirs: Finished run folders.
        episodes: Episodes per round and depth.
        rounds: Validate only the ``rounds`` best test rounds of each run's ``tests.json``
            (a shortlist; default: every round).
        noisy_too: Also drive each round with noisy depth (default: as the run's
            ``eval.noisy_too``).
        max_steps: Step cap (default: the run's ``eval.test_max_steps``).
        workers: Processes driving rounds side by side.
        progress: Show a progress bar.

    Returns:
        Each run's validated rounds, by iteration.

    Raises:
        ValueError: Before any driving, for a folder that is not a finished run, fewer test
            rounds than ``rounds``, or a ``validation.json`` driven with other settings.
    """
    from qexplore.trainers.compare import task_results
    from qexplore.trainers.report import best_checkpoints, read_tests

    if rounds is not None and rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}.")
    runs = [Path(run) for run in run_dirs]
    if not runs:
        raise ValueError("Give at least one run folder to validate.")
    settings, done, tasks = {}, {}, []
    for run in runs:
        settings[run] = _settings(run, episodes, noisy_too, max_steps)
        chosen = best_checkpoints(run, rounds or len(read_tests(run)) or 1)
        saved = read_validation(run)
        done[run] = {r["iteration"]: r for r in (saved[1] if saved else [])}
        tasks += [(run, settings[run], iteration) for _, iteration, _ in sorted(
            chosen, key=lambda c: c[1]) if iteration not in done[run]]
    bar = tqdm(total=len(tasks), unit="round", desc="validate", disable=not progress)
    with task_results(_validate_round, tasks, workers) as driven:
        for (run, _, iteration), result in zip(tasks, driven, strict=True):
            done[run][iteration] = result
            _write(run, settings[run], list(done[run].values()))  # kept if a later one fails
            bar.update()
    bar.close()
    return {run: sorted(done[run].values(), key=lambda r: r["iteration"]) for run in runs}
