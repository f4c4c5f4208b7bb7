"""Stage 2: [`train()`][qexplore.trainers.dqn.train], Algorithm 1's loop, writing a run folder.

``TransformedEnv(CorridorEnv, Compose(DepthDownsample, [DepthNoise], FrozenCNNFeatures))``
-> ``Collector`` -> ``TensorDictReplayBuffer`` -> `Learner` (``DQNLoss``, target updater,
expert margin, optimizer): [`train()`][qexplore.trainers.dqn.train] assembles them from the
factories of the env, exploration, collector, buffer and learner modules in that order, as
TorchRL's ``dqn_atari.py`` does, then runs the loop: collect, store, learn, log, test, save.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.checkpoint import StopOnSignal
from torchrl.modules import QValueActor

from qexplore._atomic import atomic_path
from qexplore._memory import resident_memory_mb
from qexplore._progress import progress_bar
from qexplore.config import TrainConfig
from qexplore.evaluation import make_eval_envs, sample_eval_states
from qexplore.models import CLASSES, EGreedyPolicy
from qexplore.pipeline import make_actor, make_training_env
from qexplore.runs.layout import checkpoint_path
from qexplore.runs.records import depth_scores, mean_score
from qexplore.runs.weights import save_weights
from qexplore.trainers.collectors import make_collector, shutdown_collector
from qexplore.trainers.exploration import make_exploration
from qexplore.trainers.learner import Learner
from qexplore.trainers.loggers import RunLogger
from qexplore.trainers.losses import uses_expert
from qexplore.trainers.replay import make_replay_buffer
from qexplore.trainers.resume import ResumePoints, SimulatorState
from qexplore.trainers.startup import kept_if_start_fails, open_run_dir
from qexplore.trainers.testers import BackgroundTests, InProcessTests, make_tester
from qexplore.transforms import PREVIOUS_ACTION_KEY


class TrainingInterrupted(RuntimeError):
    """Raised when a signal stopped training; the run was saved and can be resumed.

    The message names the command that resumes the run (``qexplore train --resume RUN``).

    Args:
        run_dir: The run folder.
        iteration: The last iteration done, saved in the resume point.

    Attributes:
        run_dir: The run folder.
        iteration: The last iteration done, saved in the resume point.
    """

    def __init__(self, run_dir: Path, iteration: int) -> None:
        super().__init__(
            f"Training stopped at iteration {iteration}; a resume point was saved. "
            f"Continue with: qexplore train --resume {run_dir}"
        )
        self.run_dir, self.iteration = run_dir, iteration

    def __reduce__(self) -> tuple[type, tuple[Path, int]]:
        # Rebuilt from its fields: a worker process (``qexplore reproduce``) passes it back
        # pickled, and the default rebuild calls __init__ with the message alone.
        return type(self), (self.run_dir, self.iteration)


#: How far a training process that yields to its test worker lowers its own priority.
YIELD_NICENESS = 5


def train(
    config: TrainConfig,
    run_dir: str | Path,
    preset: str = "custom",
    progress: bool = True,
    resume: bool = False,
    overwrite: bool = False,
    yield_to_tests: bool = False,
) -> dict[str, Any]:
    """Run Algorithm 1 and write the run folder.

    The folder gets ``config.yaml``, CSV scalars (``scalars/loss.csv`` every iteration once
    the replay memory holds a batch, ``scalars/epsilon.csv`` every iteration,
    ``scalars/q_left.csv`` etc. at each checkpoint, ``scalars/test_score.csv`` at each test),
    ``checkpoints/iter_XXXXXX.pt`` (Q-network weights) at each test (and every
    ``eval.checkpoint_interval`` iterations with ``eval.keep_weights=all``), ``resume/`` (the
    two newest resume points, written every ``eval.resume_interval`` iterations, and the end
    state once finished, see `qexplore.trainers.resume`),
    ``tests.json`` (every test episode) and ``summary.json``; a run on a map file also keeps a
    copy of it, which it trains and resumes on. SIGINT or SIGTERM stop the run at the end of
    the current iteration, after saving a resume point. The figures, ``results.md`` and
    ``best.gif`` that ``qexplore train`` adds are not written here:
    ``qexplore.experiments.report.write_results(run_dir)`` writes them for a finished run.

    Args:
        config: The run's config.
        run_dir: The run folder.
        preset: Preset name, recorded in the summary (a resumed run keeps its own).
        progress: Show a progress bar.
        resume: Continue the run in ``run_dir`` from its newest resume point; the result is
            the same as if it had never stopped.
        overwrite: Replace an existing ``run_dir``, deleted only once the new run has started:
            a run that cannot start keeps the old folder
            (`kept_if_start_fails()`).
        yield_to_tests: With ``eval.background``, lower this process's priority (``os.nice``
            by `YIELD_NICENESS`) once its test worker has started, so that pending test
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
    map_data = (
        Path(config.env.world).read_bytes()
        if config.env.world.endswith(".map") and not resume
        else None
    )
    # Building the run can still fail on what the config asks (a CNN made for another
    # downsampling, a start the world refuses): a start that fails leaves the folder as it was.
    with kept_if_start_fails(run_dir, replace=overwrite and not resume):
        start_iteration, config = open_run_dir(config, run_dir, resume, map_data)
        device = torch.device(config.device)
        torch.manual_seed(config.seed)
        np.random.seed(config.seed)  # PrioritizedSampler draws from numpy's global generator
        c = config.collector
        env = (
            make_training_env(
                config.env,
                config.seed,
                c.num_envs,
                device=device,
                model=config.model,
                expert_labels=uses_expert(config),
            )
            if c.backend == "local"
            else None
        )  # Ray actors build their own
        test_envs = make_eval_envs(config)
        test_env = test_envs["test"]
        test_states = _qvalue_states(config, run_dir, resume, test_env)
        actor = make_actor(config, test_env).to(device)
        tester = make_tester(config, run_dir, actor, test_envs)  # a worker starts from here
        frames_per_iteration = c.frames_per_iteration * c.envs_per_iteration
        exploration = make_exploration(config, test_env.action_spec, device)
        learner = Learner(config, actor)
        buffer = make_replay_buffer(
            config, test_env.observation_spec[config.model.observation_key].shape
        )
        iterations = c.iterations
        collector = make_collector(
            config,
            env,
            EGreedyPolicy(actor, exploration),
            frames=(iterations - start_iteration) * frames_per_iteration,
            random_frames=max(0, c.init_random_frames - start_iteration * frames_per_iteration),
            device=device,
        )
        state: dict[str, Any] = {"iteration": 0, "preset": preset, "tests": [], "wall_time_s": 0.0}
        envs = {"train": env} if env is not None else {}
        # The component names are the resume points' own: renamed, older points do not load.
        components = dict(
            actor=actor,
            **learner.checkpointed(),
            replay_buffer=buffer,
            exploration=exploration,
            run_state=state,
            **tester.checkpointed(),
        )
        simulators = SimulatorState(
            collector if env is not None else None, {**envs, **tester.simulators()}
        )
        resume_points = ResumePoints(run_dir, config, resume, simulators=simulators, **components)
        if resume:
            resume_points.restore(start_iteration, retested=tester.pending)
            preset = state["preset"]
    tests = state["tests"]
    bar = progress_bar(
        total=iterations,
        initial=start_iteration,
        unit="it",
        disable=not progress,
        desc=f"train {config.env.world} ({preset})",
    )
    try:
        # From here a signal stops the run at the end of an iteration: one during the start
        # (W&B's login, the test worker's start) must not kill it outright.
        with StopOnSignal() as stop:
            logger = RunLogger(run_dir, config.logger)
            _start_tests(tester, yield_to_tests)
            start = time.perf_counter() - state["wall_time_s"]
            if c.backend == "ray":
                collector.update_policy_weights_()  # the actors start from these weights
            # Algorithm 1: collect, store, learn, log, checkpoint and test, then a resume point.
            for iteration, data in enumerate(collector, start=start_iteration + 1):
                buffer.extend(data)  # SharedFrames flattens [envs, steps]
                exploration.step(data.numel())
                scalars = learner.step(buffer)  # the loss (Fig. 4) from the first step on
                if c.backend == "ray" and iteration % config.ray.weight_update_interval == 0:
                    collector.update_policy_weights_()
                test_now = iteration % config.eval.interval == 0 or iteration == iterations
                if test_now or iteration % config.eval.checkpoint_interval == 0:
                    # Tested weights are always saved: the best test picks the video's weights.
                    keep = test_now or config.eval.keep_weights == "all"
                    scalars |= _checkpoint(
                        actor, test_states.to(device), iteration, run_dir, keep_weights=keep
                    )
                if test_now:
                    tester.submit(iteration, progress)  # in-process: a bar of its steps
                # The last iteration waits for the last round: tests.json holds every round.
                _record(
                    tester.finished(wait=iteration == iterations, progress=progress),
                    tests,
                    tester,
                    logger,
                )
                scalars["epsilon"] = exploration.eps.item()
                # Every iteration, before its resume point: reproduce's bars count these rows.
                logger.log_scalars(scalars, step=iteration)
                state.update(iteration=iteration, wall_time_s=time.perf_counter() - start)
                resume_points.save_due(iteration, stop.requested)
                _advance(bar, scalars, tests)
                if stop.requested and iteration < iterations:
                    raise TrainingInterrupted(run_dir, iteration)
            summary = _finish(config, run_dir, preset, tests, state["wall_time_s"])
            # Last: a run stopped before its end state resumes from its previous point and
            # writes the same files again.
            resume_points.save_end()
    finally:
        bar.close()
        shutdown_collector(collector, config)
        tester.close()
        for opened in (*envs.values(), *test_envs.values()):
            opened.close(raise_if_closed=False)  # the collector may have closed it
    # Only now: until summary.json and the end state, a crash leaves an older point to resume.
    resume_points.discard()
    return summary


def _qvalue_states(config: TrainConfig, run_dir: Path, resume: bool, test_env: Any) -> torch.Tensor:
    """The states whose mean Q-values each checkpoint logs: sampled once, saved in the run."""
    path = run_dir / "qvalue_states.pt"
    if resume:
        return torch.load(path, weights_only=True)
    states = sample_eval_states(
        test_env, config.eval.qvalue_states, config.seed, config.model.observation_key
    )
    with atomic_path(path) as partial:
        torch.save(states, partial)
    return states


def _finish(
    config: TrainConfig, run_dir: Path, preset: str, tests: list[dict[str, Any]], wall_time_s: float
) -> dict[str, Any]:
    """Write a finished run's ``tests.json`` and ``summary.json``; return the summary."""
    with atomic_path(run_dir / "tests.json") as partial:
        partial.write_text(json.dumps(tests))
    summary = {
        "preset": preset,
        "world": config.env.world,
        "seed": config.seed,
        "iterations": config.collector.iterations,
        "final_test_score": mean_score(tests[-1]),
        "best_test_score": max(map(mean_score, tests)),
        "wall_time_s": round(wall_time_s, 1),
        **{f"final_test_score_{d}": s for d, s in depth_scores(tests[-1]).items()},
    }
    with atomic_path(run_dir / "summary.json") as partial:
        partial.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


# Set once this process has lowered its priority: a second run in it must not lower it again.
_yielded = threading.Event()


def _start_tests(tester: InProcessTests | BackgroundTests, yield_to_tests: bool) -> None:
    """Start the evaluation rounds; with ``yield_to_tests``, give their worker the CPU first.

    Once per process: a later run's test worker starts at the lowered priority already and
    gains nothing, so in a reused worker process (``reproduce`` with more runs than workers)
    only the first run yields.
    """
    tester.start()
    if (
        yield_to_tests
        and isinstance(tester, BackgroundTests)
        and hasattr(os, "nice")
        and not _yielded.is_set()
    ):
        os.nice(YIELD_NICENESS)  # the worker, started before, keeps its own priority
        _yielded.set()


def _record(
    new_tests: list[dict[str, Any]],
    tests: list[dict[str, Any]],
    tester: InProcessTests | BackgroundTests,
    logger: RunLogger,
) -> None:
    """Append finished evaluation rounds to the run's and log their scores (and test memory)."""
    for test in new_tests:
        tests.append(test)
        scalars = {
            "test_score": mean_score(test),
            **{f"test_score_{depth}": s for depth, s in depth_scores(test).items()},
        }
        if tester.worker_rss_mb is not None:
            scalars["rss_mb_tests"] = tester.worker_rss_mb
        logger.log_scalars(scalars, step=test["iteration"])


def _advance(bar: Any, scalars: dict[str, float], tests: list[dict[str, Any]]) -> None:
    """Count an iteration on the progress bar, with its loss, epsilon and latest test score."""
    bar.update()
    loss = scalars.get("loss", math.nan)
    bar.set_postfix(
        loss="-" if math.isnan(loss) else f"{loss:.3g}",
        eps=f"{scalars['epsilon']:.2f}",
        test=f"{mean_score(tests[-1]):.0f}" if tests else "-",
        refresh=False,
    )  # drawn with the count, at tqdm's pace


def _checkpoint(
    actor: QValueActor,
    test_states: torch.Tensor,
    iteration: int,
    run_dir: Path,
    keep_weights: bool = True,
) -> dict[str, float]:
    """Save the Q-network weights with ``keep_weights``; return the checkpoint's scalars.

    The scalars are the test set's mean Q-value per command (``q_left``, ``q_straight``,
    ``q_right``: Fig. 5) and the process's resident memory (``rss_mb``, flat once the replay
    buffer is full). A network that reads the previous command (``model.previous_action``) is
    given straight, as after a reset.
    """
    inputs = [test_states]
    if PREVIOUS_ACTION_KEY in actor.in_keys:
        inputs.append(
            torch.full(test_states.shape[:1], CLASSES.index("straight"), device=test_states.device)
        )
    with torch.no_grad():
        q = actor.module[0].module(*inputs).mean(0)  # the QNetwork inside the actor
    scalars = dict(zip(("q_left", "q_straight", "q_right"), q.tolist(), strict=True))
    scalars["rss_mb"] = resident_memory_mb()
    if keep_weights:
        weights = {key: value.cpu() for key, value in actor.state_dict().items()}
        save_weights(checkpoint_path(run_dir, iteration), iteration, weights, q.tolist())
    return scalars
