"""Versioned torch files: every file qexplore writes names its format and version.

Loading checks both before anything else is read, so a truncated, foreign or newer file is one
clear ``ValueError`` instead of a ``KeyError`` deep inside the caller.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from qexplore._atomic import atomic_path


def save_versioned(path: str | Path, format_name: str, version: int, body: dict[str, Any]) -> Path:
    """Write ``body`` with its format name and version, atomically (temp file + rename)."""
    with atomic_path(path) as partial:
        torch.save({"format": format_name, "version": version, **body}, partial)
    return Path(path)


def load_versioned(
    path: str | Path, format_name: str, version: int, what: str, fix: str = ""
) -> dict[str, Any]:
    """Read a file written by :func:`save_versioned` (tensors only, on CPU).

    Args:
        path: The file.
        format_name: The format it must have.
        version: The version this qexplore reads.
        what: What the file is, for messages (e.g. ``"Q-network checkpoint"``).
        fix: A sentence appended to the errors, telling how to get a good file.

    Raises:
        ValueError: If the file cannot be read, has another format or another version.
    """
    suffix = f" {fix}" if fix else ""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises many types for truncated or foreign files
        # Only the error's type: torch's own text advises weights_only=False, an unsafe load.
        raise ValueError(
            f"Cannot read the {what} {path}: it is truncated, corrupt or not a "
            f"torch file ({type(err).__name__}).{suffix}"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != format_name:
        raise ValueError(f"{path} is not a qexplore {what} (no '{format_name}' header).{suffix}")
    if payload.get("version") != version:
        raise ValueError(
            f"{path} has {what} format version {payload.get('version')!r}; this "
            f"qexplore reads version {version}.{suffix}"
        )
    return payload
