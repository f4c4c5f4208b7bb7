"""Stage 1 training: the depth CNN learns the expert's commands (``qexplore pretrain``).

The dataset is split by episode (whole episodes held out, so neighbouring frames of one drive
never sit on both sides), trained with Adam and cross-entropy, augmented with mirror images
whose left/right labels are swapped, and evaluated with accuracy and a confusion matrix.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from tensordict import TensorDict

from qexplore._atomic import atomic_path
from qexplore._progress import progress_bar
from qexplore.config.pretraining import PretrainConfig, PretrainPlan
from qexplore.models.cnn import CLASSES, DepthCNN, save_cnn
from qexplore.models.qnet import MIRRORED
from qexplore.trainers.dataset import class_balance, collect, describe, load_dataset

#: Label permutation of a left-right mirrored image: left <-> right.
MIRROR = torch.tensor([CLASSES.index(MIRRORED[name]) for name in CLASSES])


def split_by_episode(
    data: TensorDict, holdout: float, seed: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices of the training and held-out frames; whole episodes go to one side."""
    episodes = torch.unique(data["episode"])
    if len(episodes) < 2:
        raise ValueError(
            "The dataset has a single episode; collect more frames so that whole "
            "episodes can be held out."
        )
    order = episodes[torch.randperm(len(episodes), generator=torch.Generator().manual_seed(seed))]
    n_test = max(1, round(holdout * len(episodes)))
    test_mask = torch.isin(data["episode"], order[:n_test])
    return (~test_mask).nonzero().squeeze(1), test_mask.nonzero().squeeze(1)


def confusion_matrix(
    cnn: DepthCNN, depth: torch.Tensor, labels: torch.Tensor, batch_size: int = 256
) -> torch.Tensor:
    """Counts (true class, predicted class) over a labelled set."""
    matrix = torch.zeros(len(CLASSES), len(CLASSES), dtype=torch.int64)
    cnn.eval()
    with torch.no_grad():
        for start in range(0, len(labels), batch_size):
            pred = cnn(depth[start : start + batch_size].float()).argmax(1)
            matrix += torch.bincount(
                labels[start : start + batch_size] * len(CLASSES) + pred,
                minlength=len(CLASSES) ** 2,
            ).reshape(3, 3)
    return matrix


def accuracy(matrix: torch.Tensor) -> float:
    """Fraction of correct predictions in a confusion matrix."""
    return float(matrix.diagonal().sum() / matrix.sum().clamp_min(1))


def format_confusion(matrix: torch.Tensor) -> str:
    """A Markdown table of a confusion matrix (rows: expert, columns: CNN)."""
    lines = ["| expert \\ CNN | " + " | ".join(CLASSES) + " |", "|---|---:|---:|---:|"]
    for name, row in zip(CLASSES, matrix.tolist(), strict=True):
        lines.append(f"| {name} | " + " | ".join(str(v) for v in row) + " |")
    return "\n".join(lines)


def pretrain(
    data: TensorDict, config: PretrainConfig, progress: bool = True
) -> tuple[DepthCNN, dict]:
    """Train the CNN of Fig. 1 on a labelled dataset.

    Returns:
        The trained network (eval mode) and a report: accuracy and confusion matrix on the
        held-out episodes, split sizes, wall time and the config.
    """
    torch.manual_seed(config.seed)
    train_idx, test_idx = split_by_episode(data, config.holdout, config.seed)
    depth = data["depth"][train_idx].float()
    labels = data["label"][train_idx]
    if config.mirror:
        depth = torch.cat([depth, depth.flip(-1)])
        labels = torch.cat([labels, MIRROR[labels]])
    size = tuple(depth.shape[-2:])
    cnn = DepthCNN(input_size=size)
    optimizer = torch.optim.Adam(cnn.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    shuffle = torch.Generator().manual_seed(config.seed)
    start = time.perf_counter()
    steps = config.epochs * ((len(labels) + config.batch_size - 1) // config.batch_size)
    bar = progress_bar(total=steps, desc="pretrain CNN", unit="batch", disable=not progress)
    for epoch in range(config.epochs):
        cnn.train()
        order = torch.randperm(len(labels), generator=shuffle)
        for batch in order.split(config.batch_size):
            loss = F.cross_entropy(cnn(depth[batch]), labels[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            bar.update()
            bar.set_postfix(epoch=epoch + 1, loss=f"{loss.item():.3f}")
    bar.close()
    cnn.eval()
    matrix = confusion_matrix(cnn, data["depth"][test_idx], data["label"][test_idx])
    report = {
        "heldout_accuracy": accuracy(matrix),
        "heldout_confusion": matrix.tolist(),
        "train_frames": len(train_idx),
        "heldout_frames": len(test_idx),
        "wall_time_s": round(time.perf_counter() - start, 1),
        "pretrain": asdict(config),
    }
    return cnn, report


def run_pretrain(
    plan: PretrainPlan,
    out: Path,
    progress: bool = True,
    say: Callable[[str], None] = lambda line: None,
) -> dict[str, Any]:
    """Stage 1 end to end: collect (or read) the dataset, train the CNN, score it, save both.

    Writes the weights to ``out`` and the report (the dataset, the seed, the accuracies and
    confusion matrices) beside it with the suffix ``.json``.

    Args:
        plan: What to do (:func:`~qexplore.config.pretraining.pretrain_plan`).
        out: The weights file.
        progress: Show progress bars.
        say: Called with each line of the summary (``print`` on the command line).

    Returns:
        The report written.
    """
    torch.manual_seed(plan.train.seed)
    if plan.collect is None:
        assert plan.data is not None  # pretrain_plan gives one or the other
        data, dataset_meta = load_dataset(plan.data)
    else:
        data = collect(plan.collect, progress=progress)
        dataset_meta = describe(plan.collect, data)
    say(f"dataset: {len(data)} frames; {class_balance(data['label'])}")
    cnn, report = pretrain(data, plan.train, progress=progress)
    lines = [
        f"held-out pretrain episodes ({report['heldout_frames']} frames): accuracy "
        f"{100 * report['heldout_accuracy']:.1f}%",
        format_confusion(torch.tensor(report["heldout_confusion"])),
    ]
    report["unseen_worlds"] = {}
    for world, eval_config in plan.evaluate.items():
        frames = collect(eval_config, progress=False)
        matrix = confusion_matrix(cnn, frames["depth"], frames["label"])
        report["unseen_worlds"][world] = {
            "accuracy": accuracy(matrix),
            "confusion": matrix.tolist(),
        }
        lines += [
            f"\nexpert-driven frames of {world} (never seen, {len(frames)} frames): "
            f"accuracy {100 * accuracy(matrix):.1f}%",
            format_confusion(matrix),
        ]
    collected = dataset_meta["collect"]
    # A dataset an older qexplore collected names them camera_width and camera_height.
    camera = [collected.get(name, collected.get(f"camera_{name}")) for name in ("width", "height")]
    meta = {
        "dataset": dataset_meta,
        "dataset_frames": len(data),
        "seed": plan.train.seed,
        "downsample_mode": collected["downsample_mode"],
        "camera": camera,
        "depth_normalisation": f"invalid pixels read as {cnn.max_depth} m, then depth / "
        f"{cnn.max_depth}",
        "report": report,
    }
    save_cnn(cnn, out, meta)
    report_path = out.with_suffix(".json")
    with atomic_path(report_path) as partial:
        partial.write_text(json.dumps(meta, indent=2, default=str))
    say("\n".join(lines))
    say(f"\nweights -> {out} ({out.stat().st_size / 1e6:.2f} MB), report -> {report_path}")
    return meta
