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
