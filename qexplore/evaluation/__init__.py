"""Evaluation: greedy episodes of a policy, the record of an episode, a run's evaluation rounds.

Below every trainer, as Stable-Baselines3 keeps ``common/evaluation.py``: training's
evaluation rounds, ``qexplore evaluate``, ``compare``, ``validate``, ``play`` and the zoo
drive learned policies with [`run_episodes()`][qexplore.evaluation.run_episodes], and
``qexplore rollout`` drives the scripted ones with
[`rollout()`][qexplore.evaluation.rollout.rollout]; each keeps its episodes as
[`Episode`][qexplore.evaluation.Episode] records.

The record and the scripted baselines load without torch; the names that need it
(``run_episodes`` and the evaluation rounds) import it on first use.
"""

from typing import TYPE_CHECKING, Any

from qexplore.evaluation.episode import Episode

#: The names imported with torch on first use, by module.
_WITH_TORCH = {
    "drive_episodes": "qexplore.evaluation.episodes",
    "run_episodes": "qexplore.evaluation.episodes",
    "NOISY_EVAL_ENV": "qexplore.evaluation.rounds",
    "make_eval_env": "qexplore.evaluation.rounds",
    "make_eval_envs": "qexplore.evaluation.rounds",
    "run_eval_round": "qexplore.evaluation.rounds",
    "sample_eval_states": "qexplore.evaluation.rounds",
}

__all__ = [
    "NOISY_EVAL_ENV",
    "Episode",
    "drive_episodes",
    "make_eval_env",
    "make_eval_envs",
    "run_episodes",
    "run_eval_round",
    "sample_eval_states",
]

if TYPE_CHECKING:
    from qexplore.evaluation.episodes import drive_episodes, run_episodes
    from qexplore.evaluation.rounds import (
        NOISY_EVAL_ENV,
        make_eval_env,
        make_eval_envs,
        run_eval_round,
        sample_eval_states,
    )
else:  # hidden from type checkers, which would otherwise accept any name from this module

    def __getattr__(name: str) -> Any:
        if name in _WITH_TORCH:
            import importlib

            value = getattr(importlib.import_module(_WITH_TORCH[name]), name)
            globals()[name] = value  # imported once
            return value
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted({*globals(), *_WITH_TORCH})
