"""The "did you mean" hint of the errors that refuse an unknown name."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(name: str, known: Iterable[str], prefix: str = "") -> str:
    """`` (did you mean 'x'?)`` for the known names closest to a mistyped one, else ``""``.

    ``prefix`` (a config section, ``collector.``) is shown before each suggestion but left out
    of the comparison, where it would make every key of the section look alike.

    Examples:
        >>> did_you_mean("tunned", ["paper", "tuned"])
        " (did you mean 'tuned'?)"
        >>> did_you_mean("xyz", ["paper", "tuned"])
        ''
    """
    close = difflib.get_close_matches(name, list(known), n=3)
    return f" (did you mean {' or '.join(repr(prefix + c) for c in close)}?)" if close else ""
