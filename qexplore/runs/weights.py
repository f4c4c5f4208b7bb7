"""The Q-network weight file of a run (``checkpoints/iter_XXXXXX.pt``): format, checksum, I/O.

A weight file names its format and version (:mod:`qexplore._versioned`) and carries the
SHA-256 of its weights, since ``torch.load`` reads flipped bytes without complaint.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import torch

from qexplore._versioned import load_versioned, save_versioned

#: Q-network checkpoints (``checkpoints/iter_XXXXXX.pt``): format name and version.
CHECKPOINT_FORMAT = "qexplore.qnetwork-checkpoint"
CHECKPOINT_VERSION = 1


def weights_digest(weights: dict[str, torch.Tensor]) -> str:
    """SHA-256 of a state dict (torch.load reads flipped bytes without complaint)."""
    digest = hashlib.sha256()
    for key in sorted(weights):
        digest.update(key.encode())
        digest.update(weights[key].detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


def save_weights(
    path: Path, iteration: int, weights: dict[str, torch.Tensor], q_mean: list[float]
) -> Path:
    """Write the weights of ``iteration`` with their checksum and the test set's mean Q-values."""
    return save_versioned(
        path,
        CHECKPOINT_FORMAT,
        CHECKPOINT_VERSION,
        {
            "iteration": iteration,
            "actor": weights,
            "sha256": weights_digest(weights),
            "q_mean": q_mean,
        },
    )


def load_weights(checkpoint: Path) -> dict[str, torch.Tensor]:
    """The weights of a file :func:`save_weights` wrote, checked against their checksum.

    Raises:
        ValueError: If the file is truncated, corrupt, not a qexplore checkpoint or of another
            format version.
    """
    # The run's other checkpoints are each whole: one of them can stand in for a damaged one.
    fix = (
        f"Give another checkpoint of the run ({checkpoint.parent}/iter_*.pt), or train the "
        "run again."
    )
    state = load_versioned(
        checkpoint, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, "Q-network checkpoint", fix
    )
    if state.get("sha256") != weights_digest(state["actor"]):
        raise ValueError(f"{checkpoint} is corrupt: its weights do not match their checksum. {fix}")
    return state["actor"]
