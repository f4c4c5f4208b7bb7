"""Where a run's scalars go: TorchRL's ``CSVLogger`` always, TensorBoard or W&B when asked for.

The CSV files are the run's record (figures, ``results.md`` and resume read them); the other
backends are views for people who already use them. Their packages are optional: asking for
one that is not installed is refused before any work starts.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from torchrl.record.loggers import CSVLogger, Logger

from qexplore.config import LoggerSection

#: The folders TorchRL's ``CSVLogger`` makes beside ``scalars/`` for the videos and texts it
#: could log: a run logs neither, so they go again.
CSV_UNUSED = ("videos", "texts")


class RunLogger:
    """Log each scalar to every backend of a run folder.

    Args:
        run_dir: The run folder; CSV files go to ``scalars/``, TensorBoard events to
            ``tensorboard/``, W&B files to ``wandb/``.
        section: The ``logger`` config section, whose backend's package is installed
            (`qexplore.config.host.check_backend`, which `train()` runs before any work).
    """

    def __init__(self, run_dir: Path, section: LoggerSection) -> None:
        unused = [run_dir / name for name in CSV_UNUSED if not (run_dir / name).exists()]
        self.loggers: list[Logger] = [CSVLogger(exp_name=run_dir.name, log_dir=str(run_dir.parent))]
        for folder in unused:  # CSVLogger makes them at once; a run logs no video or text
            with contextlib.suppress(OSError):  # not empty, or gone: leave it be
                folder.rmdir()
        if section.backend == "tensorboard":
            from torchrl.record.loggers import TensorboardLogger

            self.loggers.append(
                TensorboardLogger(run_dir.name, log_dir=str(run_dir / "tensorboard"))
            )
        elif section.backend == "wandb":
            from torchrl.record.loggers import WandbLogger

            # The run folder's name is the W&B id, so a resumed run continues the same W&B run.
            self.loggers.append(
                WandbLogger(
                    run_dir.name,
                    offline=section.wandb_mode == "offline",
                    save_dir=str(run_dir),
                    id=run_dir.name,
                    project=section.project,
                    resume="allow",
                )
            )

    def log_scalar(self, name: str, value: float, step: int) -> None:
        """Write one value at one iteration to every backend."""
        for logger in self.loggers:
            logger.log_scalar(name, value, step=step)

    def log_scalars(self, values: dict[str, float], step: int) -> None:
        """Write several named values at one iteration to every backend."""
        for name, value in values.items():
            self.log_scalar(name, value, step)
