"""Stage 2: the Q-learning training graph of Algorithm 1, built from TorchRL pieces.

``TransformedEnv(CorridorEnv, Compose(DepthDownsample, [DepthNoise], FrozenCNNFeatures))``
-> ``Collector`` -> ``TensorDictReplayBuffer`` -> ``DQNLoss`` -> optimizer, with factories that
other projects can reuse one by one. :func:`train` runs the loop and writes a run folder.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import signal
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.checkpoint import RunCheckpointer, StopOnSignal
from torchrl.data import TensorDictReplayBuffer
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate

from qexplore._atomic import atomic_path
from qexplore._progress import progress_bar
from qexplore.models import (
    CLASSES,
    EGreedyPolicy,
    load_cnn,
)
from qexplore.runs.layout import (
    MARKER_TEXT,
    RUN_CONFIG,
    RUN_MARKER,
    check_replaceable,
    checkpoint_path,
    remove_run_files,
)
from qexplore.runs.maps import keep_map_copy
from qexplore.runs.records import depth_scores, mean_score
from qexplore.runs.weights import save_weights
from qexplore.trainers.checkpoint import (
    SimulatorState,
    discard_resume_points,
    make_checkpointer,
    refuse_edited_config,
    require_resume_point,
    restore,
    resume_iteration,
    save,
    truncate_scalars,
)
from qexplore.trainers.collectors import check_ray, make_collector, shutdown_collector
from qexplore.trainers.components import (
    make_actor,
    make_exploration,
    make_loss,
    make_optimizer,
)
from qexplore.trainers.config import (
    TrainConfig,
    config_values,
    dump_config,
    load_run_config,
    with_run_map,
)
from qexplore.trainers.envs import make_training_env
from qexplore.trainers.loggers import RunLogger, check_backend
from qexplore.trainers.margin import ExpertMarginLoss, uses_expert
from qexplore.trainers.replay import check_prioritized, make_replay_buffer
from qexplore.trainers.testers import BackgroundTests, InProcessTests, make_tester
from qexplore.trainers.testing import make_test_envs, resident_memory_mb, sample_test_states
from qexplore.transforms import PREVIOUS_ACTION_KEY


class TrainingInterrupted(RuntimeError):
    """Raised when a signal stopped training; the run was saved and can be resumed."""

    def __init__(self, run_dir: Path, iteration: int) -> None:
        super().__init__(f"Training stopped at iteration {iteration}; a resume point was saved. "
                         f"Continue with: qexplore train --resume {run_dir}")
        self.run_dir, self.iteration = run_dir, iteration

    def __reduce__(self) -> tuple[type, tuple[Path, int]]:
        # Rebuilt from its fields: a worker process (``qexplore reproduce``) passes it back
        # pickled, and the default rebuild calls __init__ with the message alone.
        return type(self), (self.run_dir, self.iteration)


#: How far a training process that yields to its test worker lowers its own priority.
YIELD_NICENESS = 5


def train(config: TrainConfig, run_dir: str | Path, preset: str = "custom",
          progress: bool = True, resume: bool = False, overwrite: bool = False,
          yield_to_tests: bool = False) -> dict[str, Any]:
    """Run Algorithm 1 and write the run folder.

    The folder gets ``config.yaml``, CSV scalars (``scalars/loss.csv`` every iteration once
    the replay memory holds a batch, ``scalars/epsilon.csv`` every iteration,
    ``scalars/q_left.csv`` etc. at each checkpoint, ``scalars/test_score.csv`` at each test),
    ``checkpoints/iter_XXXXXX.pt`` (Q-network weights) at each test (and every
    ``eval.checkpoint_interval`` iterations with ``eval.keep_weights=all``), ``resume/`` (the
    two newest resume points, written every ``eval.resume_interval`` iterations, and the end
    state once finished, see :mod:`qexplore.trainers.checkpoint`),
    ``tests.json`` (every test episode) and ``summary.json``; a run on a map file also keeps a
    copy of it, which it trains and resumes on. SIGINT or SIGTERM stop the run at the end of
    the current iteration, after saving a resume point.

    Args:
        config: The run's config.
        run_dir: The run folder.
        preset: Preset name, recorded in the summary (a resumed run keeps its own).
        progress: Show a progress bar.
        resume: Continue the run in ``run_dir`` from its newest resume point; the result is
            the same as if it had never stopped.
        overwrite: Replace an existing ``run_dir``, deleted only once the new run has started:
            a run that cannot start keeps the old folder (:func:`kept_if_start_fails`).
        yield_to_tests: With ``eval.background``, lower this process's priority (``os.nice``
            by :data:`YIELD_NICENESS`) once its test worker has started, so that pending test
            rounds run first instead of piling up until training ends, with a core idle then.
            Only for a process that exists to train this run (``reproduce``'s and
            ``compare``'s workers): an unprivileged process cannot raise its priority again.

    Returns:
        The summary: final and best mean test scores, iterations, wall time.

    Raises:
        ValueError: If ``resume`` is set and the folder has no resume point or is finished;
            if neither ``resume`` nor ``overwrite`` is set and the folder holds anything.
        TrainingInterrupted: If a signal stopped the run.
    """
    run_dir = Path(run_dir)
    # Read before --overwrite sets the folder aside: the map may be the copy inside it.
    map_data = (Path(config.env.world).read_bytes()
                if config.env.world.endswith(".map") and not resume else None)
    # Building the run can still fail on what the config asks (a CNN made for another
    # downsampling, a start the world refuses): a start that fails leaves the folder as it was.
    with kept_if_start_fails(run_dir, replace=overwrite and not resume):
        start_iteration, config = _open_run_dir(config, run_dir, resume, map_data)
        device = torch.device(config.device)
        torch.manual_seed(config.seed)
        np.random.seed(config.seed)  # PrioritizedSampler draws from numpy's global generator
        c = config.collector
        env = (make_training_env(config.env, config.seed, c.num_envs, device=device,
                                 model=config.model, expert_labels=uses_expert(config))
               if c.backend == "local" else None)  # Ray actors build their own
        test_envs = make_test_envs(config)
        test_env = test_envs["test"]
        key = config.model.observation_key
        if resume:
            test_states = torch.load(run_dir / "qvalue_states.pt", weights_only=True)
        else:
            test_states = sample_test_states(test_env, config.eval.qvalue_states, config.seed,
                                             key)
            with atomic_path(run_dir / "qvalue_states.pt") as partial:
                torch.save(test_states, partial)
        actor = make_actor(config, test_env).to(device)
        tester = make_tester(config, run_dir, actor, test_envs)  # a worker starts from here
        frames_per_iteration = c.frames_per_iteration * c.envs_per_iteration
        exploration = make_exploration(config, test_env.action_spec, device)
        loss, updater = make_loss(config, actor)
        margin = (ExpertMarginLoss(actor, config.loss.expert_margin_weight,
                                   config.loss.expert_margin) if uses_expert(config) else None)
        optimizer, scheduler = make_optimizer(config, loss.parameters())
        buffer = make_replay_buffer(config, test_env.observation_spec[key].shape)
        iterations = c.iterations
        collector = make_collector(
            config, env, EGreedyPolicy(actor, exploration),
            frames=(iterations - start_iteration) * frames_per_iteration,
            random_frames=max(0, c.init_random_frames - start_iteration * frames_per_iteration),
            device=device)
        state: dict[str, Any] = {"iteration": 0, "preset": preset, "tests": [],
                                 "wall_time_s": 0.0}
        envs = {"train": env} if env is not None else {}
        components = dict(actor=actor, loss=loss, optimizer=optimizer, scheduler=scheduler,
                          replay_buffer=buffer, exploration=exploration, run_state=state,
                          simulators=SimulatorState(collector if env is not None else None,
                                                    {**envs, **tester.simulators()}),
                          **tester.checkpointed())
        if updater is not None:
            components["target_updater"] = updater
        values = config_values(config)
        checkpointer = make_checkpointer(run_dir, config.eval.resume_interval, resume,
                                         config=values, **components)
        if resume:
            refuse_edited_config(checkpointer, values)
            restore(checkpointer)
            # Rounds still testing at the resume point are tested again: their rows go too.
            truncate_scalars(run_dir, start_iteration, tester.pending)
            preset = state["preset"]
    tests = state["tests"]
    bar = progress_bar(total=iterations, initial=start_iteration, unit="it",
                       disable=not progress, desc=f"train {config.env.world} ({preset})")
    try:
        # From here a signal stops the run at the end of an iteration: one during the start
        # (W&B's login, the test worker's start) must not kill it outright.
        with StopOnSignal() as stop:
            logger = RunLogger(run_dir, config.logger)
            _start_tests(tester, yield_to_tests)
            start = time.perf_counter() - state["wall_time_s"]
            if c.backend == "ray":
                collector.update_policy_weights_()  # the actors start from these weights
            for iteration, data in enumerate(collector, start=start_iteration + 1):
                loss_value = _iteration(config, data, buffer, exploration, loss, optimizer,
                                        scheduler, updater, logger, iteration, device, margin)
                if c.backend == "ray" and iteration % config.ray.weight_update_interval == 0:
                    collector.update_policy_weights_()
                test_now = iteration % config.eval.test_interval == 0 or iteration == iterations
                if test_now or iteration % config.eval.checkpoint_interval == 0:
                    # Tested weights are always saved: the best test picks the video's weights.
                    _checkpoint(actor, test_states.to(device), iteration, run_dir, logger,
                                keep_weights=test_now or config.eval.keep_weights == "all")
                if test_now:
                    tester.submit(iteration, progress)  # in-process: a bar of its steps
                # The last iteration waits for the last round: tests.json holds every round.
                _record(tester.finished(wait=iteration == iterations, progress=progress),
                        tests, tester, logger)
                # Every iteration, before its resume point: reproduce's bars count these rows.
                eps = exploration.eps.item()
                logger.log_scalar("epsilon", eps, step=iteration)
                state.update(iteration=iteration, wall_time_s=time.perf_counter() - start)
                _save_resume_point(checkpointer, iteration, iterations, stop.requested)
                bar.update()
                bar.set_postfix(loss="-" if math.isnan(loss_value) else f"{loss_value:.3g}",
                                eps=f"{eps:.2f}",
                                test=f"{mean_score(tests[-1]):.0f}" if tests else "-",
                                refresh=False)  # drawn with the count, at tqdm's pace
                if stop.requested and iteration < iterations:
                    raise TrainingInterrupted(run_dir, iteration)
            summary = _finish(config, run_dir, preset, tests, state["wall_time_s"], checkpointer)
    finally:
        bar.close()
        shutdown_collector(collector, config)
        tester.close()
        for opened in (env, *test_envs.values()):
            if opened is not None:
                opened.close(raise_if_closed=False)  # the collector may have closed it
    # Only now: until summary.json and the end state, a crash leaves an older point to resume.
    discard_resume_points(run_dir, keep_newest=config.eval.keep_resume_point)
    return summary


def _finish(config: TrainConfig, run_dir: Path, preset: str, tests: list[dict[str, Any]],
            wall_time_s: float, checkpointer: RunCheckpointer) -> dict[str, Any]:
    """Write a finished run's ``tests.json``, ``summary.json`` and end state; return the summary.

    The end state (``eval.keep_resume_point``) comes last: a run stopped before it resumes
    from its previous point and writes the same files again.
    """
    with atomic_path(run_dir / "tests.json") as partial:
        partial.write_text(json.dumps(tests))
    summary = {"preset": preset, "world": config.env.world, "seed": config.seed,
               "iterations": config.collector.iterations,
               "final_test_score": mean_score(tests[-1]),
               "best_test_score": max(map(mean_score, tests)),
               "wall_time_s": round(wall_time_s, 1),
               **{f"final_test_score_{d}": s for d, s in depth_scores(tests[-1]).items()}}
    with atomic_path(run_dir / "summary.json") as partial:
        partial.write_text(json.dumps(summary, indent=2) + "\n")
    if config.eval.keep_resume_point:
        save(checkpointer, config.collector.iterations, force=True)
    return summary


# Set once this process has lowered its priority: a second run in it must not lower it again.
_yielded = threading.Event()


def _start_tests(tester: InProcessTests | BackgroundTests, yield_to_tests: bool) -> None:
    """Start the test rounds; with ``yield_to_tests``, give their worker the CPU first.

    Once per process: a later run's test worker starts at the lowered priority already and
    gains nothing, so in a reused worker process (``reproduce`` with more runs than workers)
    only the first run yields.
    """
    tester.start()
    if (yield_to_tests and isinstance(tester, BackgroundTests) and hasattr(os, "nice")
            and not _yielded.is_set()):
        os.nice(YIELD_NICENESS)  # the worker, started before, keeps its own priority
        _yielded.set()


def check_startup(config: TrainConfig) -> None:
    """Refuse, before any work or any deletion, what the config asks and this host lacks.

    Checks the logger backends, Ray, prioritized replay's extension, the device and the CNN
    weights file: what a valid config can still name but not get here.

    Raises:
        ValueError: Naming the missing piece and how to get it.
    """
    check_backend(config.logger)
    check_ray(config)
    check_prioritized(config)
    check_device(config.device)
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
        raise ValueError(f"{aside} holds the run that an --overwrite of {run_dir} set aside "
                         "and was stopped before it could put back; move it back to "
                         f"{run_dir} (in place of what is there) or delete it, then start again.")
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
            raise ValueError(f"--overwrite cannot replace {run_dir}: the command runs inside it; "
                             "run it from another folder.")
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
            warnings.warn(f"Could not delete the replaced run {aside}; delete it by hand "
                          "before the next start of this run.", RuntimeWarning, stacklevel=3)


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


def _open_run_dir(config: TrainConfig, run_dir: Path, resume: bool,
                  map_data: bytes | None = None) -> tuple[int, TrainConfig]:
    """Check everything that can fail before any work.

    Returns:
        The iteration to start from, and the config to train with: a map world is read from
        the run folder's own copy (:func:`~qexplore.runs.maps.keep_map_copy`, given
        ``map_data``, the map's bytes, for a new run).
    """
    check_startup(config)
    if resume and config.collector.backend == "ray":
        raise ValueError(f"{run_dir} was collected with collector.backend=ray, whose simulators "
                         "live in Ray actors and cannot be restored exactly; runs with "
                         "collector.backend=local resume exactly. Start it again with "
                         "--overwrite.")
    if resume and (run_dir / "summary.json").is_file() and not resume_iteration(run_dir):
        raise ValueError(f"{run_dir} has finished and kept no resume point "
                         "(eval.keep_resume_point=false), so it cannot be trained longer; "
                         "train a new run with more collector.iterations instead.")
    start_iteration = require_resume_point(run_dir) if resume else 0
    if resume and start_iteration >= config.collector.iterations:
        raise ValueError(f"{run_dir} has trained {start_iteration} iterations already, as many "
                         f"as collector.iterations={config.collector.iterations} asks; to train "
                         "it longer, give more: qexplore train --resume "
                         f"{run_dir} collector.iterations={2 * start_iteration}")
    if not resume and run_dir.is_dir() and any(run_dir.iterdir()):
        # Its checkpoints and logs would mix with the new run's, and evaluate would find them.
        raise ValueError(f"{run_dir} exists already and is not empty; resume it "
                         "(resume=True, qexplore train --resume), replace it (overwrite=True, "
                         "--overwrite), or train into another folder.")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(run_dir / RUN_MARKER) as partial:  # first, so --overwrite knows it
            partial.write_text(MARKER_TEXT)
        (run_dir / "checkpoints").mkdir(exist_ok=True)
    except OSError as err:
        raise ValueError(f"Cannot write the run folder {run_dir} ({err.strerror or err}); "
                         "choose another one with logger.run_dir=... or fix its "
                         "permissions.") from None
    if resume:
        config = with_run_map(config, run_dir)
        if config.collector.iterations != load_run_config(run_dir).collector.iterations:
            dump_config(config, run_dir / RUN_CONFIG)  # trained longer: a later resume goes on
        return start_iteration, config
    world = keep_map_copy(config.env.world, run_dir, map_data)
    config = dataclasses.replace(config, env=dataclasses.replace(config.env, world=world))
    dump_config(config, run_dir / RUN_CONFIG)
    return start_iteration, config


def _save_resume_point(checkpointer: RunCheckpointer, iteration: int, iterations: int,
                       stop_requested: bool) -> None:
    """Write a resume point when one is due or a stop was asked for.

    None at the last iteration: the end state is written after the run's outcome
    (:func:`_finish`).
    """
    if iteration < iterations:
        save(checkpointer, iteration, force=stop_requested)


def _iteration(config: TrainConfig, data: TensorDictBase, buffer: TensorDictReplayBuffer,
               exploration: EGreedyModule, loss: DQNLoss, optimizer: torch.optim.Optimizer,
               scheduler: torch.optim.lr_scheduler.StepLR,
               updater: HardUpdate | SoftUpdate | None, logger: RunLogger,
               iteration: int, device: torch.device, margin: ExpertMarginLoss | None = None
               ) -> float:
    """Store the collected frames and take the gradient steps of one iteration (Algorithm 1).

    Returns the last gradient step's TD loss (logged as ``loss``, Fig. 4); with ``margin``,
    the expert's margin term is logged beside it as ``expert_margin``.
    """
    buffer.extend(data)  # SharedFrames flattens [envs, steps]
    exploration.step(data.numel())
    loss_value = margin_value = math.nan
    if len(buffer) >= config.buffer.batch_size:
        for _ in range(config.collector.updates_per_iteration):
            batch = buffer.sample()
            if device.type != "cpu":  # a no-op move still rebuilds the tensordict every step
                batch = batch.to(device)
            loss_value, margin_value = _update(loss, optimizer, batch, updater, margin)
            if config.buffer.prioritized:  # DQNLoss wrote each transition's td_error
                buffer.update_tensordict_priority(batch)
        logger.log_scalar("loss", loss_value, step=iteration)
        if margin is not None:
            logger.log_scalar("expert_margin", margin_value, step=iteration)
        scheduler.step()  # the schedule counts iterations with gradient steps
    return loss_value


def _record(new_tests: list[dict[str, Any]], tests: list[dict[str, Any]],
            tester: InProcessTests | BackgroundTests, logger: RunLogger) -> None:
    """Append finished test rounds to the run's and log their scores (and test memory)."""
    for test in new_tests:
        tests.append(test)
        logger.log_scalar("test_score", mean_score(test), step=test["iteration"])
        for depth, score in depth_scores(test).items():
            logger.log_scalar(f"test_score_{depth}", score, step=test["iteration"])
        if tester.worker_rss_mb is not None:
            logger.log_scalar("rss_mb_tests", tester.worker_rss_mb, step=test["iteration"])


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
        raise ValueError(f"device={device} but torch sees {count} CUDA device(s) "
                         f"(torch {torch.__version__}, CUDA build: {torch.version.cuda}); "
                         "use device=cpu, or install a CUDA build of torch on a GPU machine.")


def _update(loss: DQNLoss, optimizer: torch.optim.Optimizer, batch: TensorDictBase,
            updater: HardUpdate | SoftUpdate | None, margin: ExpertMarginLoss | None = None
            ) -> tuple[float, float]:
    """One gradient step; returns the TD loss and the margin term (NaN without one)."""
    td_loss = loss(batch)["loss"]
    margin_loss = margin(batch) if margin is not None else None
    optimizer.zero_grad()
    (td_loss if margin_loss is None else td_loss + margin_loss).backward()
    optimizer.step()
    if updater is not None:
        updater.step()
    return float(td_loss.detach()), math.nan if margin_loss is None else float(margin_loss.detach())


def _checkpoint(actor: QValueActor, test_states: torch.Tensor, iteration: int, run_dir: Path,
                logger: RunLogger, keep_weights: bool = True) -> None:
    """Log Q-values and memory, and save the Q-network weights with ``keep_weights``.

    Logs the test set's mean Q-value per command (Fig. 5) and the process's resident memory
    (``rss_mb``, flat once the replay buffer is full). A network that reads the previous
    command (``model.previous_action``) is given straight, as after a reset.
    """
    inputs = [test_states]
    if PREVIOUS_ACTION_KEY in actor.in_keys:
        inputs.append(torch.full(test_states.shape[:1], CLASSES.index("straight"),
                                 device=test_states.device))
    with torch.no_grad():
        q = actor.module[0].module(*inputs).mean(0)  # the QNetwork inside the actor
    for name, value in zip(("q_left", "q_straight", "q_right"), q.tolist(), strict=True):
        logger.log_scalar(name, value, step=iteration)
    logger.log_scalar("rss_mb", resident_memory_mb(), step=iteration)
    if not keep_weights:
        return
    weights = {key: value.cpu() for key, value in actor.state_dict().items()}
    save_weights(checkpoint_path(run_dir, iteration), iteration, weights, q.tolist())
