"""Run tasks in this process or in a pool of fresh processes, with one torch thread either way.

One torch thread in both places gives the same results, so a command drives the same episodes
whatever its ``--workers``.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import torch

T = TypeVar("T")


def _one_torch_thread() -> None:
    """Evaluation workers' initializer: every episode is driven with one torch thread."""
    torch.set_num_threads(1)


def _in_this_process(
    function: Callable[..., T], tasks: list[tuple[Any, ...]]
) -> Iterator[tuple[int, T]]:
    """Run ``tasks`` here, with one torch thread as in the workers (the same episodes)."""
    threads = torch.get_num_threads()
    _one_torch_thread()
    try:
        for i, task in enumerate(tasks):
            yield i, function(*task)
    finally:
        torch.set_num_threads(threads)


def _in_pool(
    pool: concurrent.futures.Executor, function: Callable[..., T], tasks: list[tuple[Any, ...]]
) -> Iterator[tuple[int, T]]:
    """The tasks in ``pool``, each result with its task's index as it is done."""
    futures = {pool.submit(function, *task): i for i, task in enumerate(tasks)}
    try:
        for future in concurrent.futures.as_completed(futures):
            yield futures[future], future.result()
    finally:  # a failed task (or Ctrl-C) drops the tasks that have not started
        for future in futures:
            future.cancel()


@contextlib.contextmanager
def task_results(
    function: Callable[..., T], tasks: list[tuple[Any, ...]], workers: int
) -> Iterator[Iterator[tuple[int, T]]]:
    """``(i, function(*tasks[i]))`` for each task, as each is done.

    In this process for one worker or one task (no process start-up, in task order), else in
    a pool of ``workers`` fresh processes (in the order they finish); both with one torch
    thread, so the results are the same. ``function`` must be importable by name (the pool
    spawns its processes). A task that raises raises here, after the results of those done
    before it.
    """
    if workers <= 1 or len(tasks) <= 1:
        yield _in_this_process(function, tasks)
        return
    context = multiprocessing.get_context("spawn")  # PyBullet clients are not forked
    with concurrent.futures.ProcessPoolExecutor(
        min(workers, len(tasks)), mp_context=context, initializer=_one_torch_thread
    ) as pool:
        yield _in_pool(pool, function, tasks)
