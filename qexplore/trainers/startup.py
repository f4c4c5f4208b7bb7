"""What a run checks and prepares before any work: refusals, the set-aside folder, the run folder.

A start that fails leaves the folder as it was (:func:`kept_if_start_fails`); ``--overwrite``
sets the old run aside until the new one has started.
"""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch

from qexplore._atomic import atomic_path
from qexplore.config import TrainConfig, dump_config, load_run_config, with_run_map
from qexplore.config.host import check_host
from qexplore.models import load_cnn
from qexplore.runs.layout import (
    MARKER_TEXT,
    RUN_CONFIG,
    RUN_MARKER,
    check_replaceable,
    remove_run_files,
)
from qexplore.runs.maps import keep_map_copy
from qexplore.trainers.collectors import check_ray
from qexplore.trainers.replay import check_prioritized
from qexplore.trainers.resume import require_resume_point, resume_iteration


def check_startup(config: TrainConfig) -> None:
    """Refuse, before any work or any deletion, what the config asks and this host lacks.

    Checks the device, the logger backends, Ray, prioritized replay's extension and the CNN
    weights file: what a valid config can still name but not get here.

    Raises:
        ValueError: Naming the missing piece and how to get it.
    """
    check_device(config.device)
    check_ray(config)
    check_prioritized(config)
    check_host(config)  # the logger's package: qexplore train checked it, train() may not be
    if config.env.cnn_weights is not None:
        load_cnn(config.env.cnn_weights)  # missing or damaged: a ValueError naming the file


def set_aside_path(run_dir: Path) -> Path:
    """Where ``--overwrite`` keeps a run folder while its replacement starts."""
    run_dir = run_dir.absolute()  # '.' has no name of its own
    return run_dir.with_name(f".{run_dir.name}.replaced")


def refuse_set_aside(run_dir: Path) -> Path:
    """Refuse to start ``run_dir`` while the run an interrupted ``--overwrite`` set aside is there.

    Returns:
        Where an ``--overwrite`` of ``run_dir`` would set it aside (:func:`set_aside_path`).

    Raises:
        ValueError: Naming the set-aside folder, which may hold the only copy of a run.
    """
    aside = set_aside_path(run_dir)
    if aside.exists():
        raise ValueError(
            f"{aside} holds the run that an --overwrite of {run_dir} set aside "
            "and was stopped before it could put back; move it back to "
            f"{run_dir} (in place of what is there) or delete it, then start again."
        )
    return aside


@contextlib.contextmanager
def kept_if_start_fails(run_dir: Path, replace: bool = False) -> Iterator[None]:
    """Start a run in ``run_dir``; if the start raises or is stopped, leave the folder as it was.

    A start that fails deletes what it wrote and nothing else: a folder it made is removed, so
    no half-made run is left to resume, and one that was there (made beforehand by ``mkdir``
    or a job scheduler, or a run being resumed) keeps everything it held.
    ``replace`` (``--overwrite``): the existing folder, which must be a run folder holding
    only a run's files (:func:`~qexplore.runs.layout.check_replaceable`), is set aside
    (:func:`set_aside_path`) and deleted only once the new run has started; a start that
    fails puts it back. SIGTERM during the start raises ``KeyboardInterrupt``, as Ctrl-C
    does, so that it puts it back too. A start killed outright (SIGKILL) deletes nothing.

    Raises:
        ValueError: If a folder set aside earlier is still there (:func:`refuse_set_aside`), or
            ``replace`` names what is not a run folder of qexplore's own, or a folder holding
            the working folder.
    """
    aside = refuse_set_aside(run_dir)
    existed = run_dir.exists() or run_dir.is_symlink()
    replaced = replace and existed
    if replaced:
        check_replaceable(run_dir)
        if run_dir.resolve() in (Path.cwd().resolve(), *Path.cwd().resolve().parents):
            raise ValueError(
                f"--overwrite cannot replace {run_dir}: the command runs inside it; "
                "run it from another folder."
            )
        run_dir.rename(aside)
    before = {p.name for p in run_dir.iterdir()} if run_dir.is_dir() else set()
    try:
        with _sigterm_raises():
            yield
    except BaseException:
        remove_run_files(run_dir, keep=before, remove_folder=replaced or not existed)
        if replaced:
            aside.rename(run_dir)
        raise
    if replaced:
        remove_run_files(aside)
        if aside.exists():  # the next start refuses until it is gone: nothing is lost
            warnings.warn(
                f"Could not delete the replaced run {aside}; delete it by hand "
                "before the next start of this run.",
                RuntimeWarning,
                stacklevel=3,
            )


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """SIGTERM raises ``KeyboardInterrupt`` in the block (signals reach the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signum} while the run was starting")

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def open_run_dir(
    config: TrainConfig, run_dir: Path, resume: bool, map_data: bytes | None = None
) -> tuple[int, TrainConfig]:
    """Check everything that can fail before any work.

    Returns:
        The iteration to start from, and the config to train with: a map world is read from
        the run folder's own copy (:func:`~qexplore.runs.maps.keep_map_copy`, given
        ``map_data``, the map's bytes, for a new run).
    """
    check_startup(config)
    if resume and config.collector.backend == "ray":
        raise ValueError(
            f"{run_dir} was collected with collector.backend=ray, whose simulators "
            "live in Ray actors and cannot be restored exactly; runs with "
            "collector.backend=local resume exactly. Start it again with "
            "--overwrite."
        )
    if resume and (run_dir / "summary.json").is_file() and not resume_iteration(run_dir):
        raise ValueError(
            f"{run_dir} has finished and kept no resume point "
            "(eval.keep_resume_point=false), so it cannot be trained longer; "
            "train a new run with more collector.iterations instead."
        )
    start_iteration = require_resume_point(run_dir) if resume else 0
    if resume and start_iteration >= config.collector.iterations:
        raise ValueError(
            f"{run_dir} has trained {start_iteration} iterations already, as many "
            f"as collector.iterations={config.collector.iterations} asks; to train "
            "it longer, give more: qexplore train --resume "
            f"{run_dir} collector.iterations={2 * start_iteration}"
        )
    if not resume and run_dir.is_dir() and any(run_dir.iterdir()):
        # Its checkpoints and logs would mix with the new run's, and evaluate would find them.
        raise ValueError(
            f"{run_dir} exists already and is not empty; resume it "
            "(resume=True, qexplore train --resume), replace it (overwrite=True, "
            "--overwrite), or train into another folder."
        )
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(run_dir / RUN_MARKER) as partial:  # first, so --overwrite knows it
            partial.write_text(MARKER_TEXT)
        (run_dir / "checkpoints").mkdir(exist_ok=True)
    except OSError as err:
        raise ValueError(
            f"Cannot write the run folder {run_dir} ({err.strerror or err}); "
            "choose another one with logger.run_dir=... or fix its "
            "permissions."
        ) from None
    if resume:
        config = with_run_map(config, run_dir)
        if config.collector.iterations != load_run_config(run_dir).collector.iterations:
            dump_config(config, run_dir / RUN_CONFIG)  # trained longer: a later resume goes on
        return start_iteration, config
    world = keep_map_copy(config.env.world, run_dir, map_data)
    config = dataclasses.replace(config, env=dataclasses.replace(config.env, world=world))
    dump_config(config, run_dir / RUN_CONFIG)
    return start_iteration, config


def check_device(device: str) -> None:
    """Refuse a CUDA device that torch cannot see, before any work.

    Raises:
        ValueError: If ``device`` is CUDA and no such device is available.
    """
    if device == "cpu":
        return
    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    index = torch.device(device).index or 0
    if index >= count:
        raise ValueError(
            f"device={device} but torch sees {count} CUDA device(s) "
            f"(torch {torch.__version__}, CUDA build: {torch.version.cuda}); "
            "use device=cpu, or install a CUDA build of torch on a GPU machine."
        )
