"""The evaluation rounds of a run (Fig. 6), as ``tests.json`` stores them, and its test states.

An evaluation round drives ``eval.episodes`` greedy episodes on each env of
:func:`make_eval_envs`; :mod:`qexplore.trainers.testers` runs rounds during training, in the
training process or in a worker, and ``qexplore validate`` drives them on saved checkpoints.
The fixed states of Fig. 5 are :func:`sample_eval_states`.
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from torchrl.envs import TransformedEnv
from torchrl.modules import QValueActor

from qexplore.config import TrainConfig
from qexplore.evaluation.episodes import run_episodes
from qexplore.pipeline import CorridorPipeline, make_env


def make_eval_env(config: TrainConfig, noisy: bool = False) -> CorridorPipeline:
    """The env of a run's evaluation rounds, seeded ``config.test_seed`` (``seed + 1``: one env).

    It is the training env with the ``eval`` section's start jitter and step cap; ``noisy``
    adds ``DepthNoise`` to every episode (``eval.noisy_too``).
    """
    e = config.eval
    return make_env(
        config.env,
        config.test_seed,
        max_episode_steps=e.max_steps,
        model=config.model,
        test_networks=e.episodes,
        noisy=noisy,
        start_jitter_xy=e.start_jitter_xy,
        start_jitter_yaw=e.start_jitter_yaw,
        start_jitter_along=e.start_jitter_along,
    )


#: The name of the noisy test env of ``eval.noisy_too`` (resume points save envs by name).
NOISY_EVAL_ENV = "test_noisy"


def make_eval_envs(config: TrainConfig) -> dict[str, CorridorPipeline]:
    """The envs of a run's evaluation rounds by name.

    ``test``, and :data:`NOISY_EVAL_ENV` with ``eval.noisy_too``: the names under which resume
    points save their simulators.
    """
    envs = {"test": make_eval_env(config)}
    if config.eval.noisy_too:
        # Building an env draws from torch's global generator (the CNN's layers are
        # initialised before its weights are loaded): fork it, so that the Q-network and
        # exploration draw what they would without eval.noisy_too and only the tests change.
        with torch.random.fork_rng(devices=[]):
            envs[NOISY_EVAL_ENV] = make_eval_env(config, noisy=True)
    return envs


def sample_eval_states(
    env: TransformedEnv, count: int, seed: int, key: str = "features"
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


def run_eval_round(
    actor: QValueActor,
    test_envs: dict[str, TransformedEnv],
    config: TrainConfig,
    iteration: int,
    noise_seed: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """The greedy test episodes of one test (Fig. 6), as stored in ``tests.json``.

    Each env of :func:`make_eval_envs` drives ``eval.episodes`` episodes, the clean ones
    first; an episode's ``noisy`` says which env drove it. ``noise_seed`` and ``progress``
    (a bar of the steps): see :func:`drive_episodes`.
    """
    if config.device != "cpu":  # the test env and its CNN run on the CPU, like evaluate
        actor = copy.deepcopy(actor).cpu()
    driven = []
    for name, env in test_envs.items():
        driven += run_episodes(
            actor,
            env,
            config.eval.episodes,
            config.eval.max_steps,
            noise_seed=noise_seed,
            progress=progress,
            noisy=name == NOISY_EVAL_ENV,
        )
    return {"iteration": iteration, "episodes": [e.to_json() for e in driven]}
