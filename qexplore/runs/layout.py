"""What a run folder holds and where: file names, the run marker, checkpoint paths.

No torch import: the command line finds a run's checkpoint and checks a folder it would
replace before it loads torch, so that a wrong path fails at once. A run folder is marked by
:data:`RUN_MARKER`; the names a run writes are :data:`RUN_FILES` and :data:`RUN_FOLDERS`, and
everything else in it is the user's: :func:`check_replaceable` refuses to replace such a
folder and :func:`remove_run_files` never deletes it.
"""

from __future__ import annotations

import contextlib
import fnmatch
import shutil
from collections.abc import Iterable
from pathlib import Path

import yaml

from qexplore._atomic import partial_path

#: How to name a checkpoint, for error messages.
CHECKPOINT_HINT = (
    "a run folder (runs/<name>) or one of its checkpoints (runs/<name>/checkpoints/iter_XXXXXX.pt)"
)


def checkpoint_path(run_dir: Path, iteration: int) -> Path:
    """Where a run saves the Q-network weights of ``iteration``."""
    return run_dir / "checkpoints" / f"iter_{iteration:06d}.pt"


def find_checkpoint(run_or_checkpoint: str | Path) -> tuple[Path, Path]:
    """The checkpoint file and its run folder, for a run folder (latest checkpoint) or a file.

    Raises:
        ValueError: If the path does not exist, or is neither a run folder with checkpoints nor
            a checkpoint file inside one (a checkpoint is read with its run's ``config.yaml``).
    """
    path = Path(run_or_checkpoint)
    if not path.exists():
        raise ValueError(f"{str(path)!r} does not exist; give {CHECKPOINT_HINT}.")
    if path.is_dir():
        found = sorted((path / "checkpoints").glob("iter_*.pt"))
        if not found:
            raise ValueError(f"{path} has no checkpoints/iter_*.pt; is it a qexplore run folder?")
        return found[-1], path
    folder = path.resolve().parent  # "iter_000300.pt" given from inside checkpoints/ too
    if folder.name == "checkpoints" and (folder.parent / "config.yaml").is_file():
        return path, path.parent.parent if path.parent.name == "checkpoints" else folder.parent
    raise ValueError(
        f"{str(path)!r} is not inside a run folder: a checkpoint is read with its "
        f"run's config.yaml, so give {CHECKPOINT_HINT}; to move a policy, copy its "
        "whole run folder."
    )


#: Marks a folder as a qexplore run folder; the first file a new run writes.
RUN_MARKER = ".qexplore-run"

#: The file a run folder keeps its resolved config in.
RUN_CONFIG = "config.yaml"

#: What :data:`RUN_MARKER` says to someone who opens it.
MARKER_TEXT = (
    "This folder is a qexplore run folder: `qexplore train --overwrite` may replace "
    "the files qexplore wrote in it, and no command deletes any other file.\n"
)

#: What a run and the commands that read it write at the top of a run folder. Anything else
#: there is the user's, and no command replaces or deletes it.
RUN_FILES = frozenset(
    {
        RUN_MARKER,
        RUN_CONFIG,
        "qvalue_states.pt",
        "tests.json",
        "summary.json",
        "results.md",
        "validation.json",
        "best.gif",
        "best.mp4",
        "play.gif",
        "fig4_loss.png",
        "fig5_qvalues.png",
        "fig6_scores.png",
        "trajectories.png",
    }
)
#: Folders a run writes, with the names inside each that are its own (``None``: the folder
#: belongs to a logger or to TorchRL's checkpointer, which name their files themselves).
RUN_FOLDERS: dict[str, tuple[str, ...] | None] = {
    "checkpoints": ("iter_*.pt",),
    "scalars": ("*.csv",),
    "resume": None,
    "videos": None,
    "texts": None,
    "tensorboard": None,
    "wandb": None,
}


def check_trained_run(run_dir: Path) -> Path:
    """Refuse a folder that is not a trained run (``compare --runs``).

    Raises:
        ValueError: If it lacks ``config.yaml`` or any ``checkpoints/iter_*.pt``.
    """
    if not (run_dir / "config.yaml").is_file() or not any((run_dir / "checkpoints").glob("*.pt")):
        raise ValueError(
            f"{run_dir} is not a trained run folder (config.yaml and checkpoints/iter_*.pt needed)."
        )
    return run_dir


def run_name(world: str) -> str:
    """A world as the start of a run folder's name.

    ``configs/maps/loop.map`` gives ``loop``, ``procedural:3`` gives ``procedural_3``.
    """
    return Path(world).stem.replace(":", "_")


def check_run_name(name: str) -> str:
    """Refuse a run name that is not one folder name (``logger.name``).

    Raises:
        ValueError: For an empty name, ``.`` or ``..``, a path separator or an absolute path:
            the run would land outside ``logger.run_dir``, in a folder no check has seen.
    """
    if name in ("", ".", "..") or "/" in name or "\\" in name or Path(name).is_absolute():
        raise ValueError(
            f"logger.name={name!r} is not a folder name: a run name is one path "
            "component, without '/', '\\' or '..'. Put the parent folder in "
            "logger.run_dir=... and the name alone in logger.name=..."
        )
    return name


def _own(name: str, patterns: tuple[str, ...]) -> bool:
    """Whether ``name`` is one of ``patterns`` or the temporary name of one (an atomic write)."""
    return any(
        fnmatch.fnmatchcase(name, p) or fnmatch.fnmatchcase(name, partial_path(Path(p)).name)
        for p in patterns
    )


def _map_copy_names(run_dir: Path) -> tuple[str, ...]:
    """The run's map copy and its digest, named after ``env.world`` in its ``config.yaml``."""
    try:
        world = (yaml.safe_load((run_dir / "config.yaml").read_text()) or {})["env"]["world"]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return ()
    if not (isinstance(world, str) and world.endswith(".map")):
        return ()
    name = Path(world).name
    return name, f"{name}.sha256"


def foreign_entries(run_dir: str | Path) -> list[Path]:
    """What a folder holds that no qexplore run wrote (:data:`RUN_FILES`, :data:`RUN_FOLDERS`).

    Args:
        run_dir: The folder to look into.

    Returns:
        The user's files and folders in it, top level and inside the run's own folders,
        sorted; empty for a folder that holds a run's files only.
    """
    run_dir = Path(run_dir)
    own_files = (*RUN_FILES, *_map_copy_names(run_dir))
    foreign = []
    for entry in run_dir.iterdir():
        if entry.is_symlink():
            foreign.append(entry)
        elif entry.is_dir() and entry.name in RUN_FOLDERS:
            patterns = RUN_FOLDERS[entry.name]
            if patterns is not None:
                foreign += [
                    p
                    for p in entry.iterdir()
                    if p.is_dir() or p.is_symlink() or not _own(p.name, patterns)
                ]
        elif entry.is_dir() or not _own(entry.name, own_files):
            foreign.append(entry)
    return sorted(foreign)


def check_replaceable(run_dir: str | Path, flag: str = "--overwrite") -> None:
    """Refuse to replace a folder that is not a qexplore run folder holding only its own files.

    Args:
        run_dir: The folder ``flag`` would replace.
        flag: How the user asked for the replacement, for the message.

    Raises:
        ValueError: Naming the folder and what it holds: a symbolic link, a file, a folder
            without :data:`RUN_MARKER`, or one holding files that no run wrote.
    """
    run_dir = Path(run_dir)
    if run_dir.is_symlink() or not run_dir.is_dir():
        what = "a symbolic link" if run_dir.is_symlink() else "not a folder"
        raise ValueError(
            f"{run_dir} is {what}; {flag} replaces run folders only: delete it or "
            "name the folder itself."
        )
    if not (run_dir / RUN_MARKER).is_file():
        held = sorted(p.name for p in run_dir.iterdir())
        shown = ", ".join(held[:5]) + (f" and {len(held) - 5} more" if len(held) > 5 else "")
        raise ValueError(
            f"{run_dir} is not a qexplore run folder (it has no {RUN_MARKER}; it "
            f"holds {shown or 'nothing'}); {flag} replaces only run folders that "
            "qexplore wrote. Choose another folder, or delete this one yourself."
        )
    foreign = foreign_entries(run_dir)
    if foreign:
        names = ", ".join(str(p.relative_to(run_dir)) for p in foreign[:5])
        raise ValueError(
            f"{run_dir} is a run folder but also holds {names}, which qexplore "
            f"did not write; {flag} would delete them. Move them out of the "
            "folder, then start again."
        )


def remove_run_files(
    run_dir: str | Path, keep: Iterable[str] = (), remove_folder: bool = True
) -> None:
    """Delete what a run wrote in ``run_dir``, never anything else.

    Args:
        run_dir: A run folder.
        keep: Top-level names to leave alone (what was there before a start that failed).
        remove_folder: Remove ``run_dir`` itself too, if nothing is left in it.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir() or run_dir.is_symlink():
        return
    foreign, kept = set(foreign_entries(run_dir)), set(keep)
    for entry in run_dir.iterdir():
        if entry in foreign or entry.name in kept:
            continue
        if entry.is_dir():
            for child in list(entry.iterdir()):
                if child not in foreign:
                    shutil.rmtree(child) if child.is_dir() else child.unlink()
            with contextlib.suppress(OSError):  # the user's files are still inside
                entry.rmdir()
        else:
            entry.unlink()
    if remove_folder:
        with contextlib.suppress(OSError):  # not empty: the user's files are still inside
            run_dir.rmdir()
