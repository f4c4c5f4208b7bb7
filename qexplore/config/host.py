"""What a valid config can ask and this host lacks, checked before torch loads.

``qexplore train`` runs these first, so that a config this machine cannot run is refused in
about a second; `qexplore.trainers.startup.check_startup` runs them again with the checks
that need torch (the CUDA device torch sees, prioritized replay's extension).
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

from qexplore.config.logger import LoggerSection
from qexplore.config.run import TrainConfig

#: Logger backend -> (package to import, pip requirement).
LOGGER_PACKAGES = {"tensorboard": ("tensorboard", "tensorboard"), "wandb": ("wandb", "wandb")}
#: Where an NVIDIA driver shows itself without torch: Linux's driver file, or its tool.
NVIDIA_DRIVER = Path("/proc/driver/nvidia/version")


def check_backend(section: LoggerSection) -> None:
    """Refuse a logger backend whose package is missing, naming the install command.

    Raises:
        ValueError: If ``logger.backend`` needs a package that is not installed.
    """
    if section.backend in LOGGER_PACKAGES:
        module, requirement = LOGGER_PACKAGES[section.backend]
        if importlib.util.find_spec(module) is None:
            raise ValueError(
                f"logger.backend={section.backend!r} needs the {module} package: "
                f"pip install {requirement} (or use logger.backend=csv)."
            )


def check_cuda_driver(device: str) -> None:
    """Refuse a CUDA device on a host without an NVIDIA driver, where no torch could use it.

    With a driver, whether torch sees the device is for
    `qexplore.trainers.startup.check_device` to say.

    Raises:
        ValueError: If ``device`` is CUDA and the host shows no NVIDIA driver.
    """
    if (
        device.startswith("cuda")
        and not NVIDIA_DRIVER.exists()
        and shutil.which("nvidia-smi") is None
    ):
        raise ValueError(
            f"device={device} but this machine has no NVIDIA driver (no "
            f"{NVIDIA_DRIVER}, no nvidia-smi): use device=cpu, or run on a GPU "
            "machine."
        )


def check_host(config: TrainConfig) -> None:
    """Every torch-free check of this module, for ``config``.

    Raises:
        ValueError: As `check_cuda_driver()` and `check_backend()` do.
    """
    check_cuda_driver(config.device)
    check_backend(config.logger)
