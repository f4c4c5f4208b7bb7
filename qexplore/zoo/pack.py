"""Pack a trained run's checkpoint into the zoo: weights, metadata and model card.

``pack(run_dir, name)`` writes ``NAME.safetensors``, ``NAME.json`` and ``NAME.md`` (see
:mod:`qexplore.zoo.catalog`) into the zoo folder. The card's scores are passed in, measured
by the command they name (``qexplore zoo build`` measures them with ``qexplore compare``).
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import qexplore
from qexplore._atomic import atomic_path
from qexplore.config import TrainConfig, config_values, load_config, load_run_config
from qexplore.models import SHIPPED_WEIGHTS
from qexplore.runs.layout import find_checkpoint
from qexplore.runs.records import best_checkpoint, read_summary, read_tests
from qexplore.runs.weights import load_weights
from qexplore.zoo.card import render_card
from qexplore.zoo.catalog import META_FORMAT, META_VERSION, ZooPolicy, file_digest, zoo_dir
from qexplore.zoo.weights import STORED_DTYPE, save_policy_weights

#: A zoo policy's name: what ``zoo:NAME`` and the file names hold.
NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9_-]*")


def train_command(config: TrainConfig, preset: str) -> str:
    """The ``qexplore train`` command that gives ``config``: the preset and what differs."""
    base = load_config(preset, [f"env.world={config.env.world}", f"seed={config.seed}"])[0]
    old, new = config_values(base), config_values(config)
    overrides = [
        f"{key}={json.dumps(new[key]).replace(' ', '')}"
        for key in new
        if new[key] != old.get(key) and not key.startswith("logger.")
    ]
    return " ".join(
        [
            "qexplore train",
            f"--preset {preset}",
            f"--world {config.env.world}",
            f"--seed {config.seed}",
            *overrides,
        ]
    )


def _chosen(run_dir: Path, checkpoint: str | int) -> tuple[Path, int, str]:
    """The checkpoint file of ``checkpoint`` (best, final or an iteration) and why it was taken."""
    tests = read_tests(run_dir)
    if checkpoint == "best":
        path, iteration, score = best_checkpoint(run_dir)
        episodes = len(tests[0]["episodes"])
        return (
            path,
            iteration,
            (
                f"the best of the run's {len(tests)} evaluation rounds (mean score {score:.0f} "
                f"over {episodes} episodes each; a procedural run's rounds drive validation "
                "networks, never the held-out ones it is scored on below)."
            ),
        )
    if checkpoint == "final":
        path = find_checkpoint(run_dir)[0]
        return path, int(path.stem.split("_")[1]), "the run's last checkpoint."
    if isinstance(checkpoint, int) and not isinstance(checkpoint, bool):
        path = run_dir / "checkpoints" / f"iter_{checkpoint:06d}.pt"
        if not path.is_file():
            raise ValueError(
                f"{run_dir} has no checkpoint of iteration {checkpoint} ({path}); "
                "give one of its checkpoints/iter_*.pt, 'best' or 'final'."
            )
        return path, checkpoint, f"iteration {checkpoint}, named when packing."
    raise ValueError(f"checkpoint must be 'best', 'final' or an iteration, got {checkpoint!r}.")


def _check_portable(config: TrainConfig, run_dir: Path) -> None:
    """Refuse a run whose config names files that a zoo policy would not carry.

    Raises:
        ValueError: For a ``.map`` world or CNN weights that are a file, not shipped weights.
    """
    cnn = config.env.cnn_weights
    if cnn is not None and str(cnn) not in SHIPPED_WEIGHTS:
        raise ValueError(
            f"{run_dir} reads the CNN weights {cnn}, which a zoo policy does not "
            f"carry; pack runs trained on shipped weights ({sorted(SHIPPED_WEIGHTS)})"
            ", or train with env.cnn_weights=procedural."
        )
    if config.env.world.endswith(".map"):
        raise ValueError(
            f"{run_dir} trained on the map {config.env.world}, which a zoo policy "
            "does not carry; pack runs trained on built-in or procedural worlds."
        )


def pack(
    run_dir: str | Path,
    name: str,
    checkpoint: str | int = "best",
    scores: dict[str, Any] | None = None,
    folder: str | Path | None = None,
    command: str | None = None,
    limits: Sequence[str] = (),
    summary: str | None = None,
) -> ZooPolicy:
    """Write a trained run's policy into the zoo folder, with its metadata and model card.

    Args:
        run_dir: A finished run folder (``config.yaml``, ``checkpoints/``, ``tests.json``).
        name: The policy's name (lower case, digits, ``-`` and ``_``), ``zoo:NAME`` after.
        checkpoint: ``"best"`` (the best evaluation round's), ``"final"`` (the newest) or an
            iteration that has a checkpoint.
        scores: The measured scores, ``{"command": ..., "rows": [...]}`` with a row per
            world group and depth as ``compare.json``'s ``summary`` holds them.
        folder: The zoo folder (default: :func:`~qexplore.zoo.catalog.zoo_dir`).
        command: The command that trains the run (default: ``qexplore train`` with the run's
            preset and every key its config changes).
        limits: What this policy cannot do, for the card (beside the zoo's common limits).
        summary: The one line ``qexplore zoo`` shows (default: world, preset, iteration).

    Returns:
        The packed policy.

    Raises:
        ValueError: For a bad name or checkpoint, an unfinished run, or a run whose config
            names a map or CNN file that the zoo would not carry.
    """
    run_dir = Path(run_dir)
    if not NAME_PATTERN.fullmatch(name):
        raise ValueError(
            f"A zoo policy name is lower case letters, digits, '-' and '_', "
            f"starting with a letter or digit; got {name!r}."
        )
    config = load_run_config(run_dir)
    _check_portable(config, run_dir)
    path, iteration, why = _chosen(run_dir, checkpoint)
    preset = read_summary(run_dir).get("preset", "paper")
    root = zoo_dir(folder)
    root.mkdir(parents=True, exist_ok=True)
    policy = ZooPolicy(name, root)
    weights = load_weights(path)
    save_policy_weights(policy.weights, weights)
    meta = {
        "format": META_FORMAT,
        "version": META_VERSION,
        "name": name,
        "summary": summary
        or f"{config.model.kind} policy trained on {config.env.world} "
        f"({preset} preset, seed {config.seed}), iteration {iteration}",
        "command": command or train_command(config, preset),
        "checkpoint": {"iteration": iteration, "choice": str(checkpoint), "why": why},
        "sha256": file_digest(policy.weights),
        "dtype": str(STORED_DTYPE).split(".")[-1],
        "parameters": sum(w.numel() for w in weights.values()),
        "qexplore_version": qexplore.__version__,
        "scores": scores,
        "config": config.to_dict(),
    }
    with atomic_path(policy.meta_path) as partial:
        partial.write_text(json.dumps(meta, indent=1) + "\n")
    with atomic_path(policy.card) as partial:
        partial.write_text(render_card(meta, scores, limits))
    return policy
