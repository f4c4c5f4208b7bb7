"""Wall time of the command line's refusals of bad input, against ``qexplore --help``.

    python benchmarks/cli_refusals.py [--repeat N]

Each refusal is ``python -m qexplore ...`` in a fresh process, on small fake run folders in a
temporary folder (a ``config.yaml`` and an empty checkpoint: nothing is ever trained or read as
weights). The table shows the exit status, the best wall time of ``--repeat`` runs, its ratio
to ``qexplore --help`` (the cost of starting Python and qexplore at all) and whether the
refusal imported torch, read from a separate ``-X importtime`` run. A refusal of bad input
should answer in under a second and never wait for torch.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import qexplore
from qexplore.config import dump_config, load_config

#: The installed package's folder, named ``<qexplore>`` in the table (the zoo's path).
PACKAGE = str(Path(qexplore.__file__).parent)


def make_fixtures(root: Path) -> None:
    """The fake run folders, files and datasets the refusals point at."""
    for name, config in (("run", "valid"), ("noconfig", None), ("badyaml", "env: [straight")):
        (root / name / "checkpoints").mkdir(parents=True)
        (root / name / "checkpoints" / "iter_000001.pt").write_bytes(b"")
        if config == "valid":
            config_path = root / name / "config.yaml"
            dump_config(load_config("paper", ["env.world=straight"])[0], config_path)
        elif config is not None:
            (root / name / "config.yaml").write_text(config)
    for name in ("existing.gif", "existing.pt"):
        (root / name).write_bytes(b"")
    (root / "dataset").mkdir()
    (root / "dangling").symlink_to(root / "nowhere")  # a link to nothing


def refusals(root: Path) -> list[tuple[str, list[str]]]:
    """Each refusal's label and its command line (after ``qexplore``)."""
    run = str(root / "run")
    return [
        (
            "train: the run folder exists",
            ["train", "--world", "straight", f"logger.run_dir={root}", "logger.name=run"],
        ),
        ("train --preset tunned", ["train", "--preset", "tunned"]),
        ("train collector.iteratons=5", ["train", "collector.iteratons=5"]),
        ("train --world circ", ["train", "--world", "circ"]),
        ("train --resume: bad config.yaml", ["train", "--resume", str(root / "badyaml")]),
        ("train --resume: no config.yaml", ["train", "--resume", str(root / "noconfig")]),
        ("evaluate --world nosuchworld", ["evaluate", run, "--world", "nosuchworld"]),
        ("evaluate: no config.yaml", ["evaluate", str(root / "noconfig")]),
        ("evaluate: bad config.yaml", ["evaluate", str(root / "badyaml")]),
        (
            "play --world nosuchworld",
            ["play", run, "--world", "nosuchworld", "--out", str(root / "new.gif")],
        ),
        ("play: the output exists", ["play", run, "--out", str(root / "existing.gif")]),
        ("rollout --world nosuchworld", ["rollout", "--world", "nosuchworld"]),
        ("rollout --world heldout:0", ["rollout", "--world", "heldout:0"]),
        (
            "reproduce --worlds straight KEY=VALUE",
            [
                "reproduce",
                "--worlds",
                "straight",
                "collector.iteratons=5",
                "--out",
                str(root / "rp"),
            ],
        ),
        (
            "compare --worlds nosuchworld",
            ["compare", "--runs", run, "--worlds", "nosuchworld", "--out", str(root / "cmp")],
        ),
        (
            "collect --worlds nowhere",
            ["collect", "--worlds", "nowhere", "--out", str(root / "data")],
        ),
        ("collect: the output exists", ["collect", "--out", str(root / "dataset")]),
        ("pretrain: the output exists", ["pretrain", "--out", str(root / "existing.pt")]),
        ("validate: no config.yaml", ["validate", str(root / "noconfig")]),
        (
            "train --overwrite: not a run folder",
            [
                "train",
                "--world",
                "straight",
                "--overwrite",
                f"logger.run_dir={root}",
                "logger.name=dataset",
            ],
        ),
        (
            "compare --runs: not a run",
            [
                "compare",
                "--runs",
                str(root / "noconfig"),
                "--worlds",
                "circular",
                "--out",
                str(root / "cmp"),
            ],
        ),
        (
            "compare --plan: no such file",
            ["compare", "--plan", str(root / "none.yaml"), "--out", str(root / "cmp")],
        ),
        (
            "pretrain --data: not a dataset",
            ["pretrain", "--data", str(root / "noconfig"), "--out", str(root / "new.pt")],
        ),
        ("evaluate zoo:nosuchpolicy", ["evaluate", "zoo:nosuchpolicy"]),
        (
            "export zoo:nosuchpolicy",
            ["export", "zoo:nosuchpolicy", "--onnx", str(root / "policy.onnx")],
        ),
        (
            "export --frame 10x10",
            ["export", "zoo:procedural", "--onnx", str(root / "policy.onnx"), "--frame", "10x10"],
        ),
        (
            "train device=cuda (no NVIDIA driver)",
            ["train", "device=cuda", "--out", str(root / "cuda")],
        ),
        *[
            (
                f"train logger.backend={backend} (not installed)",
                ["train", f"logger.backend={backend}", "--out", str(root / backend)],
            )
            for backend in ("wandb", "tensorboard")  # an installed one would train
            if importlib.util.find_spec(backend) is None
        ],
        ("train --out: a link to nothing", ["train", "--out", str(root / "dangling")]),
        (
            "compare --out: a link to nothing",
            [
                "compare",
                "--runs",
                "zoo:procedural",
                "--worlds",
                "circular",
                "--out",
                str(root / "dangling"),
            ],
        ),
    ]


def timed(argv: list[str], repeat: int) -> tuple[int, float, bool, str]:
    """Exit status, best wall time, whether torch was imported, and the error line of stderr."""
    command = [sys.executable, "-m", "qexplore", *argv]
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, timeout=300)
        best = min(best, time.perf_counter() - start)
    traced = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "qexplore", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    torch = any(line.rpartition("|")[2].strip() == "torch" for line in traced.stderr.splitlines())
    lines = done.stderr.strip().splitlines() or [""]
    # The error line: argparse's own refusals print the command's usage before it.
    return (
        done.returncode,
        best,
        torch,
        next((line for line in lines if line.startswith("qexplore")), lines[0]),
    )


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per refusal (best is kept)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        make_fixtures(root)
        _, base, _, _ = timed(["--help"], args.repeat)
        print(f"qexplore --help: {base:.2f} s (best of {args.repeat})\n")
        print("| refusal | exit | wall s | x --help | torch imported | message |")
        print("|---|---:|---:|---:|---|---|")
        for label, argv in refusals(root):
            status, wall, torch, message = timed(argv, args.repeat)
            message = message.replace(tmp, "<tmp>").replace(PACKAGE, "<qexplore>")
            message = message.replace("|", "/")
            print(
                f"| {label} | {status} | {wall:.2f} | {wall / base:.1f} | "
                f"{'yes' if torch else 'no'} | {message[:90]} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
