"""Exact resume of a training run, built on TorchRL's ``torchrl.checkpoint``.

A resume point holds everything the next iteration depends on: the networks and the target
network (inside ``DQNLoss``), the optimizer and its schedule, the replay buffer, the
exploration state, the global RNGs, the loop's counters and test results, and the part
TorchRL cannot save by itself: where the simulators are. PyBullet cannot serialise its solver
state, so :class:`SimulatorState` stores each episode's start pose and commands and replays
them on load (:meth:`qexplore.envs.core.CorridorSim.snapshot`), together with the depth-noise
generators and the collector's current observation. A resumed run therefore continues with
the very same numbers as one that was never stopped.

Resume points are written by TorchRL's :class:`~torchrl.checkpoint.RunCheckpointer` into
``<run>/resume/``: each is staged under a hidden name and renamed into place, the two newest
are kept, so a kill at any moment leaves the previous one intact. A run that finishes keeps
only its end state, written once its ``summary.json`` is (``eval.keep_resume_point``), from
which ``train --resume RUN collector.iterations=N`` trains it longer
(:func:`discard_resume_points`).
"""

from __future__ import annotations

import json
import shutil
import warnings
import zlib
from collections.abc import Collection
from pathlib import Path
from typing import Any

from tensordict import TensorDict
from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    GlobalRNGState,
    RunCheckpointer,
    resolve_checkpoint_path,
)
from torchrl.collectors import Collector

from qexplore._atomic import atomic_path
from qexplore.config import TrainConfig, config_changes, config_values
from qexplore.pipeline import CorridorPipeline
from qexplore.runs.maps import moved_map_copy

RESUME_DIR = "resume"
#: The scalars logged with each evaluation round (clean and noisy: ``eval.noisy_too``).
TEST_SCALARS = ("test_score", "test_score_clean", "test_score_noisy", "rss_mb_tests")


class SimulatorState:
    """The simulators' part of a resume point, as a ``state_dict`` / ``load_state_dict`` object.

    Args:
        collector: The training collector (its current observation is saved), or ``None``
            when it runs elsewhere (Ray).
        envs: Named corridor envs (training and test env), single or parallel.
    """

    def __init__(self, collector: Collector | None, envs: dict[str, CorridorPipeline]) -> None:
        self.collector = collector
        self.envs = envs

    def state_dict(self) -> dict[str, Any]:
        """Episode snapshots, noise generator states and the collector's observation."""
        state: dict[str, Any] = {name: env.sim_state() for name, env in self.envs.items()}
        if self.collector is not None:
            # The collector keeps the observation the next command is chosen from; with depth
            # noise it cannot be recomputed, so it is saved as it is.
            state["carrier"] = self._carrier().to_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Replay each env to its saved moment and put the saved observation back."""
        for name, env in self.envs.items():
            env.load_sim_state(state[name])
        if self.collector is not None:
            carrier = self._carrier()
            carrier.update(TensorDict(state["carrier"], batch_size=carrier.batch_size))

    def _carrier(self) -> TensorDict:
        # Collector has no public accessor for the tensordict it carries between steps;
        # a test (tests/trainers/test_resume.py) fails if this private name changes.
        return self.collector._carrier  # type: ignore[union-attr]


def resume_iteration(run_dir: Path) -> int:
    """The iteration of the newest complete resume point in a run folder (0 if none)."""
    directory = run_dir / RESUME_DIR
    if not directory.is_dir():
        return 0
    try:
        return int(Checkpoint.manifest(resolve_checkpoint_path(directory))["metadata"]["step"])
    except (FileNotFoundError, KeyError, ValueError, CheckpointError):
        return 0


def require_resume_point(run_dir: Path) -> int:
    """The iteration of the newest complete resume point, after removing half-written ones.

    Raises:
        ValueError: If the folder has no complete resume point.
    """
    for stale in (run_dir / RESUME_DIR).glob(".*"):  # stages of a save killed half-way
        shutil.rmtree(stale, ignore_errors=True)
    iteration = resume_iteration(run_dir)
    if iteration == 0:
        raise ValueError(
            f"{run_dir} has no complete resume point in {run_dir / RESUME_DIR}; "
            "it was stopped before its first checkpoint. Start it again with "
            "--overwrite."
        )
    return iteration


def discard_resume_points(run_dir: Path, keep_newest: bool = False) -> None:
    """Delete a finished run's resume points, or all but its newest (its end state).

    Each point holds the whole replay buffer (0.2 GB for the paper preset, 1.5 GB for 20000
    frame-stacked transitions); a finished run needs one only to be trained longer
    (``eval.keep_resume_point``).
    """
    directory = run_dir / RESUME_DIR
    points = sorted(directory.glob("checkpoint-*")) if directory.is_dir() else []
    newest = resolve_checkpoint_path(directory) if keep_newest and points else None
    try:
        if newest is None:
            shutil.rmtree(directory)
        else:
            for point in points:
                if point.resolve() != Path(newest).resolve():
                    shutil.rmtree(point)
    except FileNotFoundError:
        pass
    except OSError as err:  # the run is finished all the same: say what is left, not fail
        warnings.warn(
            f"Could not delete the finished run's resume points in {directory} "
            f"({err}); nothing needs them, delete them by hand to free the space.",
            stacklevel=2,
        )


def make_checkpointer(
    run_dir: Path, interval: int, resume: bool, **components: Any
) -> RunCheckpointer:
    """A :class:`RunCheckpointer` writing to ``<run_dir>/resume`` every ``interval`` iterations.

    Args:
        run_dir: The run folder.
        interval: Iterations between resume points.
        resume: Restore from the newest complete resume point in the folder, which
            :func:`require_resume_point` has checked (call :func:`restore` after building
            every component).
        **components: What to save; the global RNGs are added as ``rng``.
    """
    directory = run_dir / RESUME_DIR
    checkpoint = Checkpoint(rng=GlobalRNGState(), **components)
    return RunCheckpointer(
        checkpoint,
        directory=directory,
        interval=interval,
        keep_last=2,
        optional=(),
        resume_path=directory if resume else None,
    )


class ResumePoints:
    """A run's resume points: restored from at the start, saved while it trains, then discarded.

    Args:
        run_dir: The run folder; the points go to ``<run_dir>/resume``.
        config: The run's config (``eval.resume_interval``, ``eval.keep_resume_point``).
        resume: Restore the run from its newest complete resume point (`restore()`), which
            `require_resume_point()` has checked.
        **components: What each point holds (``state_dict`` objects); the config's dotted
            values are added as ``config``, the global RNGs as ``rng``.

    Attributes:
        checkpointer: TorchRL's ``RunCheckpointer`` that writes and reads the points.
    """

    def __init__(self, run_dir: Path, config: TrainConfig, resume: bool, **components: Any) -> None:
        self.run_dir, self.config = run_dir, config
        self.values = config_values(config)
        self.checkpointer = make_checkpointer(
            run_dir, config.eval.resume_interval, resume, config=self.values, **components
        )

    def restore(self, iteration: int, retested: Collection[int] = ()) -> None:
        """Load the newest point into the components, and cut the logs back to it.

        Args:
            iteration: The point's iteration.
            retested: Evaluation rounds that were still driving at the point: they are driven
                again, so their logged rows go too.

        Raises:
            ValueError: If the run is resumed with another config than it was trained with
                (`refuse_edited_config()`), or the point is damaged (`restore()`).
        """
        refuse_edited_config(self.checkpointer, self.values)
        restore(self.checkpointer)
        truncate_scalars(self.run_dir, iteration, retested)

    def save_due(self, iteration: int, stop_requested: bool) -> None:
        """Write a point when one is due (`save()`), or now if a stop was asked for.

        None at the last iteration: the end state is written after the run's outcome
        (`save_end()`).
        """
        if iteration < self.config.collector.iterations:
            save(self.checkpointer, iteration, force=stop_requested)

    def save_end(self) -> None:
        """Write the finished run's end state, with ``eval.keep_resume_point``."""
        if self.config.eval.keep_resume_point:
            save(self.checkpointer, self.config.collector.iterations, force=True)

    def discard(self) -> None:
        """Delete the finished run's points, but its end state (`discard_resume_points()`)."""
        discard_resume_points(self.run_dir, keep_newest=self.config.eval.keep_resume_point)


#: What may change between a stop and a resume: how long the run trains, where, how it logs.
RESUMABLE_KEYS = ("collector.iterations", "device", "logger.")


def refuse_edited_config(checkpointer: RunCheckpointer, values: dict[str, Any]) -> None:
    """Refuse to resume a run with another config than the one its resume point was saved with.

    Args:
        checkpointer: Made with ``resume=True`` and a ``config`` component
            (:func:`~qexplore.config.config_values`), as :func:`train` makes it.
        values: The config the run is resumed with, as :func:`config_values` gives it.

    Raises:
        ValueError: Naming each changed key, before anything is restored.
    """
    path = checkpointer.resume_path
    try:
        saved = (
            Checkpoint(config={})
            .load(path, components={"config"}, strict="ignore")
            .values.get("config")
        )
    except Exception:
        saved = None
    if saved is None:  # a damaged point: restore() names the damage
        return
    run_dir = Path(path).parents[1]
    if moved_map_copy(run_dir, saved.get("env.world"), values.get("env.world")):
        saved = {**saved, "env.world": values["env.world"]}
    changes = [c for c in config_changes(saved, values) if not c.startswith(RESUMABLE_KEYS)]
    if changes:
        raise ValueError(
            f"{run_dir} was trained with another config than the one it is resumed with "
            f"({'; '.join(changes)}): was its config.yaml edited? A resumed run goes on exactly "
            "as it was trained, so put those values back. To train with the new values, start "
            f"a new run from them: qexplore train --preset {run_dir / 'config.yaml'} "
            "logger.name=<a new name>. Only collector.iterations (to train longer), device and "
            "logger.* may change between a stop and a resume."
        )


CHECKSUMS = "qexplore_checksums.json"


def _file_checksums(point: Path) -> dict[str, list[int]]:
    sums = {}
    for path in sorted(point.rglob("*")):
        if path.is_file() and path.name != CHECKSUMS:
            crc = 0
            with path.open("rb") as file:
                while chunk := file.read(1 << 24):
                    crc = zlib.crc32(chunk, crc)
            sums[path.relative_to(point).as_posix()] = [path.stat().st_size, crc]
    return sums


def save(checkpointer: RunCheckpointer, iteration: int, force: bool = False) -> Path | None:
    """Write a resume point at every multiple of the interval, or now with ``force``.

    ``RunCheckpointer.save`` alone counts the interval from its last save in this process,
    so after a resume (or a stop between multiples) the points would drift off the multiples
    the docs promise. TorchRL's memory-mapped tensors load silently from a truncated or altered
    file, so each resume point gets the size and CRC32 of its files, checked by
    :func:`restore`.
    """
    if not (force or iteration % checkpointer.interval == 0):
        return None
    point = checkpointer.save(iteration, force=True)
    if point is not None:
        with atomic_path(point / CHECKSUMS) as partial:
            partial.write_text(json.dumps(_file_checksums(point)))
    return point


def restore(checkpointer: RunCheckpointer) -> None:
    """Load the newest resume point into the run's objects, after checking its files.

    Raises:
        ValueError: If it is damaged (truncated, corrupt, from another config or version),
            naming it and the way out. Nothing in the run folder is changed.
    """
    path = checkpointer.resume_path
    if path is None:
        raise ValueError(
            "This checkpointer was not made to resume: use make_checkpointer(..., resume=True)."
        )
    try:
        recorded = path / CHECKSUMS
        # A point without the file was killed just after it was published, files complete.
        if recorded.is_file() and json.loads(recorded.read_text()) != _file_checksums(path):
            raise OSError("its files differ from the sizes and checksums saved with it")
        checkpointer.restore()
    except Exception as err:  # torch, tensordict and json raise many types for damaged files
        others = sorted(p for p in path.parent.glob("checkpoint-*") if p != path)
        fallback = (
            f"delete it to resume from {others[-1].name}"
            if others
            else "start the run again with --overwrite"
        )
        raise ValueError(
            f"The resume point {path} cannot be loaded (truncated, corrupt, or "
            f"from another config or version?): {type(err).__name__}: {err}. "
            f"To go on, {fallback}."
        ) from None


def _step(path: Path, number: int, row: str) -> int:
    """The step of a whole ``step,value`` row of a scalar log."""
    try:
        return int(row.split(",")[0])
    except ValueError:
        raise ValueError(
            f"{path}, line {number}: {row.strip()!r} is not a 'step,value' row; "
            "the log was changed by hand or damaged. Fix or delete that line, "
            "then resume again."
        ) from None


def truncate_scalars(run_dir: Path, iteration: int, retested: Collection[int] = ()) -> None:
    """Drop CSV scalar rows logged after ``iteration`` (by a run that was then killed).

    Args:
        run_dir: The run folder.
        iteration: The resume point's iteration.
        retested: Iterations whose evaluation round the resumed run drives again (rounds still
            testing in the background at the resume point): their test rows go too.
    """
    for path in (run_dir / "scalars").glob("*.csv"):
        rows = path.read_text().splitlines(keepends=True)
        again = set(retested) if path.stem in TEST_SCALARS else set()
        # A row without its newline was cut by the kill; its step may be cut too.
        kept = [
            row
            for number, row in enumerate(rows, 1)
            if row.endswith("\n")
            and (step := _step(path, number, row)) <= iteration
            and step not in again
        ]
        if len(kept) != len(rows):
            with atomic_path(path) as partial:
                partial.write_text("".join(kept))
