"""Greedy evaluation episode-steps/s: one at a time, in a process pool, and batched.

The shipped ``zoo:procedural`` policy drives held-out procedural networks, each episode capped
at ``--steps`` steps, three ways, every figure measured in this run:

1. **one at a time**: ``run_episodes`` in this process (``qexplore evaluate``, a run's test
   rounds, ``compare --workers 1``);
2. **process pool**: ``compare``'s ``evaluate(..., workers=N)``, each (world, depth) task driven
   whole in one of N processes with one torch thread (``compare --workers N``);
3. **batched**: N corridors stepping together in ``CorridorWorkers`` (TorchRL's
   ``ParallelEnv``, downsampling in the workers; ``make_training_env(num_envs=N)``) with the
   frozen CNN and the Q-network run once per step in this process on the stacked
   observations of all N.

It then times the parts of one step in this process: the simulator alone (physics and the
160 x 120 render) and the CNN plus Q-network per frame at batch 1 and at batch 8. The
simulator is work no arrangement removes, so on C cores no arrangement drives more than
``C x (one-at-a-time steps/s) x (one-at-a-time ms per step) / (simulator ms per step)``
greedy steps per second; the script prints that bound beside the measured ratios.

    python benchmarks/eval_throughput.py [--worlds 4] [--steps 200] [--workers 2 4 8]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import torch
from tensordict import TensorDict
from torchrl.envs import ExplorationType, set_exploration_type

from qexplore.envs.procedural import heldout_worlds
from qexplore.evaluation import run_episodes
from qexplore.experiments.compare import evaluate
from qexplore.experiments.compare_policies import policies_from_runs
from qexplore.experiments.loading import load_run
from qexplore.pipeline import make_training_env
from qexplore.transforms import FrozenCNNFeatures
from qexplore.zoo.catalog import resolve

POLICY = "zoo:procedural"


def one_at_a_time(worlds: list[str], steps: int) -> tuple[float, float]:
    """Steps/s of ``run_episodes`` over the worlds in turn, and its mean ms per step."""
    total, elapsed = 0, 0.0
    for world in worlds:
        _, _, env, actor = load_run(POLICY, 0, steps, world=world)
        run_episodes(actor, env, 1, 5)  # warm-up: the first render and forward pass
        start = time.perf_counter()
        total += sum(e.steps for e in run_episodes(actor, env, 1, steps))
        elapsed += time.perf_counter() - start
        env.close()
    return total / elapsed, 1000 * elapsed / total


def process_pool(worlds: list[str], steps: int, workers: int) -> float:
    """Steps/s of compare's task pool (process start-up included, as a user meets it)."""
    start = time.perf_counter()
    results = evaluate(
        policies_from_runs([POLICY]),
        {"held-out": worlds},
        noise="clean",
        episodes=1,
        max_steps=steps,
        workers=workers,
        progress=False,
    )
    return sum(r.steps for r in results) / (time.perf_counter() - start)


def batched(worlds: list[str], steps: int, workers: int) -> float:
    """Steps/s of ``workers`` corridors stepped together, the networks once per step.

    The corridors drive the first world from starts seeded 0 to ``workers - 1`` (the
    training env of ``collector.num_envs``); a corridor whose episode ends starts the next
    one, so every step of the timed loop drives ``workers`` frames.
    """
    _, config, _ = resolve(POLICY)
    _, _, single, actor = load_run(POLICY, 0, steps)  # the actor reads one env's observations
    single.close()
    section = dataclasses.replace(config.env, world=worlds[0], max_episode_steps=steps)
    env = make_training_env(section, seed=0, num_envs=workers, model=config.model)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset()
        for _ in range(3):  # warm-up: worker start-up is not timed
            _, td = env.step_and_maybe_reset(actor(td))
        start = time.perf_counter()
        for _ in range(steps):
            _, td = env.step_and_maybe_reset(actor(td))
        elapsed = time.perf_counter() - start
    env.close(raise_if_closed=False)
    return steps * workers / elapsed


def step_parts(world: str, repeats: int = 200) -> dict[str, float]:
    """Milliseconds of the simulator's step and of the networks per frame, in this process.

    The simulator drives the greedy policy's own commands of one episode, replayed (resets
    are not timed).
    """
    _, _, env, actor = load_run(POLICY, 0, repeats, world=world)
    run_episodes(actor, env, 1, repeats)
    sim = env.base_env.sim
    episode = sim.snapshot()
    sim.reset(tuple(episode["episode_start"]))
    start = time.perf_counter()
    for command in episode["actions"]:
        sim.step(command)
    parts = {"simulator step": 1000 * (time.perf_counter() - start) / len(episode["actions"])}
    cnn = next(t for t in env.transform if isinstance(t, FrozenCNNFeatures))
    for batch in (1, 8):
        depth = torch.rand(batch, 1, 120, 160)
        calls = repeats // batch + 1
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            start = time.perf_counter()
            for _ in range(calls):
                actor(TensorDict(features=cnn.cnn.features(depth), batch_size=[batch]))
            elapsed = time.perf_counter() - start
        parts[f"CNN + Q-network per frame, batch {batch}"] = 1000 * elapsed / (calls * batch)
    env.close()
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", type=int, default=4, help="held-out networks driven")
    parser.add_argument("--steps", type=int, default=200, help="step cap of an episode")
    parser.add_argument("--workers", type=int, nargs="+", default=[2, 4, 8])
    args = parser.parse_args()
    torch.set_num_threads(1)  # as compare's workers: one torch thread per process
    cores = os.cpu_count() or 1
    print(
        f"machine: {platform.processor() or platform.machine()}, {cores} CPUs, "
        f"torch {torch.__version__}, 1 torch thread per process"
    )
    worlds = heldout_worlds(args.worlds)
    base, ms_per_step = one_at_a_time(worlds, args.steps)
    rates = {"one at a time": base}
    for n in args.workers:
        rates[f"process pool, {n} processes"] = process_pool(worlds, args.steps, n)
    for n in args.workers:
        rates[f"batched, {n} corridors"] = batched(worlds, args.steps, n)
    parts = step_parts(worlds[0])
    bound = cores * ms_per_step / parts["simulator step"]
    print("\n| variant | steps/s | vs one at a time |\n|---|---:|---:|")
    for name, rate in rates.items():
        print(f"| {name} | {rate:.1f} | {rate / base:.2f} |")
    print("\n| part of a step, this process | ms |\n|---|---:|")
    print(f"| one-at-a-time step (all of it) | {ms_per_step:.2f} |")
    for name, ms in parts.items():
        print(f"| {name} | {ms:.2f} |")
    print(
        f"\nbound: {cores} cores x {ms_per_step:.2f} ms / {parts['simulator step']:.2f} ms "
        f"(the simulator alone) = {bound:.2f} x one at a time, whatever the arrangement"
    )


if __name__ == "__main__":
    main()
