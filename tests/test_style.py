"""The tree is as ruff formats and lints it: CI runs this with the rest of the suite."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREE = ["qexplore", "tests", "benchmarks", "docs"]


def _ruff(*args):
    if (
        shutil.which("ruff") is None
        and subprocess.run(
            [sys.executable, "-m", "ruff", "--version"], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("ruff is not installed (pip install -e '.[test]')")
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, *TREE],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_tree_is_formatted_by_ruff_format():
    done = _ruff("format", "--check")
    assert done.returncode == 0, f"run `ruff format {' '.join(TREE)}`:\n{done.stdout}"


def test_the_tree_passes_ruff_check():
    done = _ruff("check")
    assert done.returncode == 0, done.stdout[-4000:]
