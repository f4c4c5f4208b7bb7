"""Progress bars that suit a terminal and a log file alike."""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm


def progress_bar(iterable: Any = None, **kwargs: Any) -> tqdm:
    """``tqdm(iterable, **kwargs)``, redrawn every 30 s where stderr is no terminal.

    Into a log file (nohup, SLURM) each redraw is a new line: at tqdm's 0.1 s a 15000-iteration
    run, or a 1000-step evaluation round, would write thousands. A ``mininterval`` given wins.
    """
    kwargs.setdefault("mininterval", 0.1 if sys.stderr.isatty() else 30.0)
    return tqdm(iterable, **kwargs)
