"""Shared fixtures: small images keep the simulator tests fast."""

import os
from pathlib import Path

import pytest
import torch

from qexplore.envs import CorridorConfig

DATA = Path(__file__).parent / "data"
SMALL = {"width": 80, "height": 60}

if os.environ.get("PYTEST_XDIST_WORKER"):
    # One torch thread per test worker (and its subprocesses, which inherit the variable):
    # the workers already fill the cores, and torch's default of one thread per core in each
    # would oversubscribe them.
    os.environ["OMP_NUM_THREADS"] = "1"
    torch.set_num_threads(1)


@pytest.fixture
def small_config() -> CorridorConfig:
    return CorridorConfig(**SMALL)


@pytest.fixture
def map_path() -> Path:
    return DATA / "square_loop.map"
