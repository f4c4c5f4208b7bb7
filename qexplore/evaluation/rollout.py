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

from qexplore._progress import progress_bar
from qexplore.envs.config import CorridorConfig
from qexplore.envs.core import ACTIONS, CorridorSim
from qexplore.envs.expert import Expert
from qexplore.envs.rewards import paper_score
from qexplore.evaluation.episode import Episode

#: The policies `rollout()` drives.
POLICIES = ("random", "straight", "expert")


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


def rollout_policy(
    policy: str, sim: CorridorSim, rng: np.random.Generator
) -> Callable[[np.ndarray], int]:
    """A policy of `POLICIES`: the command for a pose."""
    if policy == "expert":
        return Expert(sim).act
    if policy == "straight":
        straight = ACTIONS.index("straight")
        return lambda pose: straight
    return lambda pose: int(rng.integers(3))


def rollout_episode(sim: CorridorSim, act: Callable[[np.ndarray], int]) -> Episode:
    """One episode of ``act`` on the bare simulator, from its next reset."""
    result = sim.reset()
    poses, reward_sum = [result.pose], 0.0
    while True:
        result = sim.step(act(result.pose))
        poses.append(result.pose)
        reward_sum += result.reward
        if result.terminated or result.truncated:
            break
    steps, cause = len(poses) - 1, int(result.cause) if result.terminated else 0
    config = sim.config
    score = paper_score(steps, cause != 0, config.step_reward, config.collision_reward)
    return Episode(score, steps, cause, sim.world.name, reward_sum, path=np.stack(poses))


def rollout(
    worlds: Sequence[str],
    policy: str,
    config: CorridorConfig,
    seed: int,
    episodes: int,
    progress: bool = False,
) -> list[Episode]:
    """``episodes`` episodes of ``policy`` (one of `POLICIES`) in each world, world by world.

    The simulator of world k is seeded ``seed + k``; the random commands are drawn from one
    generator seeded ``seed``.
    """
    rng = np.random.default_rng(seed)
    driven = []
    with progress_bar(
        total=len(worlds) * episodes, desc=f"{policy} policy", unit="episode", disable=not progress
    ) as bar:
        for index, world in enumerate(worlds):  # one simulator at a time: one PyBullet client
            sim = CorridorSim(world, config)
            sim.seed(seed + index)
            act = rollout_policy(policy, sim, rng)
            try:
                for _ in range(episodes):
                    driven.append(rollout_episode(sim, act))
                    bar.update()
            finally:
                sim.close()
    return driven


def rollout_statistics(episodes: Sequence[Episode], elapsed_s: float) -> RolloutStatistics:
    """Mean and spread of the steps and returns, survivals, and the five commonest returns.

    The return is the env's own (``reward_sum``): the config's reward, the paper's by default.
    """
    lengths = np.array([e.steps for e in episodes])
    returns = np.array([e.reward_sum for e in episodes])
    return RolloutStatistics(
        float(lengths.mean()),
        float(lengths.std()),
        float(returns.mean()),
        float(returns.std()),
        sum(not e.collided for e in episodes),
        int(lengths.sum()),
        elapsed_s,
        collections.Counter(float(r) for r in returns).most_common(5),
    )
