"""Import PyBullet without the build-time banner its C module prints on stderr.

``pybullet build time: ...`` would open every command's error stream and every worker's log.
The import runs with file descriptor 2 pointed at ``/dev/null`` (C's stderr is unbuffered, so
nothing is left to come out later); an import error is still raised as usual. Where stderr has
no file descriptor (a notebook, a captured test) the import is left as it is.
"""

from __future__ import annotations

import os
import sys


def import_pybullet() -> None:
    """Import ``pybullet`` once, quietly; later imports get the loaded module."""
    if "pybullet" in sys.modules:
        return
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr to keep clean
        import pybullet  # noqa: F401

        return
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            import pybullet  # noqa: F401
    finally:
        os.dup2(saved, fd)
        os.close(saved)
