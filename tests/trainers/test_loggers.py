"""Optional logging backends: refused clearly when missing, written when installed."""

import importlib.util

import pytest

from qexplore.config import LoggerSection, load_config
from qexplore.config.host import check_backend
from qexplore.trainers.dqn import train
from qexplore.trainers.loggers import RunLogger
from tests.helpers.runs import SHORT


@pytest.mark.parametrize("backend", ["tensorboard", "wandb"])
def test_missing_backend_is_refused_before_any_work(backend, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == backend else real(name, *a)
    )
    config, _ = load_config("paper", [*SHORT, f"logger.backend={backend}"])
    with pytest.raises(ValueError, match=f"pip install {backend}"):
        train(config, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_csv_backend_needs_nothing():
    check_backend(LoggerSection(backend="csv"))


def test_tensorboard_backend_writes_events(tmp_path):
    pytest.importorskip("tensorboard", reason="pip install tensorboard to test this backend")
    logger = RunLogger(tmp_path / "run", LoggerSection(backend="tensorboard"))
    logger.log_scalar("loss", 1.5, step=3)
    assert (tmp_path / "run" / "scalars" / "loss.csv").read_text() == "3,1.5\n"
    assert list((tmp_path / "run" / "tensorboard").rglob("events.out.tfevents.*"))


def test_wandb_backend_writes_an_offline_run(tmp_path, monkeypatch):
    pytest.importorskip("wandb", reason="pip install wandb to test this backend")
    monkeypatch.setenv("WANDB_SILENT", "true")
    logger = RunLogger(tmp_path / "run", LoggerSection(backend="wandb"))
    logger.log_scalar("loss", 1.5, step=3)
    logger.loggers[1].experiment.finish()
    assert list((tmp_path / "run" / "wandb").glob("offline-run-*"))
