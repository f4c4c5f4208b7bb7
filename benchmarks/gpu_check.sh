#!/usr/bin/env bash
# The prepared GPU check: render frames/s (TinyRenderer vs EGL, 160x120 and 640x480) and
# training iterations/s (CPU vs CUDA), within 5 minutes on a machine with an NVIDIA GPU.
#   bash benchmarks/gpu_check.sh            # CPU and CUDA rows (CUDA says why if absent)
#   bash benchmarks/gpu_check.sh cpu        # CPU rows only: runs anywhere
#   bash benchmarks/gpu_check.sh cpu 40 20  # and 40 training iterations, 20 rendered steps
#                                           # per row (the tests: the same code, shorter)
#   PYTHON=venv/bin/python bash benchmarks/gpu_check.sh   # an interpreter not on PATH
set -euo pipefail
cd "$(dirname "$0")"
python=${PYTHON:-python}
if ! "$python" -c "import qexplore" 2>/dev/null; then
    echo "qexplore is not installed for $python: run 'pip install -e .' in the repository" \
         "first, or name the interpreter that has it with PYTHON=..." >&2
    exit 1
fi
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total --format=csv
exec timeout 300 "$python" gpu_check.py --device "${1:-auto}" ${2:+--iterations "$2"} ${3:+--frames "$3"}
