"""``qexplore validate``: rank a finished run's evaluation rounds again, on more episodes.

A run's evaluation rounds choose the weights that ``compare --checkpoint best`` evaluates, but a
round drives only ``eval.episodes`` episodes (10 validation networks in the procedural
plan entries), each from its own start, so the best round is partly luck: one episode of
ten moves a round's survival by 10 points. :func:`validate` drives the checkpoints of a
finished run's evaluation rounds again, every round on the same ``episodes`` episodes, with clean
and optionally noisy depth, and writes ``validation.json`` in the run folder;
``compare --checkpoint validated`` then evaluates its best round.

Every round gets fresh test envs seeded as the run's, and each episode's depth noise is
reseeded before it starts, so every checkpoint meets the same worlds (for a procedural run,
the validation networks its evaluation rounds drive, never a held-out one), the same start poses
and, until its path parts from another's, the same noise: the rounds differ by their weights.
A run trained in one world (``circular``) validates in that world, the world a comparison
then reports, so its choice is tuned on it as ``--checkpoint best``'s is.

``validation.json`` keeps the settings and every round driven so far, written as each round
is done: a stopped validation continues where it stopped, and rounds already driven with
the same settings are never driven again.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from qexplore._atomic import atomic_path
from qexplore._pool import task_results
from qexplore._progress import progress_bar
from qexplore.config import TrainConfig, load_run_config
from qexplore.evaluation import make_eval_envs, run_eval_round
from qexplore.pipeline import load_actor
from qexplore.runs.layout import checkpoint_path
from qexplore.runs.records import (
    VALIDATION_FILE,
    ValidationSettings,
    best_checkpoints,
    read_tests,
    read_validation,
)


def _write(run_dir: Path, settings: ValidationSettings, rounds: list[dict[str, Any]]) -> None:
    rounds = sorted(rounds, key=lambda r: r["iteration"])
    with atomic_path(run_dir / VALIDATION_FILE) as partial:
        partial.write_text(json.dumps({"settings": dataclasses.asdict(settings), "rounds": rounds}))


def _with_settings(config: TrainConfig, settings: ValidationSettings) -> TrainConfig:
    """The run's config with ``settings`` as its ``eval`` section's evaluation rounds."""
    section = dataclasses.replace(
        config.eval,
        episodes=settings.episodes,
        noisy_too=settings.noisy_too,
        max_steps=settings.max_steps,
    )
    return dataclasses.replace(config, eval=section)


def _validate_round(run_dir: Path, settings: ValidationSettings, iteration: int) -> dict[str, Any]:
    """Worker: one round's checkpoint on fresh test envs (the same episodes for every round)."""
    config = _with_settings(load_run_config(run_dir), settings)
    envs = make_eval_envs(config)
    try:
        actor = load_actor(checkpoint_path(run_dir, iteration), config, envs["test"])
        return run_eval_round(actor, envs, config, iteration, noise_seed=config.test_seed)
    finally:
        for env in envs.values():
            env.close()


def _flags(settings: ValidationSettings) -> str:
    noisy = "--noisy-too" if settings.noisy_too else "--no-noisy-too"
    return f"--episodes {settings.episodes} {noisy} --max-steps {settings.max_steps}"


def _settings(
    run_dir: Path, episodes: int, noisy_too: bool | None, max_steps: int | None
) -> tuple[ValidationSettings, list[dict[str, Any]]]:
    """One run's validation settings and the rounds it validated before with them.

    Raises:
        ValueError: For a folder that is not a finished run, noise on a run trained on noisy
            depth, or a ``validation.json`` driven with other settings.
    """
    config = load_run_config(run_dir)
    if not (run_dir / "summary.json").is_file():
        raise ValueError(
            f"{run_dir} has not finished training (no summary.json); validate it when it has."
        )
    if noisy_too and config.env.noise:
        raise ValueError(
            f"{run_dir} was trained on noisy depth (env.noise=true), so its "
            "validation episodes are noisy already; drop --noisy-too."
        )
    settings = ValidationSettings(
        episodes,
        config.eval.noisy_too if noisy_too is None else noisy_too,
        config.eval.max_steps if max_steps is None else max_steps,
    )
    saved = read_validation(run_dir)
    if saved is not None and saved[0] != settings:
        raise ValueError(
            f"{run_dir / VALIDATION_FILE} was driven with {_flags(saved[0])}, not "
            f"{_flags(settings)}; give its settings to add rounds to it, or move "
            "it away to validate anew."
        )
    return settings, saved[1] if saved else []


def _starts(round_: dict[str, Any]) -> list[tuple[Any, ...]]:
    """Each episode's world, depth and start pose: what every round of one file shares."""
    return [(e.get("world"), e.get("noisy"), e["path"][:1]) for e in round_["episodes"]]


def _refuse_other_episodes(
    run_dir: Path, rounds: dict[int, dict[str, Any]], new: dict[str, Any]
) -> None:
    """Refuse to add a round driven on other episodes than a ``validation.json``'s rounds.

    Raises:
        ValueError: If ``new`` met other worlds, depths or start poses than the saved rounds
            (a file written by an earlier version, whose validation episodes were drawn
            otherwise): ranked together, the rounds would compare luck, not weights.
    """
    saved = next(iter(rounds.values()), None)
    if saved is not None and _starts(saved) != _starts(new):
        raise ValueError(
            f"{run_dir / VALIDATION_FILE}: the round of iteration "
            f"{new['iteration']} drove other episodes (worlds, start poses) than "
            f"the rounds saved there, e.g. iteration {saved['iteration']}'s, so "
            "their scores would not compare; the file was written by an earlier "
            "qexplore, which drew its validation episodes otherwise. Move it "
            "away and validate anew."
        )


def _rounds_to_validate(run_dir: Path, rounds: int | None) -> list[int]:
    """Iterations of the evaluation rounds to validate, skipping (with a warning) lost checkpoints.

    Raises:
        ValueError: If the run has no evaluation rounds with checkpoints, or fewer than ``rounds``.
    """
    tests = read_tests(run_dir)
    kept = [t for t in tests if checkpoint_path(run_dir, t["iteration"]).is_file()]
    if len(kept) < len(tests):
        missing = sorted({t["iteration"] for t in tests} - {t["iteration"] for t in kept})
        warnings.warn(
            f"{run_dir}: the evaluation rounds at iterations {missing} have no "
            "checkpoint (deleted?) and are not validated.",
            stacklevel=3,
        )
    if tests and not kept:
        raise ValueError(f"{run_dir}: none of its evaluation rounds has a checkpoint left.")
    chosen = best_checkpoints(run_dir, rounds or len(kept), kept or None)
    return sorted(iteration for _, iteration, _ in chosen)


def validate(
    run_dirs: Sequence[str | Path],
    episodes: int = 20,
    rounds: int | None = None,
    noisy_too: bool | None = None,
    max_steps: int | None = None,
    workers: int = 1,
    progress: bool = True,
) -> dict[Path, list[dict[str, Any]]]:
    """Drive the checkpoints of finished runs' evaluation rounds again; write ``validation.json``.

    Args:
        run_dirs: Finished run folders.
        episodes: Episodes per round and depth.
        rounds: Validate only the ``rounds`` best evaluation rounds of each run's ``tests.json``
            (a shortlist; default: every round that has its checkpoint).
        noisy_too: Also drive each round with noisy depth (default: as the run's
            ``eval.noisy_too``).
        max_steps: Step cap (default: the run's ``eval.max_steps``).
        workers: Processes driving rounds side by side.
        progress: Show a progress bar.

    Returns:
        Each run's validated rounds, by iteration.

    Raises:
        ValueError: Before any driving, for a folder that is not a finished run, fewer test
            rounds than ``rounds``, or a ``validation.json`` driven with other settings; while
            driving, for a damaged checkpoint or a round that met other episodes than the
            file's rounds (the rounds done before it are kept).
    """
    if rounds is not None and rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}.")
    runs = list(dict.fromkeys(Path(run).resolve() for run in run_dirs))  # each once
    if not runs:
        raise ValueError("Give at least one run folder to validate.")
    settings: dict[Path, ValidationSettings] = {}
    done: dict[Path, dict[int, dict[str, Any]]] = {}
    tasks = []
    for run in runs:
        settings[run], saved = _settings(run, episodes, noisy_too, max_steps)
        done[run] = {r["iteration"]: r for r in saved}
        tasks += [
            (run, settings[run], iteration)
            for iteration in _rounds_to_validate(run, rounds)
            if iteration not in done[run]
        ]
    with (
        progress_bar(total=len(tasks), unit="round", desc="validate", disable=not progress) as bar,
        task_results(_validate_round, tasks, workers) as driven,
    ):
        for i, result in driven:
            run = tasks[i][0]
            _refuse_other_episodes(run, done[run], result)
            done[run][result["iteration"]] = result
            _write(run, settings[run], list(done[run].values()))  # kept if a later one fails
            bar.update()
    return {run: sorted(done[run].values(), key=lambda r: r["iteration"]) for run in runs}
