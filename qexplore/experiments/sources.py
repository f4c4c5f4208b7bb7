"""Where a compared policy comes from: a run folder, a zoo policy or a baseline; no torch.

``qexplore compare`` drives trained run folders, zoo policies (``zoo:NAME``) and baselines
(``baseline:NAME``, :data:`BASELINES`, driven by :mod:`qexplore.experiments.baselines`) on
the same episodes. The command line checks each source here before torch loads.
"""

from __future__ import annotations

import re
from pathlib import Path

from qexplore._suggest import did_you_mean
from qexplore.config import load_run_config
from qexplore.runs.layout import check_trained_run
from qexplore.zoo.catalog import PREFIX as ZOO_PREFIX
from qexplore.zoo.catalog import find, is_zoo_name

#: How a baseline is named among the sources: ``baseline:expert``.
BASELINE_PREFIX = "baseline:"
#: The baselines, each with what it is.
BASELINES = {
    "expert": "the scripted expert that reads the exact walls: what the worlds allow",
    "bc": "the stage-1 CNN's command head (behaviour cloning), shipped pretrain weights",
    "bc-procedural": "the stage-1 CNN's command head, shipped procedural weights",
    "straight": "the straight command at every step",
    "random": "uniformly random commands",
}
#: The baselines whose commands never read the depth: with noisy depth they drive the same
#: episodes as with clean depth (the noise has its own generator, the collision test reads the
#: simulator's exact depth).
DEPTH_BLIND = frozenset({"expert", "straight", "random"})


def is_baseline(source: object) -> bool:
    """Whether a source names a baseline (``baseline:NAME``)."""
    return isinstance(source, str) and source.startswith(BASELINE_PREFIX)


def is_depth_blind(source: object) -> bool:
    """Whether a source is a baseline of :data:`DEPTH_BLIND`."""
    return is_baseline(source) and baseline_name(str(source)) in DEPTH_BLIND


def baseline_name(source: str) -> str:
    """The baseline of ``baseline:NAME`` (or of a bare ``NAME``), checked.

    Raises:
        ValueError: For a name that is not one of :data:`BASELINES`.
    """
    name = source.removeprefix(BASELINE_PREFIX)
    if name not in BASELINES:
        raise ValueError(
            f"Unknown baseline {name!r}{did_you_mean(name, BASELINES)}; the "
            f"baselines are {', '.join(BASELINES)}."
        )
    return name


def check_source(source: str | Path) -> str | Path:
    """Refuse a source that is neither a trained run folder, a zoo policy nor a baseline.

    Raises:
        ValueError: For an unknown zoo or baseline name, or a folder without config and
            checkpoints.
    """
    if is_zoo_name(source):
        find(str(source))
        return str(source)
    if is_baseline(source):
        return BASELINE_PREFIX + baseline_name(str(source))
    return check_trained_run(Path(source))


def label_of(run_dir: Path) -> tuple[str, int]:
    """A run folder's policy label and seed: ``tuned_seed2`` -> (``tuned``, 2)."""
    match = re.fullmatch(r"(.+?)_?seed(\d+)", run_dir.name)
    if match:
        return match.group(1), int(match.group(2))
    return run_dir.name, load_run_config(run_dir).seed


def source_label(source: str | Path) -> tuple[str, int]:
    """The label and seed of a source.

    A run folder gives its name without ``_seedN`` and its seed (:func:`label_of`),
    ``zoo:NAME`` itself and the seed it was trained with, a baseline its name and 0.
    """
    if is_zoo_name(source):
        policy = find(str(source))
        return ZOO_PREFIX + policy.name, policy.config().seed
    if is_baseline(source):
        return baseline_name(str(source)), 0
    return label_of(Path(source))
