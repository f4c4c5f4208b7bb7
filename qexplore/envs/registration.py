"""Gymnasium ids of qexplore, registered with string entry points when qexplore is imported."""

from __future__ import annotations

import gymnasium as gym

ENTRY_POINT = "qexplore.envs.gym_env:CorridorGymEnv"
MAX_EPISODE_STEPS = 1000

#: id -> default keyword arguments.
GYM_IDS = {
    "qexplore/StraightCorridor-v0": {"world": "straight"},
    "qexplore/CircularCorridor-v0": {"world": "circular"},
    "qexplore/Corridor-v0": {},
}


def register_envs() -> None:
    """Register the ids (idempotent: ids already registered are left alone)."""
    for env_id, kwargs in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=ENTRY_POINT, kwargs=kwargs,
                         max_episode_steps=MAX_EPISODE_STEPS)
