"""The ``logger`` section: where a run folder goes and what logs it."""

from __future__ import annotations

from dataclasses import dataclass

from qexplore.config.value_checks import expect
from qexplore.runs.layout import check_run_name

LOGGERS = ("csv", "tensorboard", "wandb")
WANDB_MODES = ("offline", "online")


@dataclass(frozen=True)
class LoggerSection:
    """Where and how a run is logged.

    Attributes:
        backend: ``"csv"`` (always written), plus ``"tensorboard"`` or ``"wandb"``.
        run_dir: Parent folder of run folders.
        name: Run folder name, one path component inside ``run_dir``; ``None`` for
            ``<world>_<preset>_seed<seed>``.
        project: W&B project.
        wandb_mode: ``"offline"`` (files in the run folder; ``wandb sync`` uploads them) or
            ``"online"``.
    """

    backend: str = "csv"
    run_dir: str = "runs"
    name: str | None = None
    project: str = "qexplore"
    wandb_mode: str = "offline"

    def __post_init__(self) -> None:
        expect(self.backend in LOGGERS, "logger.backend", self.backend, f"one of {list(LOGGERS)}")
        expect(
            self.wandb_mode in WANDB_MODES,
            "logger.wandb_mode",
            self.wandb_mode,
            f"one of {list(WANDB_MODES)}",
        )
        if self.name is not None:
            check_run_name(self.name)
