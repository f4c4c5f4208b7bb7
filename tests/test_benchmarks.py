"""The prepared GPU check runs to completion on a machine without a GPU (so it cannot rot)."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_gpu_check_runs_with_device_cpu(tmp_path):
    # As tox, nox and IDEs run the suite: this interpreter, its folder not on PATH, where a
    # `python` without qexplore comes first.
    (tmp_path / "python").write_text("#!/bin/sh\necho 'not the interpreter' >&2; exit 1\n")
    (tmp_path / "python").chmod(0o755)
    env = {**os.environ, "PATH": f"{tmp_path}:/usr/bin:/bin", "PYTHON": sys.executable}
    result = subprocess.run(
        ["bash", str(ROOT / "benchmarks" / "gpu_check.sh"), "cpu", "40", "20"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "the first 20 steps of a lap" in result.stdout
    assert "| tiny |" in result.stdout and "| egl |" in result.stdout
    rate = next(line for line in result.stdout.splitlines() if line.startswith("| cpu |"))
    assert float(rate.split("|")[2]) > 0
