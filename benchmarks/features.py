"""Frames/s of FrozenCNNFeatures on CPU for batch 1 (one env step) and batch 32 (a replay batch).

python benchmarks/features.py [--threads N]
"""

from __future__ import annotations

import argparse
import time

import torch
from tensordict import TensorDict

from qexplore.transforms import FrozenCNNFeatures


def frames_per_second(transform: FrozenCNNFeatures, batch: int, seconds: float = 3.0) -> float:
    shape = (batch,) if batch > 1 else ()
    td = TensorDict({"depth": torch.rand(*shape, 1, 120, 160) * 4}, batch_size=shape)
    for _ in range(3):  # warm-up
        transform(td.clone())
    frames, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        transform(td.clone())
        frames += batch
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    transform = FrozenCNNFeatures()
    print(f"FrozenCNNFeatures (shipped weights), CPU, {args.threads} torch threads")
    print("| batch | frames/s | ms per call |\n|---:|---:|---:|")
    for batch in (1, 32):
        fps = frames_per_second(transform, batch)
        print(f"| {batch} | {fps:.0f} | {1000 * batch / fps:.2f} |")


if __name__ == "__main__":
    main()
