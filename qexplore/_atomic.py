"""Safe file input and output.

Crash-safe writes (a temporary name beside the target, then a rename), and the checks and reads
that name a bad output path or a damaged file instead of raising deep inside a caller.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write; it replaces ``path`` only if the block succeeds.

    A kill at any moment leaves either the previous file or the new one, never half a file.
    The temporary name keeps the suffix, so writers that pick a format from it still work.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = partial_path(path)
    try:
        yield partial
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)


def partial_path(path: Path) -> Path:
    """The temporary name :func:`atomic_path` writes ``path`` under (``a.partial.txt``)."""
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def check_writable(path: str | Path) -> Path:
    """Refuse, before any work, an output file that :func:`atomic_path` could not write.

    Creates nothing: a folder that does not exist yet is judged by its nearest existing one.

    Raises:
        ValueError: If ``path`` is a folder, or cannot be written (a file where a folder is
            needed, no permission), naming ``path`` itself rather than the temporary name.
    """
    path = Path(path)
    refuse_dangling_link(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder; give the name of the file to write.")
    existing = next((p for p in path.parents if p.exists()), Path("."))
    try:
        if not existing.is_dir():
            raise NotADirectoryError(20, "Not a directory", str(path))
        if existing == path.parent:  # try the temporary file itself
            partial_path(path).touch()
            partial_path(path).unlink()
        elif not os.access(existing, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied", str(existing))
    except OSError as err:
        raise ValueError(
            f"Cannot write {path}: {describe(err, path)}; check the path and its permissions."
        ) from None
    return path


def refuse_existing(path: str | Path, overwrite: bool, option: str = "--out") -> None:
    """The overwrite rule of every command that writes a file or a folder of its own.

    Raises:
        ValueError: If ``path`` exists (a link to nothing too) and ``overwrite`` is not set,
            naming ``--overwrite`` and ``option``, the command's output option.
    """
    path = Path(path)
    if (path.exists() or path.is_symlink()) and not overwrite:
        raise ValueError(
            f"{path} exists already; pass --overwrite to replace it, or choose another {option}."
        )


def refuse_dangling_link(path: str | Path) -> None:
    """Refuse an output path through a symbolic link to nothing, naming the link.

    Making a file or folder there fails with "File exists", which hides the cause.

    Raises:
        ValueError: If ``path`` or one of its folders is a link whose target does not exist.
    """
    path = Path(path)
    link = next((p for p in (path, *path.parents) if p.is_symlink() and not p.exists()), None)
    if link is not None:
        raise ValueError(
            f"Cannot write {path}: {link} is a symbolic link to "
            f"{os.readlink(link)}, which does not exist; create its target, remove "
            "the link, or choose another path."
        )


def refuse_missing_folder(path: str | Path) -> None:
    """Refuse an output file whose folder does not exist, as ``cp`` does, rather than make it.

    A mistyped folder would otherwise appear silently, with the file in it.

    Raises:
        ValueError: Naming the missing folder and the command that makes it.
    """
    folder = Path(path).parent
    if not folder.is_dir():
        raise ValueError(
            f"Cannot write {path}: the folder {folder} does not exist; check the "
            f"path, or make the folder first (mkdir -p {folder})."
        )


def describe(err: OSError, path: str | Path | None = None) -> str:
    """What went wrong with a path, in words: ``afile is a file, where a folder is needed``.

    ``path`` names the file meant, when ``err`` is about its temporary name.
    """
    where = path or err.filename2 or err.filename  # a rename's target, not its temporary source
    if isinstance(err, (FileExistsError, NotADirectoryError)):
        blocker = next((p for p in (Path(where), *Path(where).parents) if p.is_file()), None)
        if blocker is not None:
            return f"{blocker} is a file, where a folder is needed"
    return f"{err.strerror or err}: {where}"


def read_json(path: str | Path, fix: str) -> Any:
    """The JSON value in ``path``.

    Raises:
        ValueError: If the file cannot be read or parsed, naming it and ``fix``.
    """
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} cannot be read ({err}); {fix}") from None
