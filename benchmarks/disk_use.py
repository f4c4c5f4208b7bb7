"""Disk use of a finished run per preset, from the sizes of the files a real short run writes.

A run's disk use is its kept weight files (one per evaluation round with
``eval.keep_weights=tested``, the default; one per ``checkpoint_interval`` too with ``all``),
its end state (``eval.keep_resume_point``: the replay memory, stored at its full capacity from
the first frame on, with the networks and the optimizer) and some small files. This trains each
preset for a few iterations (an evaluation round and a checkpoint included), measures each of
those files and counts them for the preset's full length. Peak: the weights plus the two
resume points kept while training.

    python benchmarks/disk_use.py [--presets paper tuned]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from qexplore.config import load_config
from qexplore.trainers.dqn import train

SHORT = [
    "collector.iterations=20",
    "eval.interval=10",
    "eval.checkpoint_interval=10",
    "eval.episodes=1",
    "eval.max_steps=5",
]


def size(path: Path) -> int:
    """Bytes of a file, or of every file under a folder."""
    return (
        path.stat().st_size
        if path.is_file()
        else sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--presets", nargs="+", default=["paper", "tuned"])
    args = parser.parse_args()
    mb = 1e6
    print(
        "| preset | iterations | weight file | kept weights (tested / all) | end state | "
        "finished run (tested / all) | peak while training |"
    )
    print("|---|---|---|---|---|---|---|")
    for preset in args.presets:
        full = load_config(preset)[0]
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / "run"
            train(load_config(preset, SHORT)[0], run, preset, progress=False)
            weight = size(next((run / "checkpoints").glob("iter_*.pt")))
            end_state = size(run / "resume")
            small = size(run) - size(run / "checkpoints") - end_state
        e, n = full.eval, full.collector.iterations
        tested = len(set(range(e.interval, n + 1, e.interval)) | {n})
        every = len(
            set(range(e.checkpoint_interval, n + 1, e.checkpoint_interval))
            | set(range(e.interval, n + 1, e.interval))
            | {n}
        )
        finished = [k * weight + end_state + small for k in (tested, every)]
        peak = tested * weight + 2 * end_state + small
        print(
            f"| {preset} | {n} | {weight / mb:.1f} MB | {tested} / {every} | "
            f"{end_state / mb:.0f} MB | {finished[0] / mb:.0f} / {finished[1] / mb:.0f} MB | "
            f"{peak / mb:.0f} MB |"
        )


if __name__ == "__main__":
    main()
