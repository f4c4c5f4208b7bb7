"""Greedy test episodes and the test rounds of a run (Fig. 6), as ``tests.json`` stores them.

A test round drives ``eval.test_episodes`` greedy episodes on each test env of
:func:`make_test_envs`; :mod:`qexplore.trainers.testers` runs rounds in this process or in a
worker, and ``qexplore validate`` and ``compare`` drive episodes with :func:`run_episodes`.
"""

from __future__ import annotations

import copy
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.envs import ExplorationType, TransformedEnv, set_exploration_type
from torchrl.modules import QValueActor

from qexplore._progress import progress_bar
from qexplore.config import TrainConfig
from qexplore.envs.rewards import paper_score
from qexplore.trainers.envs import CorridorPipeline, make_env
from qexplore.transforms import DepthNoise


@dataclass
class Episode:
    """One greedy test episode.

    Attributes:
        score: Return under the paper's reward (+1 per step, -50 on collision): the test
            score of Fig. 6, whatever reward the policy was trained with.
        steps: Steps taken.
        cause: Termination cause (0 = none: the step cap was reached).
        path: Poses (steps + 1, 3) from the start.
        world: Name of the world driven (procedural training tests on several).
        reward_sum: Return under the env's own reward (equal to ``score`` for the paper's).
    """

    score: float
    steps: int
    cause: int
    path: np.ndarray
    world: str = ""
    reward_sum: float = 0.0


def run_episodes(actor: QValueActor, env: TransformedEnv, episodes: int, max_steps: int,
                 noise_seed: int | None = None, progress: bool = False) -> list[Episode]:
    """Greedy episodes (no exploration) of at most ``max_steps`` steps.

    Only poses and rewards are kept: a 1000-step rollout with its feature maps would hold
    about 150 MB.

    Args:
        actor: The policy.
        env: The env, driven on from its state.
        episodes: How many.
        max_steps: Step cap of each.
        noise_seed: Reseed the env's ``DepthNoise`` with ``noise_seed + k`` before episode
            ``k``, so that its noise does not depend on how long the episodes before it
            lasted (``qexplore validate``: every checkpoint meets the same noise).
        progress: Show a progress bar of the steps (on stderr): a 1000-step episode takes
            ten seconds or more.
    """
    noises = [t for t in env.transform if isinstance(t, DepthNoise)]
    results = []
    bar = progress_bar(total=episodes * max_steps, desc="episodes", unit="step",
                       disable=not progress, leave=False)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad(), bar:
        for k in range(episodes):
            bar.set_postfix(episode=f"{k + 1}/{episodes}", refresh=False)
            if noise_seed is not None:
                for noise in noises:  # before the reset: its noisy-or-clean draw too
                    noise.set_seed(noise_seed + k)
            td = env.reset()
            world = env.base_env.world.name
            poses, reward_sum, cause, steps = [td["pose"]], 0.0, 0, 0
            while steps < max_steps:
                out = env.step(actor(td))["next"]
                steps += 1
                poses.append(out["pose"])
                reward_sum += float(out["reward"])
                cause = int(out["termination_cause"])
                bar.update()
                if out["done"].item():
                    break
                td = out
            bar.update(max_steps - steps)  # the steps an earlier end leaves out
            config = env.base_env.config
            score = paper_score(steps, cause != 0, config.step_reward, config.collision_reward)
            results.append(Episode(score, steps, cause, torch.stack(poses).numpy(), world,
                                   reward_sum))
    return results


def make_test_env(config: TrainConfig, noisy: bool = False) -> CorridorPipeline:
    """The env of a run's test rounds, seeded ``config.test_seed`` (``seed + 1`` with one env).

    It is the training env with the ``eval`` section's start jitter and step cap; ``noisy``
    adds ``DepthNoise`` to every episode (``eval.noisy_too``).
    """
    e = config.eval
    return make_env(config.env, config.test_seed, max_episode_steps=e.test_max_steps,
                    model=config.model, test_networks=e.test_episodes, noisy=noisy,
                    start_jitter_xy=e.start_jitter_xy, start_jitter_yaw=e.start_jitter_yaw,
                    start_jitter_along=e.start_jitter_along)


#: The name of the noisy test env of ``eval.noisy_too`` (resume points save envs by name).
NOISY_TEST_ENV = "test_noisy"


def make_test_envs(config: TrainConfig) -> dict[str, CorridorPipeline]:
    """The envs of a run's test rounds by name.

    ``test``, and :data:`NOISY_TEST_ENV` with ``eval.noisy_too``: the names under which resume
    points save their simulators.
    """
    envs = {"test": make_test_env(config)}
    if config.eval.noisy_too:
        # Building an env draws from torch's global generator (the CNN's layers are
        # initialised before its weights are loaded): fork it, so that the Q-network and
        # exploration draw what they would without eval.noisy_too and only the tests change.
        with torch.random.fork_rng(devices=[]):
            envs[NOISY_TEST_ENV] = make_test_env(config, noisy=True)
    return envs


def sample_test_states(env: TransformedEnv, count: int, seed: int, key: str = "features"
                       ) -> torch.Tensor:
    """A fixed set of observations from a seeded random drive (the Fig. 5 test set)."""
    generator = torch.Generator().manual_seed(seed)
    states: list[torch.Tensor] = []
    td = env.reset()
    while len(states) < count:
        states.append(td[key])
        action = torch.randint(3, (), generator=generator)
        td = env.step(td.set("action", action))["next"]
        if td["done"].item():
            td = env.reset()
    return torch.stack(states)


def run_test_round(actor: QValueActor, test_envs: dict[str, TransformedEnv],
                   config: TrainConfig, iteration: int, noise_seed: int | None = None,
                   progress: bool = False) -> dict[str, Any]:
    """The greedy test episodes of one test (Fig. 6), as stored in ``tests.json``.

    Each env of :func:`make_test_envs` drives ``eval.test_episodes`` episodes, the clean ones
    first; an episode's ``noisy`` says which env drove it. ``noise_seed`` and ``progress``
    (a bar of the steps): see :func:`run_episodes`.
    """
    if config.device != "cpu":  # the test env and its CNN run on the CPU, like evaluate
        actor = copy.deepcopy(actor).cpu()
    driven = []
    for name, env in test_envs.items():
        episodes = run_episodes(actor, env, config.eval.test_episodes, config.eval.test_max_steps,
                                noise_seed, progress)
        driven += [(name == NOISY_TEST_ENV, e) for e in episodes]
    return {"iteration": iteration, "episodes": [
        {"score": e.score, "steps": e.steps, "cause": e.cause, "world": e.world,
         "reward_sum": round(e.reward_sum, 3), "noisy": noisy, "path": e.path.round(3).tolist()}
        for noisy, e in driven]}


def resident_memory_mb() -> float:
    """The process's resident memory now (Linux ``/proc``), else its peak (``getrusage``)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux, B on macOS
        return peak / (2**20 if sys.platform == "darwin" else 2**10)
