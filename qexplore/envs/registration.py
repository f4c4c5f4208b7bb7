"""Gymnasium ids of qexplore, registered with string entry points when qexplore is imported.

| id | world |
| --- | --- |
| ``qexplore/StraightCorridor-v0`` | ``straight`` (the paper's Fig. 3a) |
| ``qexplore/CircularCorridor-v0`` | ``circular`` (Fig. 3b) |
| ``qexplore/Corridor-v0`` | any: pass ``world=`` (default ``straight``) |

Each id makes a [`CorridorGymEnv`][qexplore.envs.CorridorGymEnv], truncated by Gymnasium's
``TimeLimit`` after 1000 steps; keyword arguments of ``gymnasium.make`` go to the env
(``world``, ``render_mode``, ``config`` and [`CorridorConfig`][qexplore.envs.CorridorConfig]
fields). Without ``import qexplore``, the module-prefixed id imports it first:
``gymnasium.make("qexplore:qexplore/Corridor-v0")``.
"""

from __future__ import annotations

import gymnasium as gym

#: The class every id makes, as a string entry point (nothing is imported to register).
ENTRY_POINT = "qexplore.envs.gym_env:CorridorGymEnv"
#: The ``max_episode_steps`` of every id (Gymnasium's ``TimeLimit``).
MAX_EPISODE_STEPS = 1000

#: The registered ids and the keyword arguments each passes to
#: [`CorridorGymEnv`][qexplore.envs.CorridorGymEnv].
GYM_IDS = {
    "qexplore/StraightCorridor-v0": {"world": "straight"},
    "qexplore/CircularCorridor-v0": {"world": "circular"},
    "qexplore/Corridor-v0": {},
}


def register_envs() -> None:
    """Register the ids (idempotent: ids already registered are left alone)."""
    for env_id, kwargs in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                env_id, entry_point=ENTRY_POINT, kwargs=kwargs, max_episode_steps=MAX_EPISODE_STEPS
            )
