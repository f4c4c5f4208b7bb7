"""Distributed collection on Ray through TorchRL's RayCollector (a local Ray, 2 actors)."""

import importlib.util
import json

import pytest

from qexplore.config import load_config
from qexplore.trainers import collectors, dqn

RAY_RUN = [
    "collector.backend=ray",
    "collector.num_workers=2",
    "collector.iterations=40",
    "buffer.size=60",
    "buffer.batch_size=8",
    "eval.checkpoint_interval=20",
    "eval.interval=40",
    "eval.episodes=1",
    "eval.max_steps=10",
    "eval.qvalue_states=4",
    "ray.weight_update_interval=5",
    "ray.memory_per_worker_mb=500",
    "optim.optimizer=adam",
    "optim.lr=1e-4",
]


@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None,
    reason="Ray is not installed (pip install 'qexplore[ray]')",
)
def test_two_ray_actors_collect_for_training(tmp_path):
    config = load_config("paper", RAY_RUN)[0]
    summary = dqn.train(config, tmp_path / "run", progress=False)
    assert summary["iterations"] == 40
    losses = (tmp_path / "run" / "scalars" / "loss.csv").read_text().splitlines()
    # Two actors give 2 frames per iteration: the batch of 8 is ready after 4 iterations.
    assert len(losses) == 40 - 3
    assert json.loads((tmp_path / "run" / "tests.json").read_text())[0]["iteration"] == 40
    with pytest.raises(ValueError, match="collector.backend=ray.*cannot be restored exactly"):
        dqn.train(
            load_config("paper", RAY_RUN + ["collector.iterations=80"])[0],
            tmp_path / "run",
            progress=False,
            resume=True,
        )


def test_ray_backend_without_ray_is_refused_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr(collectors.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ValueError, match=r"needs Ray.*pip install 'qexplore\[ray\]'"):
        dqn.train(load_config("paper", RAY_RUN)[0], tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()
