"""Training iterations/s of the real loop vs the bound set by its parts measured alone.

Parts, each timed on its own in this run: one env step (physics + 160 x 120 render, through
CorridorEnv), one FrozenCNNFeatures forward (batch 1), one DQNLoss gradient step (batch 32 from a
full buffer). The bound is 1 / (sum of the three); the loop is `qexplore.trainers.dqn.train` with
Algorithm 1's one step and one update per iteration (evaluation pushed to the end, resume
points as the preset writes them). The parts are timed before and after each of ``--rounds``
loops, a round's bound from their mean, and the median ratio is the figure (the machine's
speed drifts within minutes). Also prints
where the loop's time goes, each part timed inside the loop itself (so the gap between the
loop and the bound is itemised), and the process's peak RSS.

    python benchmarks/train_throughput.py [--iterations 1500] [--preset paper|tuned] [--rounds 3]
"""

from __future__ import annotations

import argparse
import collections
import functools
import resource
import statistics
import tempfile
import time
from collections.abc import Callable

import torch
from tensordict import TensorDict
from torchrl.data import TensorDictReplayBuffer
from torchrl.modules import EGreedyModule, QValueActor

import qexplore.trainers.dqn as dqn
from qexplore.config import load_config
from qexplore.envs import CorridorEnv
from qexplore.envs.core import CorridorSim
from qexplore.models import make_qvalue_actor
from qexplore.pipeline import make_env
from qexplore.trainers.learner import Learner, make_loss, make_optimizer
from qexplore.transforms import FrozenCNNFeatures


def per_call(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


class LoopClock:
    """Seconds spent in named calls during the loop; a Q-network call inside a gradient step
    counts as the gradient step's. Counting starts with the first iteration's replay write
    (set-up, such as sampling the Q-value test states, is not part of the loop)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = collections.defaultdict(float)
        self._in_update = False
        self.armed = False

    def wrap(self, owner: object, attribute: str, name: str) -> None:
        original: Callable = getattr(owner, attribute)

        @functools.wraps(original)
        def timed(*args, **kwargs):
            self.armed |= name == "replay extend"
            if not self.armed or (name == "policy forward" and self._in_update):
                return original(*args, **kwargs)
            self._in_update |= name == "gradient step"
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - start
                self._in_update &= name != "gradient step"

        setattr(owner, attribute, timed)


def time_parts(config) -> tuple[float, float, float]:
    """Seconds per call of the bound's three parts, each timed alone."""
    env = CorridorEnv("circular", width=160, height=120, max_episode_steps=None)
    td = env.reset().set("action", torch.tensor(1))

    def env_step():
        nonlocal td
        out = env.step(td)["next"]
        td = (env.reset() if out["done"].item() else out).set("action", torch.tensor(1))

    t_env = per_call(env_step, 200)
    env.close()
    cnn = FrozenCNNFeatures()
    depth = {"depth": torch.rand(1, 120, 160) * 4}
    t_feat = per_call(lambda: cnn(TensorDict(dict(depth), [])), 200)

    tenv = make_env(config.env, seed=0)
    batch = tenv.rollout(32, break_when_any_done=False)
    tenv.close()
    actor = make_qvalue_actor(tenv.action_spec, config.model.hidden)
    loss, _ = make_loss(config, actor)
    optimizer, _ = make_optimizer(config, loss.parameters())

    def grad_step():
        value = loss(batch.clone())["loss"]
        optimizer.zero_grad()
        value.backward()
        optimizer.step()

    return t_env, t_feat, per_call(grad_step, 200)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iterations", type=int, default=1500)
    parser.add_argument(
        "--preset",
        choices=["paper", "tuned"],
        default="paper",
        help="paper: Table II (SGD); tuned: configs/tuned.yaml (Adam)",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="parts-then-loop rounds; the ratio's median is the figure",
    )
    args = parser.parse_args()
    if args.iterations < 1 or args.rounds < 1:
        parser.error("--iterations and --rounds must be >= 1")
    n = args.iterations
    overrides = [
        f"collector.iterations={n}",
        f"eval.checkpoint_interval={n}",
        f"eval.interval={n}",
        "eval.episodes=1",
        "eval.max_steps=1",
        "eval.qvalue_states=1",
        "env.world=circular",
        "env.max_episode_steps=200",
    ]
    config, _ = load_config(args.preset, overrides)

    clock = LoopClock()
    for owner, attribute, name in (
        (CorridorSim, "step", "simulator step (physics + render)"),
        (FrozenCNNFeatures, "_apply_transform", "FrozenCNNFeatures"),
        (Learner, "gradient_step", "gradient step"),
        (QValueActor, "forward", "policy forward"),
        (EGreedyModule, "forward", "epsilon-greedy"),
        (TensorDictReplayBuffer, "extend", "replay extend"),
        (TensorDictReplayBuffer, "sample", "replay sample"),
        (dqn, "save", f"resume points (every {config.eval.resume_interval} iterations)"),
    ):
        clock.wrap(owner, attribute, name)
    print(
        f"torch threads {torch.get_num_threads()}, {n} iterations, {args.preset} preset "
        f"({config.optim.optimizer}) on circular; ms per call of each part timed alone, "
        "mean of before and after the round's loop"
    )
    print(
        "| round | env step (physics + 160x120 render) | FrozenCNNFeatures, batch 1 | "
        "DQN gradient step, batch 32 | bound (it/s) | real loop (it/s) | loop / bound |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    ratios = []
    before = time_parts(config)
    for round_ in range(1, args.rounds + 1):
        clock.seconds.clear()
        with tempfile.TemporaryDirectory() as folder:
            summary = dqn.train(config, f"{folder}/run", args.preset, progress=False)
        clock.armed = False  # the parts timed alone are not the loop's
        after = time_parts(config)
        # The parts timed just before and just after the loop: the machine's speed drifts.
        t_env, t_feat, t_grad = ((b + a) / 2 for b, a in zip(before, after, strict=True))
        before = after
        bound = 1 / (t_env + t_feat + t_grad)
        loop = n / summary["wall_time_s"]
        ratios.append(loop / bound)
        print(
            f"| {round_} | {1000 * t_env:.2f} | {1000 * t_feat:.2f} | {1000 * t_grad:.2f} | "
            f"{bound:.1f} | {loop:.1f} | {loop / bound:.2f} |",
            flush=True,
        )
    print(
        f"\nloop / bound: median {statistics.median(ratios):.2f} over {args.rounds} "
        f"round(s) (min {min(ratios):.2f}, max {max(ratios):.2f})"
    )
    print(
        "\nwhere the loop's time goes in the last round (ms per iteration, timed inside the loop)"
    )
    print("| part | ms |\n|---|---:|")
    for name, seconds in clock.seconds.items():
        print(f"| {name} | {1000 * seconds / n:.2f} |")
    rest = summary["wall_time_s"] - sum(clock.seconds.values())
    print(f"| everything else (collector, TorchRL env, loop) | {1000 * rest / n:.2f} |")
    print(f"| total | {1000 * summary['wall_time_s'] / n:.2f} |")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak:.0f} MB (replay buffer holds at most {min(n, 5000)} transitions)")


if __name__ == "__main__":
    main()
