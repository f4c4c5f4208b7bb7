"""The prepared GPU check runs to completion on a machine without a GPU (so it cannot rot)."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_gpu_check_runs_with_device_cpu():
    result = subprocess.run(["bash", str(ROOT / "benchmarks" / "gpu_check.sh"), "cpu", "40", "20"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "the first 20 steps of a lap" in result.stdout
    assert "| tiny |" in result.stdout and "| egl |" in result.stdout
    rate = next(line for line in result.stdout.splitlines() if line.startswith("| cpu |"))
    assert float(rate.split("|")[2]) > 0
