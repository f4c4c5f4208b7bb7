"""Shared fixtures: small images keep the simulator tests fast."""

from pathlib import Path

import pytest

from qexplore.envs import CorridorConfig

DATA = Path(__file__).parent / "data"
SMALL = {"width": 80, "height": 60}


@pytest.fixture
def small_config() -> CorridorConfig:
    return CorridorConfig(**SMALL)


@pytest.fixture
def map_path() -> Path:
    return DATA / "square_loop.map"
