"""Baselines on the bare simulator: random or straight-only commands, or the scripted expert.

``qexplore rollout`` drives worlds with them: the expert's survival says whether a world can be
driven at all with the three commands (a ceiling for learned policies), random and
straight-only commands are floors a learned policy must beat.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from qexplore.envs.config import CorridorConfig
from qexplore.envs.core import ACTIONS, END_LABELS, CorridorSim
from qexplore.envs.expert import Expert

#: The policies `rollout()` drives.
POLICIES = ("random", "straight", "expert")


@dataclass(frozen=True)
class RolloutEpisode:
    """One episode of `rollout()`: its world, number, steps, return and how it ended."""

    world: str
    episode: int
    steps: int
    total: float
    end: str


@dataclass(frozen=True)
class RolloutStatistics:
    """What `rollout_statistics()` says of a rollout's episodes."""

    mean_steps: float
    sd_steps: float
    mean_return: float
    sd_return: float
    survived: int
    steps: int
    elapsed_s: float
    common: list[tuple[float, int]]


def rollout_policy(policy: str, sim: CorridorSim, rng: np.random.Generator
                   ) -> Callable[[np.ndarray], int]:
    """A policy of `POLICIES`: the command for a pose."""
    if policy == "expert":
        return Expert(sim).act
    if policy == "straight":
        straight = ACTIONS.index("straight")
        return lambda pose: straight
    return lambda pose: int(rng.integers(3))


def rollout_episode(sim: CorridorSim, act: Callable[[np.ndarray], int]
                    ) -> tuple[int, float, str]:
    """Steps, return and end of one episode of ``act``."""
    result = sim.reset()
    steps, total = 0, 0.0
    while True:
        result = sim.step(act(result.pose))
        steps, total = steps + 1, total + result.reward
        if result.terminated or result.truncated:
            break
    return steps, total, END_LABELS[int(result.cause) if result.terminated else 0]


def rollout(worlds: Sequence[str], policy: str, config: CorridorConfig, seed: int,
            episodes: int, progress: bool = False) -> list[RolloutEpisode]:
    """``episodes`` episodes of ``policy`` (one of `POLICIES`) in each world.

    The simulator of world k is seeded ``seed + k``; the random commands are drawn from one
    generator seeded ``seed``.
    """
    rng = np.random.default_rng(seed)
    rows = []
    with tqdm(total=len(worlds) * episodes, desc=f"{policy} policy", unit="episode",
              disable=not progress) as bar:
        for index, world in enumerate(worlds):  # one simulator at a time: one PyBullet client
            sim = CorridorSim(world, config)
            sim.seed(seed + index)
            act = rollout_policy(policy, sim, rng)
            try:
                for episode in range(episodes):
                    rows.append(RolloutEpisode(sim.world.name, episode,
                                               *rollout_episode(sim, act)))
                    bar.update()
            finally:
                sim.close()
    return rows


def rollout_statistics(rows: Sequence[RolloutEpisode], elapsed_s: float) -> RolloutStatistics:
    """Mean and spread of the steps and returns, survivals, and the five commonest returns."""
    lengths = np.array([r.steps for r in rows])
    returns = np.array([r.total for r in rows])
    return RolloutStatistics(
        float(lengths.mean()), float(lengths.std()), float(returns.mean()),
        float(returns.std()), sum(r.end == "step cap" for r in rows), int(lengths.sum()),
        elapsed_s, collections.Counter(float(r) for r in returns).most_common(5))
