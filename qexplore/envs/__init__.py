"""Corridor worlds, the PyBullet simulation core and its TorchRL and Gymnasium adapters.

The TorchRL adapter, [`CorridorEnv`][qexplore.envs.CorridorEnv], is imported on first use: the
simulator, the Gymnasium env and the command line's ``--help`` then start without loading torch and
TorchRL (several seconds, with tensordict).
"""

from typing import TYPE_CHECKING, Any

from qexplore.envs.config import INVALID_DEPTH, CorridorConfig
from qexplore.envs.core import ACTIONS, CorridorSim, StepResult, TerminationCause
from qexplore.envs.geometry import Box, World
from qexplore.envs.gym_env import CorridorGymEnv
from qexplore.envs.maps import GridMap, load_map, parse_map
from qexplore.envs.procedural import (
    HELDOUT_SEED_START,
    VALIDATION_SEED_START,
    ProceduralCorridors,
    heldout_worlds,
    procedural_world,
)
from qexplore.envs.registration import GYM_IDS, register_envs
from qexplore.envs.worlds import BUILTIN_WORLDS, resolve_world

register_envs()

__all__ = [
    "ACTIONS",
    "BUILTIN_WORLDS",
    "GYM_IDS",
    "HELDOUT_SEED_START",
    "INVALID_DEPTH",
    "Box",
    "CorridorConfig",
    "CorridorEnv",
    "CorridorGymEnv",
    "CorridorSim",
    "GridMap",
    "ProceduralCorridors",
    "StepResult",
    "TerminationCause",
    "VALIDATION_SEED_START",
    "World",
    "heldout_worlds",
    "load_map",
    "parse_map",
    "procedural_world",
    "register_envs",
    "resolve_world",
]

if TYPE_CHECKING:
    from qexplore.envs.torchrl_env import CorridorEnv
else:  # hidden from type checkers, which would otherwise accept any name from this module

    def __getattr__(name: str) -> Any:
        if name == "CorridorEnv":
            from qexplore.envs.torchrl_env import CorridorEnv

            globals()["CorridorEnv"] = CorridorEnv  # imported once
            return CorridorEnv
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted({*globals(), "CorridorEnv"})
