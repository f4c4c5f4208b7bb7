"""Stage 1 data: depth images labelled with the expert's moving command (``qexplore collect``).

The expert drives, and seeded perturbations (bursts of random commands, start jitter) push the
robot off-centre and near walls so those states are covered too. Every stored frame carries the
expert's command *for that state*, whatever was executed. Frames are saved as a memory-mapped
TensorDict: ``depth`` (N, 1, h, w) float16 in metres, ``label`` (N,), ``pose`` (N, 3),
``episode`` (N,), ``world`` (N,, index into the config's worlds), the executed command
``executed`` (N,), plus ``dataset.json``.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict

from qexplore._atomic import read_json
from qexplore._progress import progress_bar
from qexplore.config.env import corridor_settings
from qexplore.config.pretraining import CollectConfig, check_dataset_folder
from qexplore.envs import CorridorConfig, CorridorSim
from qexplore.envs.expert import Expert
from qexplore.models.cnn import CLASSES
from qexplore.transforms import DepthDownsample


def collect(
    config: CollectConfig, out: str | Path | None = None, progress: bool = True
) -> TensorDict:
    """Drive the expert with perturbations and return (and optionally save) labelled frames.

    Args:
        config: What to collect.
        out: Folder to write the memory-mapped dataset to (written to a temporary folder
            and renamed into place, so an interrupted run leaves no half dataset); ``None``
            keeps it in memory.
        progress: Show a progress bar.

    Raises:
        ValueError: If ``out`` exists already (nothing is overwritten).
    """
    out = Path(out) if out is not None else None
    if out is not None and out.exists():
        raise ValueError(
            f"Dataset folder {str(out)!r} exists already; choose another --out or delete it."
        )
    sim_config = CorridorConfig(**corridor_settings(config))
    rng = np.random.default_rng(config.seed + 1)
    downsample = DepthDownsample(config.size, mode=config.downsample_mode)
    n = config.frames
    depth = torch.empty(n, 1, *config.size, dtype=torch.float16)
    label = torch.empty(n, dtype=torch.int64)
    pose = torch.empty(n, 3)
    episode = torch.empty(n, dtype=torch.int64)
    executed = torch.empty(n, dtype=torch.int64)
    world_index = torch.empty(n, dtype=torch.int64)
    bar = progress_bar(total=n, desc="collect", unit="frame", disable=not progress)
    bounds = [round(n * k / len(config.worlds)) for k in range(len(config.worlds) + 1)]
    ep = 0
    for w, world in enumerate(config.worlds):
        sim = CorridorSim(world, sim_config)
        sim.seed(config.seed + w)
        expert = Expert(sim)
        result, burst = sim.reset(), 0
        try:
            for i in range(bounds[w], bounds[w + 1]):
                command = expert.act(result.pose)
                if burst == 0 and rng.random() < config.random_burst_prob:
                    burst = int(rng.integers(1, config.max_burst + 1))
                action = int(rng.integers(3)) if burst > 0 else command
                burst = max(0, burst - 1)
                depth[i] = downsample._apply_transform(torch.from_numpy(result.depth))
                label[i], executed[i], episode[i], world_index[i] = command, action, ep, w
                pose[i] = torch.from_numpy(result.pose)
                result = sim.step(action)
                if result.terminated or result.truncated:
                    result, burst, ep = sim.reset(), 0, ep + 1
                bar.update()
            ep += 1
        finally:
            sim.close()
    bar.close()
    data = TensorDict(
        {
            "depth": depth,
            "label": label,
            "pose": pose,
            "episode": episode,
            "executed": executed,
            "world": world_index,
        },
        batch_size=[n],
    )
    if out is not None:
        meta = describe(config, data)
        partial = out.with_name(out.name + ".partial")
        if partial.exists():
            shutil.rmtree(partial)
        data.memmap_(partial)
        (partial / "dataset.json").write_text(json.dumps(meta, indent=2))
        partial.rename(out)
    return data


def describe(config: CollectConfig, data: TensorDict) -> dict:
    """The dataset's metadata (``dataset.json``): how it was collected and its class counts."""
    counts = torch.bincount(data["label"], minlength=len(CLASSES)).tolist()
    return {
        "collect": asdict(config),
        "classes": list(CLASSES),
        "class_counts": counts,
        "episodes": int(data["episode"].max()) + 1,
    }


def load_dataset(path: str | Path) -> tuple[TensorDict, dict]:
    """Load a dataset written by :func:`collect`.

    Raises:
        ValueError: If the folder is missing or is not a qexplore dataset.
    """
    path = check_dataset_folder(path)
    damaged = f"the dataset is damaged. {_RECOLLECT}"
    metadata = read_json(path / "dataset.json", damaged)
    _check_sizes(path, read_json(path / "meta.json", damaged))
    data = TensorDict.load_memmap(path)
    missing = {"depth", "label", "episode"} - set(data.keys())
    if missing:
        raise ValueError(f"Dataset {path} lacks the keys {sorted(missing)}.")
    return data, metadata


_RECOLLECT = "Collect it again with `qexplore collect --out NEW_FOLDER`."


def _check_sizes(path: Path, meta: Any) -> None:
    """Refuse memmap files whose size is not what ``meta.json`` says.

    Loading maps them writable, and numpy would silently grow a truncated file with zeros.
    """
    if not isinstance(meta, dict):
        raise ValueError(
            f"Dataset file {path / 'meta.json'} is not a tensordict memmap index. {_RECOLLECT}"
        )
    for key, entry in meta.items():
        if not (isinstance(entry, dict) and "shape" in entry and "dtype" in entry):
            continue  # the tensordict's own fields (batch size, format version)
        file = path / f"{key}.memmap"
        try:
            dtype = getattr(torch, str(entry["dtype"]).removeprefix("torch."))
            expected = math.prod(entry["shape"]) * dtype.itemsize
        except (AttributeError, TypeError):
            raise ValueError(
                f"Dataset file {path / 'meta.json'} describes {key!r} as "
                f"{entry['shape']} {entry['dtype']}. {_RECOLLECT}"
            ) from None
        size = file.stat().st_size if file.is_file() else None
        if size != expected:
            found = "is missing" if size is None else f"holds {size} bytes"
            raise ValueError(
                f"Dataset {path}: {file.name} {found} where meta.json says "
                f"{expected} ({entry['shape']} {entry['dtype']}); the file is "
                f"truncated or damaged. {_RECOLLECT}"
            )


def class_balance(labels: torch.Tensor) -> str:
    """'left 31.0%, straight 40.2%, right 28.8%' for a label tensor."""
    counts = torch.bincount(labels, minlength=len(CLASSES)).double()
    share = counts / counts.sum().clamp_min(1)
    return ", ".join(
        f"{name} {100 * s:.1f}% ({int(c)})"
        for name, s, c in zip(CLASSES, share.tolist(), counts.tolist(), strict=True)
    )
