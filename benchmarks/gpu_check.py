"""GPU check: render frames/s (TinyRenderer vs EGL) and training iterations/s (CPU vs CUDA).

Prints two tables measured in this run:

1. simulator steps/s (physics + depth render) of ``CorridorSim`` on a centre-line lap of
   ``circular``, TinyRenderer vs PyBullet's EGL plugin, at 160 x 120 and 640 x 480 (EGL rows
   say why when the plugin does not load, e.g. no EGL driver);
2. training iterations/s of ``qexplore.trainers.dqn.train`` (paper preset on ``circular``)
   with ``device=cpu`` and with ``device=cuda`` (the CUDA row says why when no GPU is
   visible). With ``--device cpu`` only the CPU row is run, which is how CI keeps this
   script working on machines without a GPU.

    python benchmarks/gpu_check.py [--device auto|cpu|cuda] [--iterations 600]
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import warnings

import torch
from env_throughput import core_loop, lap_actions

from qexplore.config import load_config
from qexplore.envs import CorridorConfig
from qexplore.trainers.dqn import train


def render_rate(renderer: str, width: int, height: int, actions: list[int]) -> str:
    config = CorridorConfig(width=width, height=height, max_episode_steps=None, renderer=renderer)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return f"{max(core_loop(config, actions) for _ in range(2)):.1f}"
    except RuntimeError as err:
        return f"n/a ({str(err).split('(')[1].split(')')[0]})"


def train_rate(device: str, iterations: int) -> str:
    if device == "cuda" and not torch.cuda.is_available():
        return f"n/a (no CUDA device visible; torch {torch.__version__})"
    config, _ = load_config(
        "paper",
        [
            f"device={device}",
            "env.world=circular",
            "env.max_episode_steps=200",
            f"collector.iterations={iterations}",
            f"eval.checkpoint_interval={iterations}",
            f"eval.interval={iterations}",
            "eval.episodes=1",
            "eval.max_steps=1",
            "eval.qvalue_states=1",
            "env.renderer=" + ("auto" if device == "cuda" else "tiny"),
        ],
    )
    with tempfile.TemporaryDirectory() as folder:
        summary = train(config, f"{folder}/run", "paper", progress=False)
    return f"{iterations / summary['wall_time_s']:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    parser.add_argument("--iterations", type=int, default=600)
    parser.add_argument(
        "--frames",
        type=int,
        default=None,
        help="render only the lap's first N steps (default: the whole lap)",
    )
    args = parser.parse_args()
    if args.iterations < 1 or (args.frames is not None and args.frames < 1):
        parser.error("--iterations and --frames must be >= 1")
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "none visible"
    print(
        f"machine: {platform.processor() or platform.machine()}, GPU: {gpu}, "
        f"torch {torch.__version__} (CUDA build {torch.version.cuda})"
    )
    actions = lap_actions(CorridorConfig(width=160, height=120, max_episode_steps=None))
    actions = actions[: args.frames]
    print(f"\nsimulator steps/s, the first {len(actions)} steps of a lap of circular (best of 2)")
    print("| renderer | 160 x 120 | 640 x 480 |\n|---|---:|---:|")
    for renderer in ("tiny", "egl"):
        cells = [render_rate(renderer, w, h, actions) for w, h in ((160, 120), (640, 480))]
        print(f"| {renderer} | {cells[0]} | {cells[1]} |")
    devices = ["cpu"] if args.device == "cpu" else ["cpu", "cuda"]
    print(f"\ntraining iterations/s, paper preset on circular, {args.iterations} iterations")
    print("| device | it/s |\n|---|---:|")
    for device in devices:
        print(f"| {device} | {train_rate(device, args.iterations)} |")


if __name__ == "__main__":
    main()
