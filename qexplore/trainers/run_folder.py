"""Where a run folder keeps its Q-network checkpoints, with no torch import.

The command line finds a run's checkpoint before it loads torch, so that a wrong path fails at
once.
"""

from __future__ import annotations

from pathlib import Path

#: How to name a checkpoint, for error messages.
CHECKPOINT_HINT = "a run folder (runs/<name>) or one of its checkpoints " \
                  "(runs/<name>/checkpoints/iter_XXXXXX.pt)"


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
    raise ValueError(f"{str(path)!r} is not inside a run folder: a checkpoint is read with its "
                     f"run's config.yaml, so give {CHECKPOINT_HINT}; to move a policy, copy its "
                     "whole run folder.")
