"""Corridors stepped in worker processes: TorchRL's ``ParallelEnv``, made to share two cores."""

from __future__ import annotations

import functools
import multiprocessing
import os
import time
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import ParallelEnv

#: Seconds between polls of the workers' done flags.
POLL_INTERVAL = 1e-4


class CorridorWorkers(ParallelEnv):
    """TorchRL's ``ParallelEnv``, made to share two cores with a main process.

    Two changes, both measured in ``benchmarks/parallel_throughput.py``:

    - **It sleeps while the workers step.** ``ParallelEnv`` busy-waits on the workers'
      shared-memory done flags. That is fastest with a spare core, but with as many workers
      as cores (2 on a laptop-class machine) the spinning main process takes the core a
      worker needs: 2 workers then step no faster than 1. The same flags are polled every
      :attr:`poll_interval` seconds instead.
    - **A step and the reset it causes are one round trip.** Under a ``TransformedEnv``
      (the frozen CNN in the main process), TorchRL steps the workers, then sends the ones
      whose episode ended a second command to reset, while the others wait. Here each
      worker runs ``step_and_maybe_reset`` itself (TorchRL's own batched call) and the reset
      observations are handed to the ``reset`` that follows. A collector gets the same data
      as with TorchRL's two round trips (each worker resets at the same moment with the same
      random draws); a worker resets as soon as its episode ends, even under a plain
      ``step``.
    - **Woken workers do not preempt the main process** (Linux). The main process sends
      each worker its command in turn; a worker woken by the first command took the main
      process's core, and the second command left about 2 ms later (median 2.1 ms of a
      20 ms step, 2 workers on 2 cores). The workers run under ``SCHED_BATCH``, which a
      woken task uses to wait for the running one to sleep instead of preempting it; the
      second command then leaves 0.02 ms after the first. No privilege is needed, and where
      the call is refused the workers run as before.
    """

    #: Seconds between polls; ``None`` keeps TorchRL's busy-wait.
    poll_interval: float | None = POLL_INTERVAL
    #: The post-reset observations of the last step and which workers were reset.
    _pending_reset: tuple[TensorDictBase, torch.Tensor] | None = None

    def __init__(self, num_workers: int, create_env_fn: Any, **kwargs: Any) -> None:
        if callable(create_env_fn):
            create_env_fn = [create_env_fn] * num_workers
        super().__init__(
            num_workers,
            [functools.partial(_as_batch_process, make) for make in create_env_fn],
            **kwargs,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self._use_buffers:  # the pipe mode has no batched step-and-reset
            return super()._step(tensordict)
        # A "next" entry in the input (left by rand_step, say) would be passed on to the
        # workers as recurrent state, which these envs do not read.
        stepped, after_reset = ParallelEnv.step_and_maybe_reset(self, tensordict.exclude("next"))
        next_td = stepped.get("next")
        self._pending_reset = (after_reset, next_td.get("done").reshape(self.batch_size))
        return next_td

    def _reset(self, tensordict: TensorDictBase | None, **kwargs: Any) -> TensorDictBase:
        pending, self._pending_reset = self._pending_reset, None
        if pending is not None and tensordict is not None and not kwargs:
            after_reset, done = pending
            requested = tensordict.get("_reset", None)
            if requested is not None and torch.equal(requested.reshape(done.shape), done):
                return after_reset  # the workers reset already, at the end of the step
        return super()._reset(tensordict, **kwargs)

    def _wait_for_workers(self, workers_range: Any) -> None:
        if not self._use_buffers or self.poll_interval is None:  # the pipe mode blocks
            return super()._wait_for_workers(workers_range)
        flags, index = self._shm_done_flags, self._worker_indices
        start = time.monotonic()
        next_check = start + 1.0
        while not all(flags[index[i]] for i in workers_range):
            now = time.monotonic()
            if now > next_check:  # once a second: a worker that died never raises its flag
                next_check = now + 1.0
                dead = [i for i in workers_range if not self._workers[i].is_alive()]
                if dead:
                    raise RuntimeError(f"Env workers {dead} died (their error is printed above).")
                if now - start > self.BATCHED_PIPE_TIMEOUT:
                    raise RuntimeError(
                        f"Env workers {list(workers_range)} did not finish "
                        f"within {self.BATCHED_PIPE_TIMEOUT} s."
                    )
            time.sleep(self.poll_interval)
        for i in workers_range:
            flags[index[i]] = 0


def _as_batch_process(make_env: Any, *args: Any, **kwargs: Any) -> Any:
    """Build a worker's env after switching the worker to ``SCHED_BATCH`` (see above).

    Only in a child process: an env built in the main process (TorchRL may build one there
    for metadata) leaves the main process's policy alone.
    """
    in_worker = multiprocessing.parent_process() is not None
    if in_worker and hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_BATCH"):
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError:  # a sandbox may refuse it: the worker only loses speed
            pass
    return make_env(*args, **kwargs)
