"""The settings of stage 1: collecting labelled depth frames and pre-training the CNN.

Kept apart from :mod:`~qexplore.trainers.dataset` and :mod:`~qexplore.trainers.pretrain`,
which import torch, so that the command line can show these defaults in ``--help`` without
loading it; both modules re-export their config.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from qexplore.envs.worlds import resolve_source

#: The file that marks a folder as a dataset of ``qexplore collect``.
DATASET_FILE = "dataset.json"


def check_dataset_folder(path: str | Path) -> Path:
    """Refuse a folder that is not a dataset of ``qexplore collect`` (``pretrain --data``).

    Raises:
        ValueError: If it has no :data:`DATASET_FILE`.
    """
    path = Path(path)
    if not (path / DATASET_FILE).is_file():
        raise ValueError(
            f"{str(path)!r} is not a qexplore dataset folder (no {DATASET_FILE}); "
            "make one with `qexplore collect --out FOLDER`."
        )
    return path


@dataclass(frozen=True)
class CollectConfig:
    """How a labelled depth dataset is collected.

    Attributes:
        worlds: Worlds to drive in, frames split evenly (default: the two pre-training
            worlds, never used for RL).
        frames: Number of labelled frames in all.
        seed: Seed of the perturbations and the start jitter.
        width: Rendered depth width in pixels.
        height: Rendered depth height in pixels.
        size: (height, width) after :class:`DepthDownsample` (the CNN's input).
        downsample_mode: :class:`DepthDownsample` mode.
        random_burst_prob: Per-step probability of starting a burst of random commands.
        max_burst: Longest random burst in steps.
        start_jitter_xy: Start position jitter (metres).
        start_jitter_yaw: Start heading jitter (radians).
        max_episode_steps: Episodes are cut after this many steps to vary the starts.
    """

    worlds: tuple[str, ...] = ("pretrain", "junctions")
    frames: int = 6000
    seed: int = 0
    width: int = 160
    height: int = 120
    size: tuple[int, int] = (120, 160)
    downsample_mode: str = "min"
    random_burst_prob: float = 0.08
    max_burst: int = 3
    start_jitter_xy: float = 0.3
    start_jitter_yaw: float = 0.35
    max_episode_steps: int = 400

    def __post_init__(self) -> None:
        if self.frames < len(self.worlds):
            raise ValueError(f"frames must be >= the number of worlds, got {self.frames}.")
        if not self.worlds or isinstance(self.worlds, str):
            raise ValueError(
                f"worlds must be a non-empty tuple of world names, got {self.worlds!r}."
            )
        for i, world in enumerate(self.worlds):  # before minutes of driving the ones before
            try:
                resolve_source(world)  # 'procedural' too: a new network every episode
            except ValueError as err:
                raise ValueError(f"worlds[{i}]: {err}") from None
        if not 0 <= self.random_burst_prob <= 1:
            raise ValueError(f"random_burst_prob must be in [0, 1], got {self.random_burst_prob}.")
        if self.max_burst < 1:
            raise ValueError(f"max_burst must be >= 1, got {self.max_burst}.")


@dataclass(frozen=True)
class PretrainConfig:
    """CNN pre-training settings.

    Attributes:
        epochs: Passes over the training split.
        batch_size: Mini-batch size.
        lr: Adam learning rate.
        weight_decay: Adam weight decay.
        holdout: Fraction of episodes held out for evaluation.
        mirror: Add left-right mirrored copies with swapped labels.
        seed: Seed of initialisation, split and shuffling.
    """

    epochs: int = 4
    batch_size: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    holdout: float = 0.2
    mirror: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("epochs and batch_size must be >= 1.")
        if not 0 < self.holdout < 1:
            raise ValueError(f"holdout must be in (0, 1), got {self.holdout}.")
        if self.lr <= 0:
            raise ValueError(f"lr must be > 0, got {self.lr}.")


#: Worlds a pre-trained CNN never saw, whose expert frames score it, and frames per world.
EVAL_WORLDS = ("straight", "circular")
EVAL_FRAMES = 1000


@dataclass(frozen=True)
class PretrainPlan:
    """Everything ``qexplore pretrain`` does, checked before torch loads.

    Attributes:
        train: The pre-training settings.
        collect: How to collect the dataset; ``None``: read it from ``data``.
        data: A dataset folder from ``qexplore collect`` (with ``collect=None``).
        evaluate: Per unseen world, how its expert-driven frames are collected.
    """

    train: PretrainConfig
    collect: CollectConfig | None
    data: str | None
    evaluate: dict[str, CollectConfig]


def pretrain_plan(
    seed: int = PretrainConfig.seed,
    epochs: int = PretrainConfig.epochs,
    frames: int = CollectConfig.frames,
    data: str | None = None,
    eval_worlds: tuple[str, ...] | list[str] = EVAL_WORLDS,
    eval_frames: int = EVAL_FRAMES,
) -> PretrainPlan:
    """The plan of a pre-training: collect ``frames`` (or read ``data``), train, score.

    Raises:
        ValueError: For any setting the configs refuse (an unknown world, too few frames).
    """
    train = PretrainConfig(epochs=epochs, seed=seed)
    evaluate = {
        world: CollectConfig(
            worlds=(world,), frames=eval_frames, random_burst_prob=0.0, seed=seed + 100
        )
        for world in eval_worlds
    }
    collect = None if data else CollectConfig(frames=frames, seed=seed)
    if data:
        check_dataset_folder(data)
    return PretrainPlan(train, collect, data or None, evaluate)
