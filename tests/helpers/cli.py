"""The command line run in a fresh interpreter, to see what it imported before answering."""

import subprocess
import sys


def main_in_a_fresh_process(command: list[str], cwd=None) -> str:
    """Run ``qexplore.cli.main(command)`` in a new interpreter.

    Args:
        command: The command line's arguments, without ``qexplore``.
        cwd: The folder it runs in (``None``: this process's).

    Returns:
        Its exit status and whether torch was imported on the first line (``"2 False"`` for
        a refusal before torch loaded), then what it wrote to stderr.
    """
    code = (
        "import contextlib, io, sys, qexplore.cli\n"
        "err = io.StringIO()\n"
        "with contextlib.redirect_stderr(err):\n"
        f"    status = qexplore.cli.main({command!r})\n"
        "print(status, 'torch' in sys.modules)\n"
        "print(err.getvalue())"
    )
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
        cwd=cwd,
    ).stdout
