"""The map a run keeps: a copy of its ``.map`` world in the run folder, with the copy's SHA-256.

The run then trains, resumes, evaluates and plays on the map it started with, whatever later
happens to the original file, and its folder can move to another machine.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from qexplore._atomic import atomic_path


def keep_map_copy(world: str, run_dir: str | Path, data: bytes | None = None) -> str:
    """Copy a new run's map world into its run folder; the world to train on from now.

    Other worlds than ``.map`` files are returned unchanged.

    Args:
        world: The run's ``env.world``.
        run_dir: The run folder.
        data: The map's bytes, read before the folder was made (default: read them now), for
            a map inside the folder that ``--overwrite`` set aside.

    Returns:
        The copy's absolute path, or ``world`` itself.
    """
    source = Path(world)
    if source.suffix != ".map":
        return world
    copy = Path(run_dir).resolve() / source.name
    data = source.read_bytes() if data is None else data
    with atomic_path(copy) as partial:
        partial.write_bytes(data)
    with atomic_path(_digest_path(copy)) as partial:
        partial.write_text(hashlib.sha256(data).hexdigest() + "\n")
    return str(copy)


def own_map_copy(run_dir: str | Path, world: str) -> str:
    """``world``, or the run folder's copy of it (:func:`keep_map_copy`) where it has one.

    Raises:
        ValueError: If the copy is not the map the run started with (its SHA-256, written
            beside it, differs or is missing): it was edited or damaged in the folder.
    """
    copy = Path(run_dir) / Path(world).name
    if not (world.endswith(".map") and copy.is_file()):
        return world
    digest = _digest_path(copy)
    if not digest.is_file():
        raise ValueError(
            f"{copy} has no {digest.name} beside it, so it cannot be told from an edited copy "
            "of the map this run trained on. Put that file back (the run folder's copy is "
            f"written with it), or start a new run on the map: qexplore train --world {copy} "
            "logger.name=<a new name>."
        )
    if digest.read_text().strip() != hashlib.sha256(copy.read_bytes()).hexdigest():
        raise ValueError(
            f"{copy} is not the map this run trained on: it changed after the run started "
            f"(its SHA-256 differs from {digest.name}). The run trains, resumes and is "
            "evaluated on its own map, so put the original bytes back in that file; to "
            f"train on the changed map, start a new run on it: qexplore train --world {copy} "
            "logger.name=<a new name>."
        )
    return str(copy.resolve())


def _digest_path(copy: Path) -> Path:
    """Where :func:`keep_map_copy` writes the SHA-256 of a run folder's map copy."""
    return copy.with_name(copy.name + ".sha256")


def moved_map_copy(run_dir: str | Path, saved: Any, world: Any) -> bool:
    """Whether ``world`` is the run folder's own copy of the map it saved as ``saved``.

    The same map, read from where the folder lies now
    (:func:`~qexplore.config.load_run_config`).
    """
    return (
        isinstance(saved, str)
        and isinstance(world, str)
        and saved != world
        and Path(saved).name == Path(world).name
        and own_map_copy(run_dir, world) == world
    )


def same_map(a: str, b: str) -> bool:
    """Whether two ``env.world`` values are map files with the same bytes (a map, its copy)."""
    paths = Path(a), Path(b)
    return (
        all(p.suffix == ".map" and p.is_file() for p in paths)
        and paths[0].read_bytes() == paths[1].read_bytes()
    )
