"""Checks that config sections share: a wrong value names its key and what is allowed."""

from __future__ import annotations

from typing import Any


def expect(condition: bool, key: str, value: Any, allowed: str) -> None:
    """Refuse ``key=value`` unless ``condition`` holds; ``allowed`` says what the key takes.

    Raises:
        ValueError: ``Invalid config value key=value: allowed.``
    """
    if not condition:
        raise ValueError(f"Invalid config value {key}={value!r}: {allowed}.")


def expect_jitters(section: Any, prefix: str) -> None:
    """Refuse negative start jitters (half-widths); ``start_jitter_along`` may also be null.

    Raises:
        ValueError: Naming ``prefix.start_jitter_*`` and its value.
    """
    for name in ("start_jitter_xy", "start_jitter_yaw"):
        expect(getattr(section, name) >= 0, f"{prefix}.{name}", getattr(section, name),
               "must be >= 0")
    along = section.start_jitter_along
    expect(along is None or along >= 0, f"{prefix}.start_jitter_along", along,
           "must be >= 0 or null")
