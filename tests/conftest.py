"""Shared fixtures: small images keep the simulator tests fast, and the finished runs that many
tests only read are trained once per test session (once per xdist worker)."""

import os
import shutil
from pathlib import Path

import pytest
import torch

from qexplore.envs import CorridorConfig
from tests.helpers.envs import DATA, SMALL
from tests.helpers.runs import RESUMABLE, SHORT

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


def _files(folder: Path) -> dict[str, tuple[int, int]]:
    """Each file under ``folder``: its size and modification time, to see that none changed."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
    }


def _trained_once(tmp_path_factory, name: str, overrides: list[str], preset: str | None = None):
    """Train ``overrides`` on the paper preset into a folder ``run``; yield it and its summary,
    then check that no test changed a file of it (the tests that change it work on a copy)."""
    from qexplore.config import load_config
    from qexplore.trainers.dqn import train

    config = load_config("paper", overrides)[0]
    run = tmp_path_factory.mktemp(name) / "run"
    summary = train(config, run, *([preset] if preset else []), progress=False)
    before = _files(run)
    yield run, summary
    assert _files(run) == before, (
        f"a test changed the session's {name} run {run}: tests "
        "that change a shared run must change a copy of it"
    )


@pytest.fixture(scope="session")
def short_training(tmp_path_factory):
    """The session's training of :data:`~tests.helpers.runs.SHORT` with
    ``train(config, run, "paper")``: the run folder and the summary that ``train`` returned."""
    yield from _trained_once(tmp_path_factory, "short", SHORT, "paper")


@pytest.fixture(scope="session")
def short_run(short_training) -> Path:
    """A finished :data:`~tests.helpers.runs.SHORT` run folder named ``run``, trained once per
    session: read it, never change it (``short_run_copy`` is a copy to change)."""
    return short_training[0]


@pytest.fixture
def short_run_copy(short_run, tmp_path) -> Path:
    """A copy of ``short_run`` in the test's own ``tmp_path / "run"``, to change."""
    return Path(shutil.copytree(short_run, tmp_path / "run"))


@pytest.fixture(scope="session")
def resumable_run(tmp_path_factory) -> Path:
    """A :data:`~tests.helpers.runs.RESUMABLE` run that never stopped, trained once per
    session: the numbers every stopped and resumed run must end with. Read it, never change it.
    """
    for run, _ in _trained_once(tmp_path_factory, "uninterrupted", RESUMABLE):
        yield run
