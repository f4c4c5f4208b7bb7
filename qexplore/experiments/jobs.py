"""Many training runs in worker processes: one job per run folder, with its progress.

:func:`train_jobs` trains the jobs whose run folders are not finished, several at a time, each
worker with its share of the CPU's threads. A worker stops when its parent dies or asks it
to (SIGTERM between jobs), and a stopped job resumes from its last resume point when trained
again.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import torch
from torchrl.checkpoint import StopOnSignal

from qexplore._progress import progress_bar
from qexplore.experiments.plans import Job
from qexplore.experiments.report import write_results
from qexplore.runs.layout import check_replaceable, remove_run_files
from qexplore.trainers.dqn import TrainingInterrupted, train
from qexplore.trainers.resume import resume_iteration
from qexplore.trainers.startup import check_startup, refuse_set_aside

# A training worker's state, read by its orphan watch: a job is running; the parent is gone;
# a signal stopped this worker, which then starts no job still queued to it.
_training, _orphaned, _stopped = threading.Event(), threading.Event(), threading.Event()


def _stop_when_orphaned(parent: int, interval: float = 1.0) -> None:
    """Worker thread: once ``parent`` is gone, stop the running job, then end this process.

    A parent killed outright cannot stop its workers; this way the run saves a resume point
    and stops instead of training on with nobody to collect it, and the worker exits instead
    of waiting forever for a job that no one will send.
    """
    while os.getppid() == parent:
        time.sleep(interval)
    _orphaned.set()
    if _training.is_set():
        os.kill(os.getpid(), signal.SIGTERM)  # saves a resume point at the iteration's end
    while _training.is_set():
        time.sleep(interval)
    os._exit(1)  # no result can reach a dead parent; skip the pool's shutdown handshake


def _on_sigterm_between_jobs(signum: int, frame: Any) -> None:
    """A worker's SIGTERM outside ``train`` (which has its own): stop a starting job, or ignore.

    The parent stops every worker alike; an idle one killed by it would break the pool, which
    then kills the others with a second signal and cuts their resume points' saves short.
    """
    _stopped.set()
    if _training.is_set():
        raise KeyboardInterrupt(f"signal {signum} while the run was starting")


def _start_worker() -> None:
    """Training workers' initializer: their own process group, and a watch on the parent.

    Out of the terminal's process group, Ctrl-C reaches the parent alone, which stops each
    worker once (a second signal would cut a worker's save short).
    """
    if hasattr(os, "setpgrp"):  # POSIX
        os.setpgrp()
    signal.signal(signal.SIGTERM, _on_sigterm_between_jobs)
    if hasattr(signal, "pthread_sigmask"):  # held since the spawn (_sigterm_held): take it now
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    threading.Thread(target=_stop_when_orphaned, args=(os.getppid(),), daemon=True).start()


@contextlib.contextmanager
def _sigterm_held() -> Iterator[None]:
    """Hold SIGTERM in this thread, and in the workers it spawns, until the block ends.

    A spawned worker inherits the signal mask, so a SIGTERM that reaches it while it still
    imports torch, before :func:`_start_worker` installs its handler, waits for the handler
    instead of killing the worker (which breaks the pool); this process takes its own at the
    end of the block.
    """
    if not hasattr(signal, "pthread_sigmask"):  # Windows: no masks
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _stop_workers(futures: list[concurrent.futures.Future[Any]]) -> None:
    """Ask every running training worker to save and stop; jobs not started never start."""
    for future in futures:
        future.cancel()
    for child in multiprocessing.active_children():
        os.kill(child.pid, signal.SIGTERM)  # type: ignore[arg-type]


def _train_one(job: Job, threads: int, overwrite: bool) -> dict[str, Any]:
    """Worker process: train (resume, or replace) one run and write its figures and results.md."""
    _training.set()
    try:
        if _orphaned.is_set():  # queued before the parent died: nobody waits for it
            os._exit(1)
        if _stopped.is_set():  # the pool hands out a job or two ahead: this one came too late
            raise KeyboardInterrupt(f"{job.run_dir} was not started: a signal stopped the runs")
        torch.set_num_threads(threads)
        resume = not overwrite and resume_iteration(job.run_dir) > 0
        summary = train(
            job.config,
            job.run_dir,
            job.preset,
            progress=False,
            resume=resume,
            overwrite=overwrite,
            yield_to_tests=True,
        )
        write_results(job.run_dir)
        return summary
    except TrainingInterrupted:
        _stopped.set()  # train's own handler took the signal
        raise
    finally:
        _training.clear()


def _progress(run_dir: Path) -> tuple[int, dict[str, str]]:
    """The last iteration, loss and test score of a running run, from its CSV logs.

    The iteration is the last row of ``epsilon.csv``, which training writes every iteration
    (``loss.csv`` starts only once the replay memory holds a batch); once ``summary.json`` is
    written the postfix says that the figures and the video are being made.
    """

    def last_row(name: str) -> list[str]:
        path = run_dir / "scalars" / f"{name}.csv"
        if not path.is_file():
            return []
        with path.open("rb") as file:  # only the tail: these grow by a row per iteration
            offset = max(0, path.stat().st_size - 200)
            file.seek(offset)
            # Whole rows only: the first may be cut by the offset, the last by the writer.
            rows = file.read().decode().split("\n")[1 if offset else 0 : -1]
        rows = [row for row in rows if row.count(",") == 1]
        return rows[-1].split(",") if rows else []

    iteration, loss, test = last_row("epsilon"), last_row("loss"), last_row("test_score")
    postfix = {
        "loss": f"{float(loss[1]):.3g}" if loss else "-",
        "test": f"{float(test[1]):.0f}" if test else "-",
    }
    if (run_dir / "summary.json").is_file() and not (run_dir / "results.md").is_file():
        postfix["now"] = "figures and video"
    return (int(iteration[0]) if iteration else 0), postfix


def _jobs_to_train(jobs: Sequence[Job], overwrite: bool) -> list[Job]:
    """The jobs to train: all with ``overwrite``, else those not finished yet.

    A run stopped before its first resume point has nothing to keep: the files it wrote are
    deleted (never any other, :func:`~qexplore.runs.layout.remove_run_files`); with
    ``overwrite``, each run replaces its folder once it has started
    (:func:`~qexplore.trainers.startup.kept_if_start_fails`).
    """
    if overwrite:
        return list(jobs)
    todo = []
    for job in jobs:
        if (job.run_dir / "summary.json").is_file():
            continue  # finished earlier: reused
        if job.run_dir.exists() and resume_iteration(job.run_dir) == 0:
            remove_run_files(job.run_dir)
        todo.append(job)
    return todo


def train_jobs(
    jobs: Sequence[Job], workers: int | None = None, overwrite: bool = False, progress: bool = True
) -> tuple[float, int]:
    """Train jobs several at a time; finished runs are reused and stopped ones resumed.

    Ctrl-C or SIGTERM to this process stops every running run at the end of its iteration,
    with a resume point saved, and starts no other (the first run's ``TrainingInterrupted``
    is raised); a worker whose parent was killed outright saves and stops by itself.

    Returns:
        The wall time in seconds and the number of worker processes used.
    """
    for job in jobs:  # before deleting anything: a refused run must not cost a finished one
        check_startup(job.config)
        refuse_set_aside(job.run_dir)
        if overwrite and (job.run_dir.exists() or job.run_dir.is_symlink()):
            check_replaceable(job.run_dir)
    for job in jobs:
        job.run_dir.parent.mkdir(parents=True, exist_ok=True)
    todo = _jobs_to_train(jobs, overwrite)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    threads = max(1, (os.cpu_count() or 1) // workers)
    start = time.perf_counter()
    # miniters=0: each poll's update redraws the clock (in a log file every 30 s only).
    bars = {
        job.run_dir: progress_bar(
            total=job.config.collector.iterations,
            unit="it",
            desc=job.run_dir.name,
            position=i,
            miniters=0,
            disable=not progress,
        )
        for i, job in enumerate(todo)
    }

    def show_progress() -> None:
        for run_dir, bar in bars.items():
            iteration, postfix = _progress(run_dir)
            bar.set_postfix(postfix, refresh=False)
            bar.update(iteration - bar.n)

    # spawn: PyBullet clients and torch threads must not be inherited by a fork.
    context = multiprocessing.get_context("spawn")
    with (
        concurrent.futures.ProcessPoolExecutor(
            workers, mp_context=context, initializer=_start_worker
        ) as pool,
        StopOnSignal() as stop,
    ):
        with _sigterm_held():  # each submit spawns a worker, up to ``workers``
            futures = [pool.submit(_train_one, job, threads, overwrite) for job in todo]
        stopping = False
        while not all(f.done() for f in futures):
            if stop.requested and not stopping:  # Ctrl-C or SIGTERM: each run saves and stops
                _stop_workers(futures)
                stopping = True
            show_progress()
            time.sleep(1.0)
        show_progress()  # the runs' last iterations, since the last poll
        for bar in bars.values():
            bar.close()
        for future in futures:
            if not future.cancelled():
                future.result()  # re-raises a worker's error (TrainingInterrupted) here
        if stopping:  # no run was mid-training: each had finished or had not started
            raise KeyboardInterrupt("stopped by a signal between runs")
    return time.perf_counter() - start, workers
