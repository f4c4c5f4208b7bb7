"""Corridor worlds, the PyBullet simulation core and its TorchRL and Gymnasium adapters."""

from qexplore.envs.config import INVALID_DEPTH, CorridorConfig
from qexplore.envs.core import ACTIONS, CorridorSim, StepResult, TerminationCause
from qexplore.envs.gym_env import CorridorGymEnv
from qexplore.envs.maps import GridMap, load_map, parse_map
from qexplore.envs.registration import GYM_IDS, register_envs
from qexplore.envs.torchrl_env import CorridorEnv
from qexplore.envs.worlds import (
    BUILTIN_WORLDS,
    Box,
    World,
    procedural_world,
    resolve_world,
)

register_envs()

__all__ = [
    "ACTIONS",
    "BUILTIN_WORLDS",
    "GYM_IDS",
    "INVALID_DEPTH",
    "Box",
    "CorridorConfig",
    "CorridorEnv",
    "CorridorGymEnv",
    "CorridorSim",
    "GridMap",
    "StepResult",
    "TerminationCause",
    "World",
    "load_map",
    "parse_map",
    "procedural_world",
    "register_envs",
    "resolve_world",
]
