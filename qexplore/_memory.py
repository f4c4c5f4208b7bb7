"""The process's memory, for the logs of long runs."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def resident_memory_mb() -> float:
    """The process's resident memory now (Linux ``/proc``), else its peak (``getrusage``)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux, B on macOS
        return peak / (2**20 if sys.platform == "darwin" else 2**10)
