"""Learning speed: iterations until the greedy test score first reaches 100 on ``circular``.

DQN (the ``tuned`` preset) against double DQN + dueling head (soft target updates), each
over several seeds, with tests much more often than the preset's (every ``--test-interval``
iterations, ``--episodes`` greedy episodes capped at ``--cap`` steps; a score of 100 means
100 steps without a collision). Prints one row per variant: mean, spread and each seed.

    python benchmarks/learning_speed.py [--seeds 0 1 2] [--iterations 600] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from qexplore.config import load_config
from qexplore.runs.records import mean_score
from qexplore.trainers.dqn import train

VARIANTS = {
    "DQN (tuned)": [],
    "double + dueling": [
        "model.dueling=true",
        "loss.double_dqn=true",
        "loss.target_update=soft",
        "loss.tau=0.01",
    ],
}


def first_reaching(tests: list[dict], threshold: float) -> int | None:
    """The first tested iteration whose mean score reaches ``threshold`` (None: never)."""
    return next((t["iteration"] for t in tests if mean_score(t) >= threshold), None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--iterations", type=int, default=600)
    parser.add_argument("--test-interval", type=int, default=25)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--cap", type=int, default=120)
    parser.add_argument("--threshold", type=float, default=100.0)
    parser.add_argument("--out", help="keep the runs here (default: a temporary folder)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="qexplore_speed_"))
    common = [
        "env.world=circular",
        f"collector.iterations={args.iterations}",
        f"eval.interval={args.test_interval}",
        f"eval.episodes={args.episodes}",
        f"eval.max_steps={args.cap}",
        f"eval.checkpoint_interval={args.iterations}",
    ]
    print(
        f"circular, {args.iterations} iterations, tests every {args.test_interval} "
        f"({args.episodes} episodes, {args.cap}-step cap), threshold {args.threshold:g}"
    )
    print("| variant | iterations to a test score of 100 | per seed | wall s per run |")
    print("|---|---:|---|---:|")
    results = {}
    for name, overrides in VARIANTS.items():
        reached, walls = [], []
        for seed in args.seeds:
            config, _ = load_config("tuned", [*common, *overrides, f"seed={seed}"])
            run = out / f"{name.split()[0].lower()}_seed{seed}"
            start = time.perf_counter()
            train(config, run, "tuned", progress=False)
            walls.append(time.perf_counter() - start)
            tests = json.loads((run / "tests.json").read_text())
            reached.append(first_reaching(tests, args.threshold))
        found = [r for r in reached if r is not None]
        cell = f"{np.mean(found):.0f} ± {np.std(found):.0f}" if found else "never"
        if len(found) < len(reached):
            cell += f" ({len(reached) - len(found)} never within {args.iterations})"
        print(
            f"| {name} | {cell} | {', '.join(str(r) for r in reached)} | {np.mean(walls):.0f} |",
            flush=True,
        )
        results[name] = reached
    (out / "learning_speed.json").write_text(json.dumps(results))
    print(f"runs: {out}")


if __name__ == "__main__":
    main()
