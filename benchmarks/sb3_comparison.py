"""Training iterations/s: qexplore's TorchRL loop vs Stable-Baselines3's DQN, equal settings.

Both train on ``circular`` (160 x 120 depth, episodes cut at 200 steps) from the same
observation, the frozen CNN's 19200 features: qexplore through its TorchRL pipeline, SB3
through qexplore's registered Gymnasium env wrapped in
:class:`qexplore.transforms.FeatureObservation`. Same Q-network (19200 -> 256 -> 128 -> 64 -> 3,
ReLU), batch 32, replay memory 5000, discount 0.85, SGD lr 1e-6 momentum 0.9, one env step and
one gradient step per iteration, learning from the 32nd step, exploration annealed over the
run. Timed like SB3's ``learn()``: qexplore's training loop from its first iteration (its
final test and checkpoint included); its whole ``train()`` call, which also builds the
envs and samples the Q-value test states, is printed beside it. What differs is each
library's own design: SB3 keeps a target network (copied every 10000 steps here, i.e. never
within the run) and clips gradients; qexplore's paper preset bootstraps from the online
network. Rounds alternate; printed are the best round of each and the median of the
per-round ratios (this machine's speed drifts between minutes).

Needs the benchmark extra: ``pip install -e ".[bench]"``.

    python benchmarks/sb3_comparison.py [--iterations 1000] [--rounds 2]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time

import gymnasium as gym
import torch

from qexplore.config import load_config
from qexplore.envs.registration import register_envs
from qexplore.trainers.dqn import train
from qexplore.transforms import FeatureObservation


def qexplore_rate(iterations: int) -> tuple[float, float]:
    """Iterations/s of the training loop, and of the whole ``train()`` call."""
    config, _ = load_config(
        "paper",
        [
            f"collector.iterations={iterations}",
            f"eval.checkpoint_interval={iterations}",
            f"eval.interval={iterations}",
            "eval.episodes=1",
            "eval.max_steps=1",
            "eval.qvalue_states=1",
            "env.world=circular",
            "env.max_episode_steps=200",
            f"exploration.annealing_iterations={iterations}",
        ],
    )
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        summary = train(config, f"{folder}/run", "paper", progress=False)
        whole = time.perf_counter() - start
    # The loop's clock, like SB3's learn(): from the first iteration to the end of the last
    # (its final test and checkpoint included), without building the envs.
    return iterations / summary["wall_time_s"], iterations / whole


def sb3_rate(iterations: int) -> float:
    from stable_baselines3 import DQN

    register_envs()
    env = FeatureObservation(
        gym.make("qexplore/CircularCorridor-v0", width=160, height=120, max_episode_steps=200)
    )
    model = DQN(
        "MlpPolicy",
        env,
        learning_rate=1e-6,
        buffer_size=5000,
        learning_starts=32,
        batch_size=32,
        gamma=0.85,
        train_freq=1,
        gradient_steps=1,
        target_update_interval=10000,
        exploration_fraction=1.0,
        exploration_initial_eps=1.0,
        exploration_final_eps=0.1,
        seed=0,
        device="cpu",
        policy_kwargs={
            "net_arch": [256, 128, 64],
            "activation_fn": torch.nn.ReLU,
            "optimizer_class": torch.optim.SGD,
            "optimizer_kwargs": {"momentum": 0.9},
        },
    )
    start = time.perf_counter()
    model.learn(total_timesteps=iterations)
    elapsed = time.perf_counter() - start
    env.close()
    return iterations / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    if args.iterations < 1 or args.rounds < 1:
        parser.error("--iterations and --rounds must be >= 1")
    import stable_baselines3

    print(
        f"machine: {platform.processor() or platform.machine()}, torch {torch.__version__} "
        f"({torch.get_num_threads()} threads), stable-baselines3 {stable_baselines3.__version__}"
    )
    best = {
        "qexplore (TorchRL), training loop": 0.0,
        "qexplore (TorchRL), whole train()": 0.0,
        "Stable-Baselines3 DQN, learn()": 0.0,
    }
    ratios = []  # loop / SB3 within each round: both ran within a minute of each other
    for round_ in range(1, args.rounds + 1):
        rates = (*qexplore_rate(args.iterations), sb3_rate(args.iterations))
        for name, rate in zip(best, rates, strict=True):
            best[name] = max(best[name], rate)
        ratios.append(rates[0] / rates[2])
        print(
            f"round {round_}: "
            + ", ".join(f"{name} {rate:.1f}" for name, rate in zip(best, rates, strict=True))
            + f"; loop / SB3 {ratios[-1]:.2f}",
            flush=True,
        )
    sb3 = best["Stable-Baselines3 DQN, learn()"]
    print(f"\n{args.iterations} iterations x {args.rounds} rounds (best round), paper settings")
    print(f"| {'trainer':<34} | {'it/s':>6} | {'vs SB3':>6} |")
    print(f"|{'-' * 36}|{'-' * 8}|{'-' * 8}|")
    for name, rate in best.items():
        print(f"| {name:<34} | {rate:6.1f} | {rate / sb3:6.2f} |")
    print(
        f"\nqexplore's loop / SB3 per round: median {statistics.median(ratios):.2f} "
        f"(min {min(ratios):.2f}, max {max(ratios):.2f})"
    )


if __name__ == "__main__":
    main()
