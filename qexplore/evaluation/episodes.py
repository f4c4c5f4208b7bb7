"""Greedy episodes of a policy in an env: the loop every evaluation drives, and its record."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import ExplorationType, TransformedEnv, set_exploration_type
from torchrl.modules import QValueActor

from qexplore._progress import progress_bar
from qexplore.envs.rewards import paper_score
from qexplore.evaluation.episode import Episode
from qexplore.transforms import DepthNoise


def run_episodes(
    actor: QValueActor, env: TransformedEnv, episodes: int, max_steps: int, **options: Any
) -> list[Episode]:
    """The episodes of `drive_episodes()` (its ``options`` too), in the order driven."""
    return list(drive_episodes(actor, env, episodes, max_steps, **options))


def drive_episodes(
    actor: QValueActor,
    env: TransformedEnv,
    episodes: int,
    max_steps: int,
    noise_seed: int | None = None,
    progress: bool = False,
    noisy: bool = False,
    watch: Callable[[TensorDictBase], None] | None = None,
    desc: str = "episodes",
    leave: bool = False,
) -> Iterator[Episode]:
    """Greedy episodes (no exploration) of at most ``max_steps`` steps, one at a time.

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
        noisy: What the episodes record as their depth (``Episode.noisy``).
        watch: Called with each observation and the policy's output on it (``action``,
            ``action_value``), before the env steps (``qexplore play`` draws its video frames
            from them).
        desc: The progress bar's description.
        leave: Leave the finished bar on the terminal (a command's own bar), rather than
            clear it (a bar under training's).

    Yields:
        Each episode as soon as it ends, so that a caller stopped (Ctrl-C) keeps those driven;
        `run_episodes()` gives them as a list.
    """
    noises = [t for t in env.transform if isinstance(t, DepthNoise)]
    bar = progress_bar(
        total=episodes * max_steps, desc=desc, unit="step", disable=not progress, leave=leave
    )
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
                td = actor(td)
                if watch is not None:
                    watch(td)
                out = env.step(td)["next"]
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
            yield Episode(score, steps, cause, world, reward_sum, noisy, torch.stack(poses).numpy())
