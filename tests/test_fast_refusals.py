"""Refusals of what this host lacks, or of an output through a broken link, come before torch."""

import importlib.util
import json
import subprocess
import sys

import pytest

from qexplore.config.host import NVIDIA_DRIVER

SCRIPT = """
import json, sys
from qexplore.cli import main
status = main(sys.argv[1:])
print(json.dumps([status, "torch" in sys.modules]))
"""


def _refused(tmp_path, *argv):
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, *argv],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    status, torch_loaded = json.loads(done.stdout.strip().splitlines()[-1])
    return status, torch_loaded, done.stderr


@pytest.fixture
def dangling(tmp_path):
    (tmp_path / "link").symlink_to(tmp_path / "nowhere")
    return "link"


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--out", "link", "collector.iterations=1"],
        ["reproduce", "--out", "link", "--worlds", "straight"],
        ["compare", "--runs", "zoo:procedural", "--worlds", "circular", "--out", "link"],
        ["play", "zoo:procedural", "--out", "link/a.gif"],
    ],
)
def test_an_output_through_a_link_to_nothing_names_the_link(tmp_path, dangling, argv):
    status, torch_loaded, err = _refused(tmp_path, *argv)
    assert status == 2 and not torch_loaded
    assert f"link is a symbolic link to {tmp_path / 'nowhere'}, which does not exist" in err
    assert not (tmp_path / "nowhere").exists()


@pytest.mark.skipif(NVIDIA_DRIVER.exists(), reason="an NVIDIA driver: torch's check answers")
def test_cuda_without_a_driver_is_refused_before_torch(tmp_path):
    status, torch_loaded, err = _refused(tmp_path, "train", "device=cuda", "--out", "run")
    assert status == 2 and not torch_loaded
    assert "device=cuda but this machine has no NVIDIA driver" in err
    assert not (tmp_path / "run").exists()


def test_a_missing_logger_package_is_refused_before_torch(tmp_path):
    if importlib.util.find_spec("wandb") is not None:
        pytest.skip("wandb is installed here")
    status, torch_loaded, err = _refused(tmp_path, "train", "logger.backend=wandb", "--out", "run")
    assert status == 2 and not torch_loaded
    assert "logger.backend='wandb' needs the wandb package: pip install wandb" in err


def test_an_export_frame_below_the_cnns_input_is_refused_before_torch(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "qexplore",
            "export",
            "zoo:procedural",
            "--onnx",
            "p.onnx",
            "--frame",
            "10x10",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == 2
    assert "frame 10x10 is smaller than the CNN's 160x120 input" in done.stderr
    assert not (tmp_path / "p.onnx").exists()
