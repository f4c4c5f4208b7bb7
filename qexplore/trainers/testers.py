"""Where a run's evaluation rounds are driven: in the training process, or in a worker process.

An evaluation round of the paper's protocol drives 5 greedy episodes; once the policy survives, each
runs to the 1000-step cap and a round costs a minute of simulation, during which an in-process
run (:class:`InProcessTests`, the default) does not train. With ``eval.background=true``,
:class:`BackgroundTests` drives the rounds in a worker process instead, on another core. The
worker owns the test envs, started where the trainer's test envs stood, and loads each round's
weights from the checkpoint the trainer saved at that iteration. Rounds run one after the other
in the order submitted, so the test env's random draws follow the same sequence as in-process
rounds and every episode is the same, number for number (``tests/trainers/test_background.py``).

For an exact resume, :meth:`BackgroundTests.state_dict` holds the test envs' state after the
last round the trainer has received and the iterations still being tested; a resumed run
starts its worker from that state and submits those rounds again. (In-process, the test envs
are saved with the other simulators.)
"""

from __future__ import annotations

import multiprocessing
import queue
import signal
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from torchrl.modules import QValueActor

from qexplore._memory import resident_memory_mb
from qexplore._progress import progress_bar
from qexplore.config import TrainConfig
from qexplore.evaluation import make_eval_envs, run_eval_round
from qexplore.pipeline import CorridorPipeline, load_actor
from qexplore.runs.layout import checkpoint_path
from qexplore.trainers.resume import SimulatorState

#: Seconds between checks that the worker is alive while waiting for a round.
POLL_S = 1.0


def _serve(
    config: TrainConfig,
    run_dir: Path,
    env_state: dict[str, list[dict[str, Any]]],
    threads: int,
    jobs: Any,
    results: Any,
) -> None:
    """Worker process: run each submitted round, send back its episodes and the envs' state."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the trainer, which stops us
    torch.set_num_threads(threads)
    envs: dict[str, CorridorPipeline] = {}
    iteration = None
    try:
        envs = make_eval_envs(config)
        SimulatorState(None, envs).load_state_dict(env_state)
        while (iteration := jobs.get()) is not None:
            actor = load_actor(checkpoint_path(run_dir, iteration), config, envs["test"])
            test = run_eval_round(actor, envs, config, iteration)
            results.put(
                (iteration, test, SimulatorState(None, envs).state_dict(), resident_memory_mb())
            )
    except Exception as err:  # the trainer raises it, with the worker's traceback
        results.put(
            (None, (iteration, f"{type(err).__name__}: {err}"), traceback.format_exc(), None)
        )
    finally:
        for env in envs.values():
            env.close()


class InProcessTests:
    """The evaluation rounds of one run, each driven in this process when it is submitted.

    Args:
        actor: The Q-network actor being trained.
        envs: The test envs (:func:`qexplore.evaluation.make_eval_envs`).
        config: The run's config.
    """

    #: Rounds submitted and not yet driven: none, each is driven at once.
    pending: tuple[int, ...] = ()
    #: No worker process: no memory of its own.
    worker_rss_mb: float | None = None

    def __init__(
        self, actor: QValueActor, envs: dict[str, CorridorPipeline], config: TrainConfig
    ) -> None:
        self.actor, self.envs, self.config = actor, envs, config
        self._done: list[dict[str, Any]] = []

    def start(self) -> None:
        """Nothing to start."""

    def submit(self, iteration: int, progress: bool = False) -> None:
        """Drive the evaluation round of ``iteration`` now, with the actor as it is.

        ``progress`` shows a bar of its steps: the training bar stands still meanwhile.
        """
        self._done.append(
            run_eval_round(self.actor, self.envs, self.config, iteration, progress=progress)
        )

    def finished(self, wait: bool = False, progress: bool = False) -> list[dict[str, Any]]:
        """The rounds driven since the last call (``tests.json`` entries); none is waited for."""
        done, self._done = self._done, []
        return done

    def close(self) -> None:
        """Nothing to stop."""

    def simulators(self) -> dict[str, CorridorPipeline]:
        """The test envs, saved in resume points with the other simulators."""
        return self.envs

    def checkpointed(self) -> dict[str, Any]:
        """Nothing else to save in resume points."""
        return {}


class BackgroundTests:
    """The evaluation rounds of one run, driven in order by a worker process.

    Args:
        config: The run's config (the worker builds the test envs and the actor from it).
        run_dir: The run folder, whose ``checkpoints/`` hold each round's weights.
        env_state: Where each test env starts, by name (``CorridorPipeline.sim_state()`` of
            the trainer's test envs after sampling the Q-value test states); a resume
            replaces it.
        threads: Torch threads of the worker.
    """

    def __init__(
        self,
        config: TrainConfig,
        run_dir: Path,
        env_state: dict[str, list[dict[str, Any]]],
        threads: int = 1,
    ) -> None:
        self.config, self.run_dir, self.threads = config, run_dir, threads
        self.env_state = env_state
        #: Iterations submitted whose round has not been received.
        self.pending: list[int] = []
        #: Resident memory of the worker after its last round (MiB).
        self.worker_rss_mb: float | None = None
        self._process: Any = None

    def start(self) -> None:
        """Start the worker and submit the rounds a resume point left pending.

        Call it after :meth:`load_state_dict` when resuming.
        """
        # spawn: a forked PyBullet client or torch thread pool is not safe to use.
        context = multiprocessing.get_context("spawn")
        self._jobs, self._results = context.Queue(), context.Queue()
        self._process = context.Process(
            target=_serve,
            name="qexplore-tests",
            daemon=True,
            args=(
                self.config,
                self.run_dir,
                self.env_state,
                self.threads,
                self._jobs,
                self._results,
            ),
        )
        self._process.start()
        for iteration in self.pending:
            self._jobs.put(iteration)

    def submit(self, iteration: int, progress: bool = False) -> None:
        """Test the weights saved at ``iteration`` once the rounds before it are done.

        ``progress`` is :class:`InProcessTests`'s: training goes on meanwhile, and the worker
        draws no bar of its own.

        Raises:
            RuntimeError: If the worker was not started.
        """
        if self._process is None:
            raise RuntimeError("Start BackgroundTests before submitting rounds.")
        self.pending.append(iteration)
        self._jobs.put(iteration)

    def finished(self, wait: bool = False, progress: bool = False) -> list[dict[str, Any]]:
        """The rounds done since the last call (``tests.json`` entries).

        Args:
            wait: Wait for every submitted round, instead of taking only those done.
            progress: While waiting, show a bar of the rounds received whose clock runs (each
                poll may redraw it): the training bar stands still until the last round is in.

        Raises:
            RuntimeError: If a round failed in the worker (with its traceback), or the worker
                died.
        """
        done: list[dict[str, Any]] = []
        # miniters=0: a poll's update(0) redraws the clock, at the bar's mininterval.
        bar = progress_bar(
            total=len(self.pending),
            desc="waiting for the evaluation rounds",
            unit="round",
            disable=not (wait and progress),
            leave=False,
            miniters=0,
        )
        with bar:
            while self.pending:
                message = self._next(wait, lambda: bar.update(0))
                if message is None:
                    break
                iteration, test, env_state, rss = message
                if iteration is None:
                    (failed, error), worker_traceback = test, env_state
                    where = (
                        f"the evaluation round of iteration {failed}"
                        if failed is not None
                        else "building the test env"
                    )
                    raise RuntimeError(
                        f"The test process failed in {where}: {error}\n\nThe "
                        f"test process's traceback:\n{worker_traceback}"
                    )
                self.pending.remove(iteration)
                self.env_state, self.worker_rss_mb = env_state, rss
                done.append(test)
                bar.update()
        return done

    def _next(
        self, wait: bool, tick: Callable[[], object] = lambda: None
    ) -> tuple[Any, ...] | None:
        """The worker's next message; ``None`` if there is none yet and ``wait`` is false.

        ``tick`` is called after each poll that found nothing while waiting.
        """
        while True:
            try:
                return self._results.get(timeout=POLL_S) if wait else self._results.get_nowait()
            except queue.Empty:
                if self._process.is_alive():
                    if not wait:
                        return None
                    tick()
                    continue
            try:  # a worker that failed sent its error just before it exited
                return self._results.get(timeout=POLL_S)
            except queue.Empty:
                raise RuntimeError(
                    f"The test process died (exit code {self._process.exitcode}) while "
                    f"testing iteration {self.pending[0]}; the run can be resumed with "
                    f"qexplore train --resume {self.run_dir}."
                ) from None

    def close(self) -> None:
        """Stop the worker (rounds still pending stay in :meth:`state_dict`)."""
        if self._process is None:
            return
        if self._process.is_alive():
            self._jobs.put(None)
            self._process.join(timeout=5.0)
            if self._process.is_alive():  # busy with a round: its result is not needed
                self._process.terminate()
                self._process.join()
        self._jobs.close()
        self._results.close()
        self._process = None

    def simulators(self) -> dict[str, CorridorPipeline]:
        """No simulator here: the test env lives in the worker."""
        return {}

    def checkpointed(self) -> dict[str, Any]:
        """This object, saved in resume points (see :meth:`state_dict`)."""
        return {"background_tests": self}

    def state_dict(self) -> dict[str, Any]:
        """The test envs' state after the last received round, and the rounds pending."""
        return {"env": self.env_state, "pending": list(self.pending)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from a resume point: :meth:`start` then resubmits its pending rounds.

        Raises:
            RuntimeError: If the worker is running already.
        """
        if self._process is not None:
            raise RuntimeError("Load the state of BackgroundTests before starting it.")
        self.env_state, self.pending = state["env"], list(state["pending"])


def make_tester(
    config: TrainConfig, run_dir: Path, actor: QValueActor, envs: dict[str, CorridorPipeline]
) -> InProcessTests | BackgroundTests:
    """The evaluation rounds of a run as ``eval.background`` asks.

    ``envs`` are the trainer's test envs (:func:`qexplore.evaluation.make_eval_envs`); a
    worker starts from where they stand now, with this process's number of threads.
    """
    if not config.eval.background:
        return InProcessTests(actor, envs, config)
    return BackgroundTests(
        config, run_dir, SimulatorState(None, envs).state_dict(), torch.get_num_threads()
    )
