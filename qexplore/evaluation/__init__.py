"""Evaluation: greedy episodes of a policy, the record of an episode, a run's evaluation rounds.

Below every trainer, as Stable-Baselines3 keeps ``common/evaluation.py``: training's
evaluation rounds, ``qexplore evaluate``, ``compare``, ``validate``, ``play`` and the zoo
drive policies with [`run_episodes()`][qexplore.evaluation.run_episodes].
"""

from qexplore.evaluation.episodes import Episode, run_episodes
from qexplore.evaluation.rounds import (
    NOISY_TEST_ENV,
    make_test_env,
    make_test_envs,
    run_test_round,
    sample_test_states,
)

__all__ = [
    "NOISY_TEST_ENV",
    "Episode",
    "make_test_env",
    "make_test_envs",
    "run_episodes",
    "run_test_round",
    "sample_test_states",
]
