"""Frames/s of the full perception env, in this process and in 1, 2 and 4 ParallelEnv workers.

Two tables, every figure measured in this run, rounds interleaved and the best round kept:

1. env frames/s: ``TransformedEnv(CorridorEnv, DepthDownsample + FrozenCNNFeatures)`` stepped
   in this process, then ``make_training_env(num_envs=N)`` (N ``CorridorEnv`` workers, the
   CNN once per step on the stacked depth in the main process) stepped with random commands;
2. collector frames/s: TorchRL's ``Collector`` over the same envs with the Q-network actor
   and epsilon-greedy exploration, as in training (``collector.num_envs=N``).

Ratios are against one worker process (``N=1 worker``) and against the in-process env.
A third table is the machine's own ceiling: the bare simulator (``CorridorSim.step``: physics +
160 x 120 render, no TorchRL, no CNN, no communication) in N independent processes started
together; no N-worker figure above can scale better than it.
``N=2, busy-wait`` is TorchRL's ``ParallelEnv`` waiting as it does, whose main process spins
while the workers step; the other worker rows poll every 0.1 ms (``CorridorWorkers``). Timing
stops at the last frame counted: starting and stopping worker processes is not timed.

    python benchmarks/parallel_throughput.py [--frames 400] [--rounds 3] [--workers 1 2 4]
"""

from __future__ import annotations

import argparse
import multiprocessing
import multiprocessing.synchronize
import os
import platform
import time

import torch
from torchrl.collectors import Collector
from torchrl.modules import EGreedyModule

from qexplore.config import EnvSection
from qexplore.envs.config import CorridorConfig
from qexplore.envs.core import CorridorSim
from qexplore.models import EGreedyPolicy, make_qvalue_actor
from qexplore.pipeline import POLL_INTERVAL, CorridorWorkers, make_training_env

SECTION = EnvSection(world="circular", max_episode_steps=200)


def env_rate(num_envs: int, in_workers: bool, frames: int) -> float:
    env = make_training_env(SECTION, seed=0, num_envs=num_envs, in_workers=in_workers)
    generator = torch.Generator().manual_seed(0)
    td = env.reset()
    env.rand_step(td)  # warm-up: worker start and first render are not timed
    steps = max(1, frames // num_envs)
    start = time.perf_counter()
    for _ in range(steps):
        td.set("action", torch.randint(3, env.batch_size, generator=generator))
        _, td = env.step_and_maybe_reset(td)
    elapsed = time.perf_counter() - start
    env.close(raise_if_closed=False)
    return steps * num_envs / elapsed


def collector_rate(num_envs: int, in_workers: bool, frames: int) -> float:
    env = make_training_env(SECTION, seed=0, num_envs=num_envs, in_workers=in_workers)
    actor = make_qvalue_actor(env.action_spec_unbatched, (256, 128, 64))
    # The trainer's policy: the Q-network is skipped on steps where every worker explores.
    policy = EGreedyPolicy(
        actor, EGreedyModule(env.action_spec_unbatched, eps_init=0.5, eps_end=0.5)
    )
    # Endless, stopped by hand: a collector that reaches total_frames closes its env inside
    # the last next(), and stopping worker processes takes a second or more.
    collector = Collector(
        env,
        policy,
        frames_per_batch=4 * num_envs,
        total_frames=-1,
        auto_register_policy_transforms=False,
    )
    iterator = iter(collector)
    next(iterator)  # warm-up batch
    start, collected = time.perf_counter(), 0
    while collected < frames:
        collected += next(iterator).numel()
    elapsed = time.perf_counter() - start
    collector.shutdown()
    env.close(raise_if_closed=False)
    return collected / elapsed


def _bare_sim_steps(
    frames: int, barrier: multiprocessing.synchronize.Barrier, rates: multiprocessing.Queue
) -> None:
    sim = CorridorSim("circular", CorridorConfig(width=160, height=120, max_episode_steps=200))
    sim.reset()
    sim.step(1)  # warm-up: the first render is not timed
    barrier.wait()  # all processes step at the same time
    start = time.perf_counter()
    for i in range(frames):
        if sim.step((0, 1, 1, 2)[i % 4]).terminated:
            sim.reset()
    rates.put(frames / (time.perf_counter() - start))
    sim.close()


def bare_sim_rate(processes: int, frames: int) -> float:
    """Total steps/s of ``processes`` independent bare simulators stepping at once."""
    context = multiprocessing.get_context("spawn")
    barrier, rates = context.Barrier(processes), context.Queue()
    workers = [
        context.Process(target=_bare_sim_steps, args=(frames, barrier, rates))
        for _ in range(processes)
    ]
    for worker in workers:
        worker.start()
    total = sum(rates.get() for _ in workers)
    for worker in workers:
        worker.join()
    return total


def table(title: str, rates: dict[str, float]) -> None:
    one = rates["N=1 worker"]
    inproc = rates["in process"]
    print(f"\n{title}")
    print(f"| {'variant':<15} | {'frames/s':>8} | {'vs 1 worker':>11} | {'vs in process':>13} |")
    print(f"|{'-' * 17}|{'-' * 10}|{'-' * 13}|{'-' * 15}|")
    for name, rate in rates.items():
        print(f"| {name:<15} | {rate:8.1f} | {rate / one:11.2f} | {rate / inproc:13.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4])
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"torch {torch.__version__} ({torch.get_num_threads()} threads in the main process)"
    )
    variants = {"in process": (1, False, False)}
    variants.update({f"N={n} worker{'s' if n > 1 else ''}": (n, True, False) for n in args.workers})
    variants["N=2, busy-wait"] = (2, True, True)  # TorchRL's own wait, for comparison
    for title, measure in (
        ("env frames/s (random commands)", env_rate),
        ("collector frames/s (Q-network + epsilon-greedy)", collector_rate),
    ):
        best = dict.fromkeys(variants, 0.0)
        for _ in range(args.rounds):
            for name, (n, in_workers, busy_wait) in variants.items():
                CorridorWorkers.poll_interval = None if busy_wait else POLL_INTERVAL
                best[name] = max(best[name], measure(n, in_workers, args.frames))
        table(title, best)
    ceiling = dict.fromkeys(sorted({1, *args.workers}), 0.0)
    for _ in range(args.rounds):
        for n in ceiling:
            ceiling[n] = max(ceiling[n], bare_sim_rate(n, args.frames))
    print("\nmachine ceiling: bare simulators in N independent processes, steps/s in all")
    print(f"| {'processes':>9} | {'steps/s':>8} | {'vs 1':>5} |\n|{'-' * 11}|{'-' * 10}|{'-' * 7}|")
    for n, rate in ceiling.items():
        print(f"| {n:>9} | {rate:8.1f} | {rate / ceiling[1]:5.2f} |")


if __name__ == "__main__":
    main()
